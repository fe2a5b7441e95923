#include "experiment/run.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <tuple>

#include "experiment/trace.h"
#include "geometry/file_io.h"
#include "geometry/metrics.h"
#include "planning/stereo_cost.h"
#include "recon/covisibility.h"
#include "recon/pair_reconstruction.h"
#include "recon/synthetic_sensor.h"

namespace scenic {
namespace {

using Clock = std::chrono::steady_clock;

// A pair whose cameras are closer than this is a hover: its points are very uncertain (counted
// per planner in pairs.csv and summary.json).
constexpr double kShortBaseline = 0.06;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

}  // namespace

MissionOptions MissionFor(const ExperimentOptions& options, const PinholeCamera& camera, double gamma) {
  MissionOptions m = options.mission;
  m.camera = camera;
  m.gamma = gamma;
  return m;
}

Run::Run(const World& w, const ExperimentOptions& o, std::string name, double g, const std::vector<Pose>& start_poses)
    : world(w), options(o), planner(std::move(name)), label(RunLabel(planner, g, o.gammas.size() > 1)), gamma(g),
      mission(MissionFor(o, w.camera, g), start_poses), target_pairs(IsBatch(planner) ? o.batch_pairs : o.pairs),
      first_covered(w.truth, o.inlier_threshold) {
  for (const Pose& p : start_poses) trajectories.push_back({p});
}

std::shared_ptr<const RenderedImage> Run::View(const Pose& pose) {
  for (const auto& [seen, image] : rendered_)
    if (seen.position == pose.position && seen.rotation.coeffs() == pose.rotation.coeffs()) return image;
  RenderOptions render;
  render.depth_only = options.synthetic_sensor;  // the synthetic sensor needs no texture
  auto image = std::make_shared<const RenderedImage>(Render(world.render_scene, pose, world.camera, render));
  rendered_.emplace_back(pose, image);
  if (rendered_.size() > 2 * std::size_t(options.agents)) rendered_.pop_front();
  return image;
}

double Run::Reconstruct(const Pose& left, const Pose& right, const char* kind) {
  // The stereo cost (eq. 9) of the pair as formed, on the map before it: what the collaboration
  // priced (or would have priced) this pair at.
  const StereoCostTerms stereo = StereoPairCost(left, right, mission.map(), mission.options().Stereo());
  const Clock::time_point t0 = Clock::now();
  const std::shared_ptr<const RenderedImage> left_view = View(left), right_view = View(right);
  const RenderedImage& a = *left_view;
  const RenderedImage& b = *right_view;
  ReconstructionResult result;
  if (options.synthetic_sensor) {
    result = SimulatePair({a.width, a.height, a.depth}, {b.width, b.height, b.depth}, left, right, world.camera,
                          ReconstructionOptions{}, options.mission.seed + std::uint64_t(pairs));
  } else {
    ReconstructionOptions reconstruction;
    if (options.map_depths) {
      mission.SyncScene();
      reconstruction = mission.PairReconstructionOptions(left);
    }
    reconstruction.sweep.feature_families = options.feature_families;
    if (options.sweep_families != ExperimentOptions::SweepFamilies::kAll) reconstruction.sweep.world_normals.clear();
    if (options.sweep_families == ExperimentOptions::SweepFamilies::kFrontoParallel) {
      reconstruction.sweep.feature_families = 0;
      reconstruction.sweep.estimated_families = 0;
    }
    result = ReconstructPair({a.width, a.height, a.gray}, {b.width, b.height, b.gray}, left, right, world.camera,
                             reconstruction);
  }
  mission.ObservePair(result, left, right);
  sensor_seconds += Seconds(t0);
  matching_seconds += result.report.seconds_matching;
  triangulation_seconds += result.report.seconds_triangulation;
  // The evaluation, outside the sensing clock. What the pair could give at all (issue 13): its
  // co-visible share, from the rendered depth.
  ReconstructionOptions covisibility_rule;
  if (options.synthetic_sensor) covisibility_rule.min_gradient = 0;  // no texture rendered: every co-visible pixel counts
  const Covisibility covisible = MeasureCovisibility({a.width, a.height, a.depth}, {b.width, b.height, b.depth},
                                                     {a.width, a.height, a.gray}, left, right, world.camera, covisibility_rule);
  // And what its windows score on the true planes: a pair whose views differ too much for any
  // window to pass the photometric check, told apart from a pair the matcher failed on. A share
  // needs no more than ~1,000 windows: every 8th grid pixel each way.
  const TruePlaneWindows true_plane =
      options.synthetic_sensor ? TruePlaneWindows{}
                               : MeasureTruePlaneWindows({a.width, a.height, a.depth}, {b.width, b.height, b.depth},
                                                         {a.width, a.height, a.gray}, {b.width, b.height, b.gray}, left,
                                                         right, world.camera, ReconstructionOptions{}, /*subsample=*/8);
  ++pairs;
  const double new_coverage = world.truth.empty() ? 0.0 : double(first_covered.Cover(result.points)) / double(world.truth.size());
  const ReconstructionReport& r = result.report;
  const Eigen::Vector3d baseline = right.position - left.position;
  const bool short_baseline = baseline.norm() < kShortBaseline;
  short_pairs += short_baseline;
  // The angle between the baseline and the left optical axis, in [0, 90] degrees: near 0 is motion
  // along the view (epipole in the image: small triangulation angles), 90 a sideways pair.
  const double along = baseline.norm() > 0 ? std::acos(std::clamp(std::abs(baseline.normalized().dot(left.OpticalAxis())), 0.0, 1.0)) : 0;
  pair_log << planner << ',' << gamma << ',' << pairs << ',' << baseline.norm() << ','
           << left.rotation.angularDistance(right.rotation) * 180 / M_PI << ',' << along * 180 / M_PI << ','
           << r.matched << ',' << r.kept << ',' << r.rejected_small_angle << ',' << r.rejected_forward_backward << ','
           << r.degenerate_reason << ',' << short_baseline << ',' << (r.matcher.empty() ? "synthetic" : r.matcher) << ','
           << covisible.Fraction() << ',' << covisible.Recall(r) << ',' << r.rejected_low_texture << ','
           << r.rejected_no_disparity << ',' << r.rejected_disagreement << ',' << r.rejected_photometric << ','
           << r.rejected_occlusion_edge << ',' << r.rejected_ambiguous << ',' << r.rejected_reprojection << ','
           << r.searched_known_depths << ',' << r.sweep_families << ',' << true_plane.windows << ','
           << (true_plane.windows ? true_plane.PassingShare() : NAN) << ','
           << true_plane.median_scale_change << ',' << CsvField(r.matcher_reason) << ',' << kind << ',' << new_coverage << ','
           << stereo.total << ',' << stereo.degenerate;
  for (const Pose* p : {&left, &right})  // camera-to-world: the viewer's frusta
    pair_log << ',' << p->position.x() << ',' << p->position.y() << ',' << p->position.z() << ',' << p->rotation.w() << ','
             << p->rotation.x() << ',' << p->rotation.y() << ',' << p->rotation.z();
  pair_log << '\n';
  KeepPairSample(result.points);
  const bool batch = IsBatch(planner);
  const int every = batch ? std::max(options.metrics_every, options.batch_pairs / 20) : options.metrics_every;
  if (pairs % every == 0 || pairs == target_pairs || (batch && pairs == options.pairs)) Measure();
  return new_coverage;
}

void Run::KeepPairSample(const std::vector<Eigen::Vector3d>& points) {
  const std::size_t stride = std::max<std::size_t>(1, (points.size() + kPairSamplePoints - 1) / kPairSamplePoints);
  for (std::size_t i = 0; i < points.size(); i += stride) {
    pair_samples.push_back(points[i]);
    pair_sample_ids.push_back(float(pairs));
  }
}

void Run::Move(int agent, const Pose& to) {
  const Mission::Move move = mission.MoveAgent(agent, to);
  path_length += move.length;
  footprint_cleared += move.voxels_cleared;
  trajectories[std::size_t(agent)].push_back(to);
}

void Run::ClearFootprints() {
  for (std::size_t i = 0; i < mission.agents(); ++i) Count(mission.ClearFootprint(mission.AgentPose(int(i)).position));
}

std::vector<Eigen::Vector3d> Run::Points() const {
  std::vector<Eigen::Vector3d> points;
  for (const auto& [key, stored] : mission.map().point_store())
    for (const MapPoint& p : stored) points.push_back(p.mean);
  return points;
}

void Run::Measure() {
  std::vector<Eigen::Vector3d> points = Points();
  if (options.mission.region)  // the metrics judge the region only (the map and its PLY keep every point)
    points.erase(std::remove_if(points.begin(), points.end(), [this](const Eigen::Vector3d& p) { return !world.InRegion(p); }),
                 points.end());
  MetricsOptions metrics_options;
  metrics_options.inlier_threshold = options.inlier_threshold;
  const ReconstructionMetrics m = ComputeMetrics(points, world.surface, world.truth, metrics_options, world.visibility);
  rows.push_back({planner, gamma, pairs, m.coverage, m.mean_inlier_error, m.outlier_ratio, points.size(), path_length,
                  Seconds(start_), smc_seconds, plan_seconds, sensor_seconds, mode, short_pairs, spread});
  std::cerr << "[experiment] " << label << ": pair " << pairs << " of " << target_pairs << ", coverage " << std::fixed
            << std::setprecision(3) << m.coverage << ", outliers " << m.outlier_ratio << ", " << std::setprecision(2)
            << double(pairs) / std::max(1e-9, Seconds(start_)) << " pairs/s\n";
}

// Points with their error against the visible surface (the scalar "error"; -1 where the closest
// surface is unseen: an outlier), coloured blue (0) to red (d_i), grey beyond.
PlyPointSet Run::WithErrors(std::vector<Eigen::Vector3d> points) const {
  PlyPointSet set;
  set.points = std::move(points);
  const std::vector<double> distance = PointErrors(set.points, world.surface, world.visibility);
  std::vector<float> error(distance.size());
  for (std::size_t i = 0; i < distance.size(); ++i) {
    error[i] = std::isfinite(distance[i]) ? float(distance[i]) : -1.0f;
    set.colors.push_back(distance[i] > options.inlier_threshold ? std::array<std::uint8_t, 3>{128, 128, 128}
                                                                : RampColor(distance[i] / options.inlier_threshold));
  }
  set.scalars.emplace_back("error", std::move(error));
  return set;
}

// The outputs a viewer opens: points coloured by their distance to the surface (blue 0 to red
// d_i, grey beyond: outliers), and the agents' trajectories as edges.
void Run::WritePly() const {
  SavePly(WithErrors(Points()), options.out / (label + "_reconstruction.ply"));
  PlyPointSet paths;
  static const std::array<std::uint8_t, 3> agent_colors[] = {{230, 60, 40}, {40, 90, 230}, {40, 180, 60}, {200, 160, 0}};
  std::vector<float> agent_ids;
  for (std::size_t a = 0; a < trajectories.size(); ++a)
    for (std::size_t k = 0; k < trajectories[a].size(); ++k) {
      if (k > 0) paths.edges.push_back({int(paths.points.size()) - 1, int(paths.points.size())});
      paths.points.push_back(trajectories[a][k].position);
      paths.colors.push_back(agent_colors[a % 4]);
      agent_ids.push_back(float(a));
    }
  paths.scalars.emplace_back("agent", std::move(agent_ids));
  SavePly(paths, options.out / (label + "_trajectories.ply"));
  WritePairSamples();
  WriteVoxels();
  // The final map in the server's format: `scenic serve --data-root` loads it (load_map).
  mission.map().Save(options.out / (label + "_map.scmap"));
}

// The pairs' own points (a sample of each, before fusion), with the pair that made them: the
// viewer's "state after pair k".
void Run::WritePairSamples() const {
  PlyPointSet samples = WithErrors(pair_samples);
  samples.scalars.insert(samples.scalars.begin(), {"pair", pair_sample_ids});
  SavePly(samples, options.out / (label + "_pairs.ply"));
}

// The map's occupied and frontier voxels at the end of the run, `state` 1 and 2.
void Run::WriteVoxels() const {
  const VoxelMap& map = mission.map();
  PlyPointSet voxels;
  std::vector<float> state;
  for (const auto& [keys, value, color] :
       {std::tuple{map.occupied_index().SortedKeys(), 1.0f, std::array<std::uint8_t, 3>{200, 200, 200}},
        std::tuple{map.SortedFrontierKeys(), 2.0f, std::array<std::uint8_t, 3>{240, 160, 30}}})
    for (const std::uint64_t key : keys) {
      voxels.points.push_back(map.CentreOf(UnpackKey(key)));
      voxels.colors.push_back(color);
      state.push_back(value);
    }
  voxels.scalars.emplace_back("state", std::move(state));
  SavePly(voxels, options.out / (label + "_voxels.ply"));
}

// The particle sets of all agents, coloured by weight (relative to the best).
void Run::WriteParticles(int iteration) const {
  PlyPointSet set;
  std::vector<float> weights, agents;
  double best = 1e-12;
  for (std::size_t a = 0; a < mission.agents(); ++a)
    for (const Particle& p : mission.estimator(int(a)).particles()) best = std::max(best, p.weight);
  for (std::size_t a = 0; a < mission.agents(); ++a)
    for (const Particle& p : mission.estimator(int(a)).particles()) {
      set.points.push_back(p.pose.position);
      set.colors.push_back(RampColor(p.weight / best));
      weights.push_back(float(p.weight));
      agents.push_back(float(a));
    }
  set.scalars.emplace_back("weight", std::move(weights));
  set.scalars.emplace_back("agent", std::move(agents));
  SavePly(set, options.out / (label + "_particles_iter" + std::to_string(iteration) + ".ply"));
}

}  // namespace scenic

