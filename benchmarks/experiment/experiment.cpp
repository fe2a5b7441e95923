#include "benchmarks/experiment/experiment.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "geometry/metrics.h"
#include "planning/collaboration.h"
#include "planning/ompl_planners.h"
#include "planning/smc_goal.h"
#include "raycast/renderer.h"
#include "recon/pair_reconstruction.h"
#include "recon/synthetic_sensor.h"

namespace scenic {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Merges the change reports of several integrations (the SMC only reads the keys).
void Accumulate(const IntegrationReport& report, IntegrationReport* into) {
  into->state_changes.insert(into->state_changes.end(), report.state_changes.begin(), report.state_changes.end());
  into->points_changed.insert(into->points_changed.end(), report.points_changed.begin(), report.points_changed.end());
  into->frontier_added.insert(into->frontier_added.end(), report.frontier_added.begin(), report.frontier_added.end());
  into->frontier_removed.insert(into->frontier_removed.end(), report.frontier_removed.begin(), report.frontier_removed.end());
}

void WriteAtomically(const std::filesystem::path& path, const std::string& contents) {
  const std::filesystem::path temporary = path.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary);
    out << contents;
    if (!out) throw std::runtime_error("cannot write " + path.string());
  }
  std::filesystem::rename(temporary, path);
}

// Everything a run needs about the scene: meshes for rendering and metrics, ground truth.
struct World {
  const TriangleMesh& mesh;
  EmbreeDevice device;
  MeshScene render_scene;
  MeshSurface surface;
  std::vector<Eigen::Vector3d> truth;
  std::vector<Pose> dataset;
  PinholeCamera camera;
  World(const TriangleMesh& m, const ExperimentOptions& options)
      : mesh(m), render_scene(device, m), surface(m),
        truth(SampleSurface(m, 400.0, options.seed)),
        dataset(MakeDatasetTrajectory(m, surface, options.dataset_poses, 0.35, options.seed)) {
    camera.far = 8.0;
  }
};

// One run of one planner: the map, the agents, the pairs so far.
struct Run {
  const World& world;
  const ExperimentOptions& options;
  std::string planner;
  VoxelMap map;
  IntegrationReport pending;  // changes since the SMC last looked
  int pairs = 0;
  double path_length = 0;
  std::string mode = "-";
  std::vector<MetricsRow> rows;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();

  int target_pairs;  // pairs this run makes (the batch baseline makes batch_pairs)

  Run(const World& w, const ExperimentOptions& o, std::string name)
      : world(w), options(o), planner(std::move(name)), target_pairs(planner == "batch" ? o.batch_pairs : o.pairs) {}

  void Reconstruct(const Pose& left, const Pose& right) {
    RenderOptions render;
    render.depth_only = options.synthetic_sensor;  // the synthetic sensor needs no texture
    const RenderedImage a = Render(world.render_scene, left, world.camera, render);
    const RenderedImage b = Render(world.render_scene, right, world.camera, render);
    ReconstructionResult result;
    if (options.synthetic_sensor) {
      result = SimulatePair({a.width, a.height, a.depth}, {b.width, b.height, b.depth}, left, right, world.camera,
                            ReconstructionOptions{}, options.seed + std::uint64_t(pairs));
    } else {
      result = ReconstructPair({a.width, a.height, a.gray}, {b.width, b.height, b.gray}, left, right, world.camera);
    }
    Accumulate(IntegrateReconstruction(&map, result, left, right), &pending);
    ++pairs;
    if (pairs % options.metrics_every == 0 || pairs == target_pairs) Measure();
  }

  void Measure() {
    std::vector<Eigen::Vector3d> points;
    for (const auto& [key, stored] : map.point_store())
      for (const MapPoint& p : stored) points.push_back(p.mean);
    MetricsOptions metrics_options;
    metrics_options.inlier_threshold = options.inlier_threshold;
    const ReconstructionMetrics m = ComputeMetrics(points, world.surface, world.truth, metrics_options);
    rows.push_back({planner, pairs, m.coverage, m.mean_inlier_error, m.outlier_ratio, points.size(), path_length,
                    Seconds(start), mode});
    std::cerr << "[experiment] " << planner << ": pair " << pairs << " of " << target_pairs << ", coverage "
              << std::fixed << std::setprecision(3) << m.coverage << ", " << std::setprecision(2)
              << double(pairs) / std::max(1e-9, Seconds(start)) << " pairs/s\n";
  }
};

