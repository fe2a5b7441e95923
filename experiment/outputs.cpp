#include "experiment/outputs.h"

#include <cmath>
#include <sstream>

#include "experiment/trace.h"
#include "geometry/file_io.h"
#include "scenic/version.h"

namespace scenic {
namespace {

nlohmann::json SnapJson(const SnapErrors& e, const char* count_name) {
  return {{count_name, e.count}, {"position_median_m", e.position_median}, {"position_p90_m", e.position_p90},
          {"rotation_median_deg", e.rotation_median * 180 / M_PI}, {"rotation_p90_deg", e.rotation_p90 * 180 / M_PI}};
}

nlohmann::json ParametersJson(const ExperimentOptions& o) {
  return {{"preset", o.preset}, {"agents", o.agents}, {"pairs", o.pairs},
          {"dataset_poses", o.dataset.poses}, {"dataset_sweeps", o.dataset.sweeps},
          {"snap_rotation_weight", o.snap_rotation_weight}, {"batch_pairs", o.batch_pairs},
          {"max_angle_step", o.mission.max_angle_step}, {"plan_iterations", o.mission.plan_iterations},
          {"visibility_cell", o.visibility_cell},
          {"particles", o.mission.particles}, {"gain", ToString(o.mission.gain)}, {"gammas", o.gammas}, {"lambda_unit", o.mission.lambda_unit},
          {"min_covisible_share", o.mission.min_covisible_share}, {"never_sit", o.mission.never_sit}, {"nearest_tie", o.mission.nearest_tie}, {"random_tie", o.mission.random_tie}, {"look_through", o.mission.look_through}, {"baseline_budget_rounds", o.mission.baseline_budget_rounds}, {"alpha", o.mission.alpha},
          {"weights", {o.mission.weight_baseline, o.mission.weight_vergence, o.mission.weight_intersection}},
          {"inlier_threshold", o.inlier_threshold},
          {"goal_space", ToString(o.mission.goal_space)}, {"plan_space", ToString(o.mission.plan_space)},
          {"camera_height", o.mission.camera_height}, {"step", o.mission.step}, {"robot_radius", o.mission.robot_radius},
          {"plan_seconds", o.mission.plan_seconds},
          {"sensor", o.synthetic_sensor ? "synthetic" : "images"}, {"map_depths", o.map_depths},
          {"feature_families", o.feature_families}, {"sweep_families", SweepFamiliesName(o.sweep_families)},
          {"poses", o.snap_to_dataset ? "dataset" : "free"}, {"dataset_scaling", o.dataset_scaling},
          {"voxel_size", o.mission.resolution}};
}

// The agents' start poses as given (--start): x, y, z, yaw in degrees; null when chosen by default.
nlohmann::json StartJson(const ExperimentOptions& o) {
  if (o.start.empty()) return nullptr;
  nlohmann::json poses = nlohmann::json::array();
  for (const Pose& p : o.start) poses.push_back({p.position.x(), p.position.y(), p.position.z(), p.Yaw() * 180 / M_PI});
  return poses;
}

// The pairs at which the run first reached `level` of its final coverage (-1: never).
int PairsToCoverage(const std::vector<MetricsRow>& rows, double level) {
  for (const MetricsRow& row : rows)
    if (row.coverage >= level * rows.back().coverage) return row.pairs;
  return -1;
}

nlohmann::json RunJson(const Run& run, const ExperimentOptions& options) {
  const MetricsRow& last = run.rows.back();
  const bool batch = IsBatch(run.planner);
  nlohmann::json result = {{"planner", run.planner}, {"gamma", run.gamma}, {"pairs", last.pairs},
                           {"coverage", last.coverage}, {"mean_error", last.mean_error},
                           {"outlier_ratio", last.outlier_ratio}, {"points", last.points},
                           {"path_length", last.path_length}, {"seconds", last.seconds}};
  result["pairs_to_50pct_coverage"] = PairsToCoverage(run.rows, 0.5);
  result["pairs_to_90pct_coverage"] = PairsToCoverage(run.rows, 0.9);
  if (!batch) result["footprint_voxels_cleared"] = run.footprint_cleared;
  result["short_baseline_pairs"] = run.short_pairs;
  result["short_baseline_fraction"] = run.pairs ? double(run.short_pairs) / run.pairs : 0.0;
  result["time_capped_plans"] = run.time_capped_plans;
  // Per agent and iteration, the status of the path it followed (iterations.csv's plan column):
  // how often a planner found no path, or only a partial one.
  if (!batch) result["plans"] = run.plan_statuses;
  if (!run.snap_position.empty())
    result["snapping"] = SnapJson(SummariseSnapErrors(run.snap_position, run.snap_rotation), "moves");
  result["stopped"] = run.stop_reason;
  result["views"] = batch ? 2 * last.pairs : last.pairs + options.agents - 1;
  if (batch)
    for (const MetricsRow& row : run.rows)
      if (row.pairs == options.pairs) result["coverage_at_active_pairs"] = row.coverage;
  return result;
}

}  // namespace

void WriteWorldFiles(const World& world, const std::filesystem::path& out) {
  PlyPointSet truth;
  truth.points = world.truth;
  SavePly(truth, out / "ground_truth.ply");
  PlyPointSet dataset;
  for (std::size_t i = 0; i < world.dataset.size(); ++i) {
    if (i > 0) dataset.edges.push_back({int(i) - 1, int(i)});
    dataset.points.push_back(world.dataset[i].position);
  }
  SavePly(dataset, out / "dataset.ply");
}

ExperimentOutputs::ExperimentOutputs(const World& world, const ExperimentOptions& options) : options_(options) {
  summary_["version"] = kVersion;
  summary_["ground_truth"] = {{"mesh_samples", world.mesh_samples}, {"visible_samples", world.truth.size()},
                              {"visible_fraction", world.mesh_samples ? double(world.truth.size()) / world.mesh_samples : 0.0},
                              {"viewpoints", world.truth_viewpoints},
                              {"seconds", world.seconds},
                              {"cache", world.cache}};
  summary_["dataset"] = {{"poses", world.dataset.size()},
                         {"random_snapping", SnapJson(world.random_snapping, "poses")},
                         {"scaled_from_poses", options.dataset.poses},
                         {"meets_snap_targets", MeetsSnapTargets(world.random_snapping)},
                         {"snap_targets", {{"position_median_m", kSnapPositionTarget},
                                           {"rotation_median_deg", kSnapRotationTarget * 180 / M_PI}}}};
  auto xyz = [](const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); };
  summary_["region"] = {{"min", xyz(world.region.min)}, {"max", xyz(world.region.max)}, {"given", options.mission.region.has_value()}};
  // Meshes are read without their texture coordinates: every scene, built-in or loaded, is
  // rendered with the renderer's procedural solid texture (raycast/renderer.h).
  summary_["texture"] = "procedural";
  summary_["seed"] = options.mission.seed;
  summary_["scene"] = options.scene_name;
  summary_["parameters"] = ParametersJson(options);
  summary_["parameters"]["start"] = StartJson(options);
  // What a viewer needs to draw the frusta and the voxels.
  const PinholeCamera& c = world.camera;
  summary_["camera"] = {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}};
  summary_["voxel_size"] = MissionFor(options, world.camera, options.gammas.front()).resolution;
}