namespace scenic {

double ResidentMegabytes(bool peak) {
  std::ifstream status("/proc/self/status");
  const std::string key = peak ? "VmHWM:" : "VmRSS:";
  for (std::string line; std::getline(status, line);)
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(key.size())) / 1024.0;  // kB
  return 0;
}

std::string TimingCsvHeader() {
  return "planner,gamma,iteration,pairs,iteration_seconds,smc_seconds,plan_seconds,sensor_seconds,matching_seconds,"
         "triangulation_seconds,scene_seconds,"
         "particles,occupied_voxels,empty_voxels,frontier_voxels,scene_boxes,scene_primitives,rss_mb,peak_rss_mb\n";
}

void LogTiming(Run* run, int iteration, double iteration_seconds) {
  const Mission& m = run->mission;
  const double scene = m.scene_seconds();
  run->timing_log << run->planner << ',' << run->gamma << ',' << iteration << ',' << run->pairs << ',' << iteration_seconds
                  << ',' << run->smc_seconds - run->smc_logged << ',' << run->plan_seconds - run->plan_logged << ','
                  << run->sensor_seconds - run->sensor_logged << ',' << run->matching_seconds - run->matching_logged << ','
                  << run->triangulation_seconds - run->triangulation_logged << ',' << scene - run->scene_seconds_logged << ','
                  << m.options().particles << ',' << m.map().NumOccupied() << ',' << m.map().NumEmpty() << ','
                  << m.map().NumFrontier() << ',' << m.scene_boxes() << ',' << m.scene_primitives() << ','
                  << ResidentMegabytes(false) << ',' << ResidentMegabytes(true) << '\n';
  run->smc_logged = run->smc_seconds;
  run->plan_logged = run->plan_seconds;
  run->sensor_logged = run->sensor_seconds;
  run->matching_logged = run->matching_seconds;
  run->triangulation_logged = run->triangulation_seconds;
  run->scene_seconds_logged = scene;
}

}  // namespace scenic