void RunBatch(Run* run) {
  const std::vector<Pose>& d = run->world.dataset;
  const int pairs = std::min(run->options.batch_pairs, int(d.size()) - 1);
  const double step = double(d.size() - 1) / pairs;
  for (int k = 0; k < pairs; ++k) {
    const Pose& a = d[std::size_t(std::lround(k * step))];
    const Pose& b = d[std::size_t(std::lround((k + 1) * step))];
    run->path_length += (b.position - a.position).norm();
    run->Reconstruct(a, b);
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
}

void RunActive(Run* run) {
  const World& world = run->world;
  const ExperimentOptions& options = run->options;
  // The initial pair: the first dataset pose and the nearest one at least 0.25 m away.
  std::vector<Pose> agents = {world.dataset[0], world.dataset[0]};
  for (const Pose& p : world.dataset)
    if ((p.position - world.dataset[0].position).norm() >= 0.25) {
      agents[1] = p;
      break;
    }
  run->Reconstruct(agents[0], agents[1]);
  const EmbreeDevice device;
  MapScene scene(device, run->map);
  NbvCostOptions cost_options;
  cost_options.gamma = options.gamma;
  const NbvCostEvaluator evaluator(scene, world.camera, cost_options);
  std::vector<std::unique_ptr<SmcGoalEstimator>> smc;
  for (std::size_t i = 0; i < agents.size(); ++i) {
    SmcOptions o;
    o.particles = options.particles;
    o.seed = options.seed + 17 * i;
    smc.push_back(std::make_unique<SmcGoalEstimator>(o));
  }
  int stalls = 0;
  while (run->pairs < options.pairs && stalls < 5) {
    scene.Rebuild(run->map);
    std::vector<Pose> goals = agents;
    for (std::size_t i = 0; i < agents.size(); ++i) {
      const SmcIterationReport report = smc[i]->Iterate(run->map, evaluator, agents[i].position, true, &run->pending);
      if (report.status == SmcIterationReport::Status::kOk && smc[i]->goal()) goals[i] = smc[i]->goal()->pose;
    }
    run->pending = IntegrationReport{};
    std::vector<Pose> next = agents;
    int mover = -1, partner = -1;
    if (run->planner == "scenic") {
      std::vector<AgentPlanInput> inputs;
      for (std::size_t i = 0; i < agents.size(); ++i)
        inputs.push_back({agents[i], goals[i], [&smc, i](std::mt19937_64* rng) { return smc[i]->SampleForPlanner(rng); }});
      CollaborationOptions c;
      c.planner.stereo.alpha = options.alpha;
      c.budget.max_iterations = 1500;
      c.budget.time_budget = 0.5;
      const CollaborationDecision decision = PlanJoint(run->map, inputs, c);
      next = decision.next_poses;
      mover = decision.mover;
      partner = decision.partner;
      run->mode = decision.mode == CollaborationDecision::Mode::kCollaborativeStereo ? "stereo" : "sfm";
    } else {
      OmplPlannerOptions o;
      o.algorithm = run->planner == "prm" ? OmplPlannerOptions::Algorithm::kPrm : OmplPlannerOptions::Algorithm::kRrtStar;
      o.seed = options.seed;
      for (std::size_t i = 0; i < agents.size(); ++i) {
        OmplPlanner planner(run->map, o);
        PlanRequest request;
        request.start = agents[i];
        request.goal = goals[i];
        request.time_budget = 0.5;
        const PlanResult result = planner.Solve(request);
        if (result.path.size() >= 2) next[i] = result.path[1];
      }
      run->mode = "sfm";
    }
    if (options.snap_to_dataset)
      for (Pose& p : next) p = SnapToDataset(world.dataset, p);
    const int before = run->pairs;
    if (mover >= 0) {
      run->path_length += (next[std::size_t(mover)].position - agents[std::size_t(mover)].position).norm();
      agents[std::size_t(mover)] = next[std::size_t(mover)];
      if ((agents[std::size_t(mover)].position - agents[std::size_t(partner)].position).norm() > 1e-6)
        run->Reconstruct(agents[std::size_t(mover)], agents[std::size_t(partner)]);
    } else {
      for (std::size_t i = 0; i < agents.size() && run->pairs < options.pairs; ++i) {
        if ((next[i].position - agents[i].position).norm() < 1e-6) continue;
        run->path_length += (next[i].position - agents[i].position).norm();
        run->Reconstruct(agents[i], next[i]);
        agents[i] = next[i];
      }
    }
    stalls = run->pairs == before ? stalls + 1 : 0;
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
}

}  // namespace

void ExperimentOptions::Check() const {
  if (planners.empty()) throw std::invalid_argument("ExperimentOptions.planners is empty");
  for (const auto& p : planners)
    if (p != "scenic" && p != "rrtstar" && p != "prm" && p != "batch")
      throw std::invalid_argument("ExperimentOptions.planners: unknown planner '" + p + "' (scenic, rrtstar, prm, batch)");
  if (pairs < 2) throw std::invalid_argument("ExperimentOptions.pairs must be >= 2");
  if (dataset_poses < 10) throw std::invalid_argument("ExperimentOptions.dataset_poses must be >= 10");
  if (batch_pairs < 1) throw std::invalid_argument("ExperimentOptions.batch_pairs must be >= 1");
  if (particles < 10) throw std::invalid_argument("ExperimentOptions.particles must be >= 10");
  if (!(gamma >= 0 && gamma <= 1)) throw std::invalid_argument("ExperimentOptions.gamma must be in [0, 1]");
  if (!(alpha > 0.5)) throw std::invalid_argument("ExperimentOptions.alpha must be > 0.5");
  if (!(inlier_threshold > 0)) throw std::invalid_argument("ExperimentOptions.inlier_threshold must be positive");
  if (metrics_every < 1) throw std::invalid_argument("ExperimentOptions.metrics_every must be >= 1");
}

std::vector<Pose> MakeDatasetTrajectory(const TriangleMesh& scene, const MeshSurface& surface, int count,
                                        double clearance, std::uint64_t seed) {
  const AlignedBox bounds = scene.Bounds();
  const Eigen::Vector3d centre = 0.5 * (bounds.min + bounds.max);
  const Eigen::Vector3d half = 0.5 * (bounds.max - bounds.min) - Eigen::Vector3d::Constant(clearance + 0.2);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  const double px = phase(rng), py = phase(rng), pz = phase(rng), pyaw = phase(rng);
  std::vector<Pose> poses;
  // A Lissajous sweep (3 x 5 x 2 lobes) with the camera looking along the motion plus a slow
  // swing; poses too close to the mesh are skipped.
  const int samples = count * 4;
  for (int s = 0; s < samples && int(poses.size()) < count; ++s) {
    const double t = double(s) / samples;
    const Eigen::Vector3d p(centre.x() + half.x() * std::sin(2 * M_PI * 3 * t + px),
                            centre.y() + half.y() * std::sin(2 * M_PI * 5 * t + py),
                            centre.z() + 0.6 * half.z() * std::sin(2 * M_PI * 2 * t + pz));
    const double dt = 1e-4;
    const Eigen::Vector3d q(centre.x() + half.x() * std::sin(2 * M_PI * 3 * (t + dt) + px),
                            centre.y() + half.y() * std::sin(2 * M_PI * 5 * (t + dt) + py), 0);
    const double yaw = std::atan2(q.y() - p.y(), q.x() - p.x()) + 0.9 * std::sin(2 * M_PI * 7 * t + pyaw);
    if (surface.Distance(p) < clearance) continue;
    poses.push_back(Pose::FromPositionYawPitch(p, yaw));
  }
  if (int(poses.size()) < count) {
    // The sweep had too few free poses: repeat it (a denser trajectory over the same path).
    const std::size_t n = poses.size();
    for (std::size_t i = 0; int(poses.size()) < count && n > 0; ++i) poses.push_back(poses[i % n]);
  }
  if (poses.empty()) throw std::runtime_error("MakeDatasetTrajectory: the scene has no free space for a trajectory");
  return poses;
}

const Pose& SnapToDataset(const std::vector<Pose>& dataset, const Pose& pose) {
  std::size_t best = 0;
  double best_distance = INFINITY;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const double d = (dataset[i].position - pose.position).norm() + 0.2 * dataset[i].rotation.angularDistance(pose.rotation);
    if (d < best_distance) {
      best_distance = d;
      best = i;
    }
  }
  return dataset[best];
}