void ExperimentOutputs::Add(const Run& run) {
  summary_["planners"][run.label] = RunJson(run, options_);
  rows_.insert(rows_.end(), run.rows.begin(), run.rows.end());
  pair_rows_ += run.pair_log.str();
  iteration_rows_ += run.iteration_log.str();
  timing_rows_ += run.timing_log.str();
}

void ExperimentOutputs::Write(const std::filesystem::path& out) const {
  std::ostringstream csv;
  csv << "planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,gamma,smc_seconds,plan_seconds,"
         "sensor_seconds,mode,short_baseline_pairs,particle_spread\n";
  for (const MetricsRow& r : rows_)
    csv << r.planner << ',' << r.pairs << ',' << r.coverage << ',' << r.mean_error << ',' << r.outlier_ratio << ','
        << r.points << ',' << r.path_length << ',' << r.seconds << ',' << r.gamma << ',' << r.smc_seconds << ','
        << r.plan_seconds << ',' << r.sensor_seconds << ',' << r.mode << ',' << r.short_pairs << ',' << r.particle_spread << '\n';
  WriteFileAtomically(out / "metrics.csv", csv.str());
  WriteFileAtomically(out / "summary.json", summary_.dump(2) + "\n");
  WriteFileAtomically(out / "pairs.csv",
                      "planner,gamma,pair,baseline_m,rotation_deg,baseline_to_axis_deg,matched,kept,"
                      "rejected_small_angle,rejected_forward_backward,degenerate,short_baseline,matcher,covisible_fraction,"
                      "recall,rejected_low_texture,rejected_no_disparity,rejected_disagreement,rejected_photometric,"
                      "rejected_occlusion_edge,rejected_ambiguous,rejected_reprojection,map_depths,sweep_families,true_plane_windows,"
                      "true_plane_passing_share,scale_change_median,matcher_reason,kind,new_coverage,stereo_cost,stereo_degenerate,"
                      "left_x,left_y,left_z,left_qw,left_qx,left_qy,left_qz,right_x,right_y,right_z,right_qw,right_qx,right_qy,"
                      "right_qz\n" +
                          pair_rows_);
  WriteFileAtomically(out / "iterations.csv", IterationCsvHeader() + iteration_rows_);
  WriteFileAtomically(out / "timing.csv", TimingCsvHeader() + timing_rows_);
}

}  // namespace scenic