std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options) {
  options.Check();
  std::filesystem::create_directories(options.out);
  const World world(scene, options);
  std::vector<MetricsRow> all;
  nlohmann::json summary;
  summary["version"] = "0.1.0";
  summary["seed"] = options.seed;
  summary["parameters"] = {{"pairs", options.pairs}, {"dataset_poses", options.dataset_poses},
                           {"batch_pairs", options.batch_pairs}, {"particles", options.particles},
                           {"gamma", options.gamma}, {"alpha", options.alpha},
                           {"inlier_threshold", options.inlier_threshold},
                           {"sensor", options.synthetic_sensor ? "synthetic" : "images"},
                           {"poses", options.snap_to_dataset ? "dataset" : "free"}};
  for (const std::string& planner : options.planners) {
    Run run(world, options, planner);
    if (planner == "batch") RunBatch(&run);
    else RunActive(&run);
    const MetricsRow& last = run.rows.back();
    nlohmann::json result = {{"pairs", last.pairs}, {"coverage", last.coverage}, {"mean_error", last.mean_error},
                             {"outlier_ratio", last.outlier_ratio}, {"points", last.points},
                             {"path_length", last.path_length}, {"seconds", last.seconds}};
    for (double level : {0.5, 0.9}) {
      int reached = -1;
      for (const MetricsRow& row : run.rows)
        if (row.coverage >= level * last.coverage) {
          reached = row.pairs;
          break;
        }
      result[level == 0.5 ? "pairs_to_50pct_coverage" : "pairs_to_90pct_coverage"] = reached;
    }
    if (planner == "batch") result["views"] = last.pairs + 1;
    summary["planners"][planner] = result;
    all.insert(all.end(), run.rows.begin(), run.rows.end());
  }
  std::ostringstream csv;
  csv << "planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,mode\n";
  for (const MetricsRow& r : all)
    csv << r.planner << ',' << r.pairs << ',' << r.coverage << ',' << r.mean_error << ',' << r.outlier_ratio << ','
        << r.points << ',' << r.path_length << ',' << r.seconds << ',' << r.mode << '\n';
  WriteAtomically(options.out / "metrics.csv", csv.str());
  WriteAtomically(options.out / "summary.json", summary.dump(2) + "\n");
  return all;
}

}  // namespace scenic
