#include "benchmarks/experiment/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "geometry/file_io.h"
#include "scenic/version.h"
#include "geometry/metrics.h"
#include "planning/collaboration.h"
#include "planning/ompl_planners.h"
#include "planning/smc_goal.h"
#include "planning/execution.h"
#include "raycast/renderer.h"
#include "raycast/visibility.h"
#include "recon/pair_reconstruction.h"
#include "recon/synthetic_sensor.h"

namespace scenic {
namespace {

using Clock = std::chrono::steady_clock;

// A pair whose cameras are closer than this is a hover: its points are very uncertain (counted
// per planner in pairs.csv and summary.json).
constexpr double kShortBaseline = 0.06;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// The dataset for the options: a ground robot's (SE(2)) at the camera height, else a flight.
DatasetOptions DatasetFor(const ExperimentOptions& options) {
  DatasetOptions d = options.dataset;
  if (options.goal_space == StateSpace::kSe2 || options.plan_space == StateSpace::kSe2) {
    d.fixed_height = true;
    d.height = options.camera_height;
  }
  return d;
}

// The dataset pose nearest the middle of the scene: where the initial pair starts.
std::size_t CentralPose(const TriangleMesh& mesh, const std::vector<Pose>& dataset) {
  const AlignedBox bounds = mesh.Bounds();
  const Eigen::Vector3d centre = 0.5 * (bounds.min + bounds.max);
  std::size_t first = 0;
  for (std::size_t i = 1; i < dataset.size(); ++i)
    if ((dataset[i].position - centre).norm() < (dataset[first].position - centre).norm()) first = i;
  return first;
}

// The viewpoints that define the visible surface: every dataset camera, and with --poses free
// also omnidirectional viewpoints every 0.3 m of the reachable free space (agents may then stand
// anywhere there and look anywhere).
std::vector<Viewpoint> GroundTruthViewpoints(const std::vector<Pose>& dataset, const ReachableSpace& space,
                                             bool free_poses) {
  std::vector<Viewpoint> views;
  for (const Pose& p : dataset) views.push_back({p, false});
  if (free_poses)
    for (const Eigen::Vector3d& node : space.nodes) {
      const Eigen::Vector3d cell = node / space.spacing;
      auto on_lattice = [](double c) { return std::llround(c) % 3 == 0; };
      if (on_lattice(cell.x()) && on_lattice(cell.y()) && on_lattice(cell.z()))
        views.push_back({Pose::FromPositionYawPitch(node, 0), true});
    }
  return views;
}

// Everything a run needs about the scene: meshes for rendering and metrics, ground truth, dataset.
struct World {
  const TriangleMesh& mesh;
  EmbreeDevice device;
  MeshScene render_scene;
  MeshSurface surface;
  PinholeCamera camera;
  std::vector<Pose> dataset;
  ReachableSpace reachable;
  SurfaceVisibility visibility;         // the visible surface: point errors look their cells up
  std::vector<Eigen::Vector3d> truth;   // the visible ground-truth samples
  std::size_t mesh_samples = 0;         // samples of the whole mesh (truth keeps the visible ones)
  SnapErrors random_snapping;           // snapping 10,000 random reachable poses
  double seconds = 0;                   // to build all this
  World(const TriangleMesh& m, const ExperimentOptions& options)
      : World(m, options, DatasetFor(options)) {}
  World(const TriangleMesh& m, const ExperimentOptions& options, const DatasetOptions& d)
      : mesh(m), render_scene(device, m), surface(m), dataset(MakeDataset(m, surface, d)) {
    const Clock::time_point t0 = Clock::now();
    camera.far = 8.0;
    reachable = FindReachableSpace(m, surface, dataset[CentralPose(m, dataset)].position, d.clearance, 0.1);
    const std::vector<Viewpoint> views = GroundTruthViewpoints(dataset, reachable, !options.snap_to_dataset);
    VisibilityOptions visibility_options;
    visibility_options.cell_size = options.visibility_cell;
    visibility_options.camera = camera;
    visibility = ComputeSurfaceVisibility(render_scene, views, visibility_options);
    // The samples depend on the dataset seed, not the run seed: every seed scores against one truth.
    const std::vector<Eigen::Vector3d> samples = SampleSurface(m, 400.0, d.seed);
    mesh_samples = samples.size();
    truth = VisibleSamples(render_scene, surface, views, samples, visibility_options);
    random_snapping = MeasureSnapping(dataset, reachable, surface, d.clearance, options.snap_rotation_weight, 10000, 7,
                                      d.fixed_height ? &d.height : nullptr);
    seconds = Seconds(t0);
    std::cerr << "[experiment] ground truth: " << truth.size() << " of " << mesh_samples << " mesh samples visible from "
              << views.size() << " viewpoints; dataset of " << dataset.size() << " poses, random poses snap within "
              << std::setprecision(3) << random_snapping.position_median << " m / "
              << random_snapping.rotation_median * 180 / M_PI << " deg (median); " << seconds << " s\n";
  }
};

// One run of one planner: the map, the agents, the pairs so far.
struct Run {
  const World& world;
  const ExperimentOptions& options;
  std::string planner, label;
  double gamma;
  VoxelMap map;
  IntegrationReport pending;  // changes since the SMC last looked
  int pairs = 0;
  int short_pairs = 0;        // pairs with a baseline under kShortBaseline
  int time_capped_plans = 0;  // planning calls stopped by plan_seconds (machine-dependent)
  std::vector<double> snap_position, snap_rotation;  // per snapped move, its errors
  int target_pairs;           // pairs this run makes (the batch baseline makes batch_pairs)
  double path_length = 0;
  std::string mode = "-";
  double spread = 0;
  double smc_seconds = 0, plan_seconds = 0, sensor_seconds = 0;
  std::vector<std::vector<Pose>> trajectories;  // per agent, every pose it took
  std::vector<MetricsRow> rows;
  std::ostringstream pair_log;  // pairs.csv rows
  Clock::time_point start = Clock::now();

  Run(const World& w, const ExperimentOptions& o, std::string name, double g)
      : world(w), options(o), planner(std::move(name)), label(RunLabel(planner, g, o.gammas.size() > 1)), gamma(g),
        target_pairs(planner == "batch" ? o.batch_pairs : o.pairs) {}

  // The last views rendered, by pose. A pair's older view is usually the newer view of a pair
  // before it (batch: always; an agent: the pose it left), and rendering was half of a pair's
  // cost. Rendering is a pure function of the pose, so the images are the same either way.
  std::deque<std::pair<Pose, std::shared_ptr<const RenderedImage>>> rendered;

  std::shared_ptr<const RenderedImage> View(const Pose& pose) {
    for (const auto& [seen, image] : rendered)
      if (seen.position == pose.position && seen.rotation.coeffs() == pose.rotation.coeffs()) return image;
    RenderOptions render;
    render.depth_only = options.synthetic_sensor;  // the synthetic sensor needs no texture
    auto image = std::make_shared<const RenderedImage>(Render(world.render_scene, pose, world.camera, render));
    rendered.emplace_back(pose, image);
    if (rendered.size() > 2 * std::size_t(options.agents)) rendered.pop_front();
    return image;
  }

  void Reconstruct(const Pose& left, const Pose& right) {
    const Clock::time_point t0 = Clock::now();
    const std::shared_ptr<const RenderedImage> left_view = View(left), right_view = View(right);
    const RenderedImage& a = *left_view;
    const RenderedImage& b = *right_view;
    ReconstructionResult result;
    if (options.synthetic_sensor) {
      result = SimulatePair({a.width, a.height, a.depth}, {b.width, b.height, b.depth}, left, right, world.camera,
                            ReconstructionOptions{}, options.seed + std::uint64_t(pairs));
    } else {
      result = ReconstructPair({a.width, a.height, a.gray}, {b.width, b.height, b.gray}, left, right, world.camera);
    }
    AppendChanges(IntegrateReconstruction(&map, result, left, right), &pending);
    sensor_seconds += Seconds(t0);
    ++pairs;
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
             << r.degenerate_reason << ',' << short_baseline << '\n';
    const int every = planner == "batch" ? std::max(options.metrics_every, options.batch_pairs / 20) : options.metrics_every;
    if (pairs % every == 0 || pairs == target_pairs || (planner == "batch" && pairs == options.pairs)) Measure();
  }

  std::vector<Eigen::Vector3d> Points() const {
    std::vector<Eigen::Vector3d> points;
    for (const auto& [key, stored] : map.point_store())
      for (const MapPoint& p : stored) points.push_back(p.mean);
    return points;
  }

  void Measure() {
    const std::vector<Eigen::Vector3d> points = Points();
    MetricsOptions metrics_options;
    metrics_options.inlier_threshold = options.inlier_threshold;
    const ReconstructionMetrics m = ComputeMetrics(points, world.surface, world.truth, metrics_options, world.visibility);
    rows.push_back({planner, gamma, pairs, m.coverage, m.mean_inlier_error, m.outlier_ratio, points.size(), path_length,
                    Seconds(start), smc_seconds, plan_seconds, sensor_seconds, mode, short_pairs, spread});
    std::cerr << "[experiment] " << label << ": pair " << pairs << " of " << target_pairs << ", coverage " << std::fixed
              << std::setprecision(3) << m.coverage << ", outliers " << m.outlier_ratio << ", " << std::setprecision(2)
              << double(pairs) / std::max(1e-9, Seconds(start)) << " pairs/s\n";
  }

  // The space an agent's body occupies is free, as a robot knows: voxels within the planners'
  // clearance of an agent that are not empty (reconstruction outliers, or space no pair carved)
  // are set empty. Without it a planner refuses a start in collision, or the SMC finds no free
  // space around an agent whose pair gave no points, and the agent never moves again.
  std::size_t footprint_cleared = 0;
  std::string stop_reason = "done";
  void ClearFootprint(const Eigen::Vector3d& position) {
    const IntegrationReport report = ClearRobotFootprint(&map, position, NavigabilityOptions{});
    footprint_cleared += report.state_changes.size();
    AppendChanges(report, &pending);
  }

  // Moves an agent; the volume its body swept on the way is free as well (it flew through it),
  // sampled every half voxel. Applied to every run alike, the batch baseline included.
  void Move(std::size_t agent, const Pose& to) {
    const Eigen::Vector3d from = trajectories[agent].back().position;
    const double length = (to.position - from).norm();
    path_length += length;
    trajectories[agent].push_back(to);
    const int steps = std::max(1, int(std::ceil(length / (0.5 * map.resolution()))));
    for (int k = 1; k <= steps; ++k) ClearFootprint(from + (to.position - from) * (double(k) / steps));
  }

  // The outputs a viewer opens: points coloured by their distance to the surface (blue 0 to red
  // d_i, grey beyond: outliers), and the agents' trajectories as edges.
  void WritePly() const {
    PlyPointSet cloud;
    cloud.points = Points();
    // The error against the visible surface; -1 where the closest surface is unseen (an outlier).
    const std::vector<double> distance = PointErrors(cloud.points, world.surface, world.visibility);
    std::vector<float> error(distance.size());
    for (std::size_t i = 0; i < distance.size(); ++i) {
      error[i] = std::isfinite(distance[i]) ? float(distance[i]) : -1.0f;
      cloud.colors.push_back(distance[i] > options.inlier_threshold ? std::array<std::uint8_t, 3>{128, 128, 128}
                                                                    : RampColor(distance[i] / options.inlier_threshold));
    }
    cloud.scalars.emplace_back("error", std::move(error));
    SavePly(cloud, options.out / (label + "_reconstruction.ply"));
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
  }
};

// The particle sets of all agents, coloured by weight (relative to the best).
void WriteParticles(const std::vector<std::unique_ptr<SmcGoalEstimator>>& smc, const std::filesystem::path& path) {
  PlyPointSet set;
  std::vector<float> weights, agents;
  double best = 1e-12;
  for (const auto& s : smc)
    for (const Particle& p : s->particles()) best = std::max(best, p.weight);
  for (std::size_t a = 0; a < smc.size(); ++a)
    for (const Particle& p : smc[a]->particles()) {
      set.points.push_back(p.pose.position);
      set.colors.push_back(RampColor(p.weight / best));
      weights.push_back(float(p.weight));
      agents.push_back(float(a));
    }
  set.scalars.emplace_back("weight", std::move(weights));
  set.scalars.emplace_back("agent", std::move(agents));
  SavePly(set, path);
}

// The index of the first dataset pose after `i` along the route at least `baseline` from it, if
// it comes before the route jumps (a gap over 0.6 m: the route skipped through furniture or moved
// to its next sweep). The batch baseline's pairs follow this rule.
std::optional<std::size_t> PairPartner(const std::vector<Pose>& dataset, std::size_t i, double baseline) {
  for (std::size_t j = i + 1; j < dataset.size(); ++j) {
    const double d = (dataset[j].position - dataset[i].position).norm();
    if ((dataset[j].position - dataset[j - 1].position).norm() > 0.6) return std::nullopt;
    if (d >= baseline) return j;
  }
  return std::nullopt;
}

// Batch: `batch_pairs` pairs evenly spaced along the dataset route, each a pose and its partner
// 0.25 m further on (the flight's own consecutive views, as VisualSFM would match them).
void RunBatch(Run* run) {
  const std::vector<Pose>& d = run->world.dataset;
  std::vector<std::pair<std::size_t, std::size_t>> chosen;
  const double stride = double(d.size() - 1) / run->options.batch_pairs;
  for (int k = 0; k < run->options.batch_pairs; ++k) {
    const std::size_t i = std::size_t(std::lround(k * stride));
    if (const auto j = PairPartner(d, i, 0.25)) chosen.emplace_back(i, *j);
  }
  if (chosen.empty()) throw std::runtime_error("batch: the dataset has no pair 0.25 m apart");
  run->target_pairs = int(chosen.size());
  run->trajectories.assign(1, {d[chosen[0].first]});
  run->ClearFootprint(d[chosen[0].first].position);
  for (const auto& [i, j] : chosen) {
    if (i != chosen[0].first) run->Move(0, d[i]);
    run->Move(0, d[j]);
    run->Reconstruct(d[i], d[j]);
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
}

// The initial pair: the dataset pose nearest the middle of the scene and the first one after it
// along the route that is at least 0.25 m away.
std::vector<Pose> InitialPoses(const World& world, int agents) {
  const std::size_t first = CentralPose(world.mesh, world.dataset);
  std::vector<Pose> poses = {world.dataset[first]};
  for (std::size_t i = first + 1; int(poses.size()) < agents; ++i) {
    const Pose& candidate = world.dataset[i % world.dataset.size()];
    if (i % world.dataset.size() == first) throw std::runtime_error("the dataset has no pose 0.25 m from the start");
    if ((candidate.position - poses.back().position).norm() >= 0.25) poses.push_back(candidate);
  }
  return poses;
}

void RunActive(Run* run) {
  const World& world = run->world;
  const ExperimentOptions& options = run->options;
  std::vector<Pose> agents = InitialPoses(world, options.agents);
  for (const Pose& a : agents) run->trajectories.push_back({a});
  run->Reconstruct(agents[0], agents[1]);
  for (const Pose& a : agents) run->ClearFootprint(a.position);
  const EmbreeDevice device;
  MapScene scene(device, run->map);
  NbvCostOptions cost_options;
  cost_options.gamma = run->gamma;
  const NbvCostEvaluator evaluator(scene, world.camera, cost_options);
  StateSpaceOptions goal_space, plan_space;
  goal_space.space = options.goal_space;
  plan_space.space = options.plan_space;
  goal_space.se2_height = plan_space.se2_height = options.camera_height;
  std::vector<std::unique_ptr<SmcGoalEstimator>> smc;
  for (std::size_t i = 0; i < agents.size(); ++i) {
    SmcOptions o;
    o.particles = options.particles;
    o.state_space = goal_space;
    o.seed = options.seed + 17 * i;
    smc.push_back(std::make_unique<SmcGoalEstimator>(o));
  }
  int stalls = 0, iteration = 0;
  std::vector<std::string> last_still;
  while (run->pairs < options.pairs && stalls < 5) {
    ++iteration;
    Clock::time_point t0 = Clock::now();
    scene.Rebuild(run->map);
    std::vector<Pose> goals = agents;
    run->spread = 0;
    for (std::size_t i = 0; i < agents.size(); ++i) {
      const SmcIterationReport report = smc[i]->Iterate(run->map, evaluator, agents[i].position, true, &run->pending);
      if (report.status == SmcIterationReport::Status::kOk && smc[i]->goal()) goals[i] = smc[i]->goal()->pose;
      run->spread += report.spread / double(agents.size());
    }
    run->pending = IntegrationReport{};
    run->smc_seconds += Seconds(t0);
    if (std::find(options.particle_snapshots.begin(), options.particle_snapshots.end(), iteration) !=
        options.particle_snapshots.end())
      WriteParticles(smc, options.out / (run->label + "_particles_iter" + std::to_string(iteration) + ".ply"));
    t0 = Clock::now();
    // Each planner proposes the first pose of its path per agent; one rule executes them all.
    std::vector<std::optional<Pose>> first(agents.size());
    std::vector<bool> holds(agents.size(), false);  // a collaborative partner holds still
    std::vector<std::string> why_still(agents.size(), "the planner's first pose is its current pose");
    int mover = -1, partner = -1;
    auto moved = [](const Pose& a, const Pose& b) {
      return (a.position - b.position).norm() > 1e-6 || a.rotation.angularDistance(b.rotation) > 1e-6;
    };
    if (run->planner == "scenic") {
      std::vector<AgentPlanInput> inputs;
      for (std::size_t i = 0; i < agents.size(); ++i)
        inputs.push_back({agents[i], goals[i], [&smc, i](std::mt19937_64* rng) { return smc[i]->SampleForPlanner(rng); }});
      CollaborationOptions c;
      c.planner.step = options.step;
      c.planner.max_angle_step = options.max_angle_step;
      c.planner.state_space = plan_space;
      c.planner.stereo.alpha = options.alpha;
      c.planner.stereo.sigma_baseline = options.weight_baseline;
      c.planner.stereo.sigma_vergence = options.weight_vergence;
      c.planner.stereo.sigma_intersection = options.weight_intersection;
      c.planner.seed = options.seed + std::uint64_t(iteration);
      c.budget.max_iterations = options.plan_iterations;
      c.budget.time_budget = options.plan_seconds;
      c.budget.goal_tolerance = options.step;
      const CollaborationDecision decision = PlanJoint(run->map, inputs, c);
      for (std::size_t i = 0; i < agents.size(); ++i) {
        if (moved(decision.next_poses[i], agents[i])) first[i] = decision.next_poses[i];
        if (decision.sfm_paths[i].seconds >= options.plan_seconds) ++run->time_capped_plans;
        if (!decision.sfm_paths[i].Solved() && decision.sfm_paths[i].status != PlanResult::Status::kPartial)
          why_still[i] = std::string("its SfM plan: ") + ToString(decision.sfm_paths[i].status);
      }
      mover = decision.mover;
      partner = decision.partner;
      if (partner >= 0) holds[std::size_t(partner)] = true;
      run->mode = decision.mode == CollaborationDecision::Mode::kCollaborativeStereo ? "stereo" : "sfm";
    } else if (run->planner == "nbv-direct") {
      // Straight to each agent's NBV, whatever lies between (no path, no stereo cost).
      for (std::size_t i = 0; i < agents.size(); ++i) first[i] = goals[i];
      run->mode = "sfm";
    } else if (run->planner == "random") {
      // A random reachable pose one step away (the agent's own SMC set gives reachability).
      for (std::size_t i = 0; i < agents.size(); ++i) {
        std::mt19937_64 rng(options.seed + 7919 * std::uint64_t(iteration) + i);
        for (int attempt = 0; attempt < 50; ++attempt) {
          const Pose candidate = PerturbPose(plan_space, agents[i], options.step / std::sqrt(3.0), 0.5, 0.1, &rng);
          if (smc[i]->Reachable(candidate.position)) {
            first[i] = candidate;
            break;
          }
        }
      }
      run->mode = "sfm";
    } else {
      OmplPlannerOptions o;
      o.algorithm = run->planner == "prm" ? OmplPlannerOptions::Algorithm::kPrm : OmplPlannerOptions::Algorithm::kRrtStar;
      o.range = options.step;
      o.state_space = plan_space;
      o.seed = options.seed * 1000003 + std::uint64_t(iteration) * 31 + 1;
      for (std::size_t i = 0; i < agents.size(); ++i) {
        o.seed += 7;
        OmplPlanner planner(run->map, o);
        PlanRequest request;
        request.start = agents[i];
        request.goal = goals[i];
        request.goal_tolerance = options.step;
        request.max_iterations = options.plan_iterations;
        request.time_budget = options.plan_seconds;
        const PlanResult result = planner.Solve(request);
        if (result.seconds >= options.plan_seconds) ++run->time_capped_plans;
        if (result.path.size() < 2) why_still[i] = std::string("its plan: ") + ToString(result.status);
        if (result.path.size() >= 2) first[i] = result.path[1];
      }
      run->mode = "sfm";
    }
    // The execution rule (planning/execution.h), then snapping to the dataset.
    const Navigability navigability(run->map, NavigabilityOptions{});
    ExecutionRule rule;
    rule.step = options.step;
    rule.max_angle_step = options.max_angle_step;
    std::vector<Pose> next = agents;
    for (std::size_t i = 0; i < agents.size(); ++i) {
      if (holds[i] || (mover >= 0 && int(i) != mover)) continue;
      const bool goal_free = navigability.IsMotionFree(agents[i].position, goals[i].position);
      next[i] = ExecutedMove(plan_space, agents[i], first[i], goals[i], goal_free, rule);
    }
    run->plan_seconds += Seconds(t0);
    if (options.snap_to_dataset)
      for (std::size_t i = 0; i < next.size(); ++i) {
        // A planned move never snaps back onto the agent's own pose: planning again from the same
        // state gives the same step, and the agent would never move again.
        if (!moved(next[i], agents[i])) continue;
        const Pose planned = next[i];
        next[i] = SnapToDataset(world.dataset, planned, options.snap_rotation_weight, &agents[i]);
        run->snap_position.push_back((next[i].position - planned.position).norm());
        run->snap_rotation.push_back(next[i].rotation.angularDistance(planned.rotation));
      }
    last_still = why_still;
    const int before = run->pairs;
    if (mover >= 0) {
      const std::size_t m = std::size_t(mover), p = std::size_t(partner);
      if ((next[m].position - agents[m].position).norm() > 1e-6) {
        run->Move(m, next[m]);
        agents[m] = next[m];
        run->Reconstruct(agents[m], agents[p]);
      }
    } else {
      for (std::size_t i = 0; i < agents.size() && run->pairs < options.pairs; ++i) {
        if ((next[i].position - agents[i].position).norm() < 1e-6) continue;
        run->Move(i, next[i]);
        run->Reconstruct(agents[i], next[i]);
        agents[i] = next[i];
      }
    }
    for (const Pose& a : agents) run->ClearFootprint(a.position);  // after the new pair's outliers
    stalls = run->pairs == before ? stalls + 1 : 0;
  }
  if (stalls >= 5)
  {
    std::cerr << "[experiment] " << run->label << ": stopped after " << run->pairs
              << " pairs: no agent moved in 5 iterations (last:";
    for (std::size_t i = 0; i < last_still.size(); ++i) std::cerr << " agent " << i << ": " << last_still[i] << ";";
    std::cerr << ")\n";
    run->stop_reason = "stalled";
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
  WriteParticles(smc, options.out / (run->label + "_particles_iter" + std::to_string(iteration) + ".ply"));
}

}  // namespace

std::string RunLabel(const std::string& planner, double gamma, bool sweep) {
  if (!sweep || planner == "batch") return planner;
  std::ostringstream label;
  label << planner << "_gamma" << gamma;
  return label.str();
}

void ExperimentOptions::Check() const {
  if (preset != "paper" && preset != "ground") throw std::invalid_argument("ExperimentOptions.preset must be paper or ground");
  if (planners.empty()) throw std::invalid_argument("ExperimentOptions.planners is empty");
  for (const auto& p : planners)
    if (p != "scenic" && p != "rrtstar" && p != "prm" && p != "batch" && p != "nbv-direct" && p != "random")
      throw std::invalid_argument("ExperimentOptions.planners: unknown planner '" + p +
                                  "' (scenic, rrtstar, prm, batch, nbv-direct, random)");
  if (agents < 2 || agents > 8) throw std::invalid_argument("ExperimentOptions.agents must be in [2, 8]");
  if (pairs < 2) throw std::invalid_argument("ExperimentOptions.pairs must be >= 2");
  dataset.Check();
  if (dataset.poses < 10) throw std::invalid_argument("ExperimentOptions.dataset.poses must be >= 10");
  if (!(snap_rotation_weight >= 0) || !std::isfinite(snap_rotation_weight))
    throw std::invalid_argument("ExperimentOptions.snap_rotation_weight must be finite and >= 0");
  if (!(max_angle_step > 0 && max_angle_step <= M_PI)) throw std::invalid_argument("ExperimentOptions.max_angle_step must be in (0, pi]");
  if (plan_iterations < 1) throw std::invalid_argument("ExperimentOptions.plan_iterations must be >= 1");
  if (!(visibility_cell > 0.001 && visibility_cell < 1)) throw std::invalid_argument("ExperimentOptions.visibility_cell must be in (0.001, 1) m");
  if (batch_pairs < 1) throw std::invalid_argument("ExperimentOptions.batch_pairs must be >= 1");
  if (particles < 10) throw std::invalid_argument("ExperimentOptions.particles must be >= 10");
  if (gammas.empty()) throw std::invalid_argument("ExperimentOptions.gammas is empty");
  for (double g : gammas)
    if (!(g >= 0 && g <= 1)) throw std::invalid_argument("ExperimentOptions.gammas: each gamma must be in [0, 1]");
  if (!(alpha > 0.5 && std::isfinite(alpha))) throw std::invalid_argument("ExperimentOptions.alpha must be > 0.5");
  for (double w : {weight_baseline, weight_vergence, weight_intersection})
    if (!(w >= 0 && std::isfinite(w))) throw std::invalid_argument("ExperimentOptions.weight_*: must be finite and >= 0");
  if (!(inlier_threshold > 0 && std::isfinite(inlier_threshold)))
    throw std::invalid_argument("ExperimentOptions.inlier_threshold must be positive");
  if (!std::isfinite(camera_height)) throw std::invalid_argument("ExperimentOptions.camera_height must be finite");
  if (!(step > 0.01 && step < 5)) throw std::invalid_argument("ExperimentOptions.step must be in (0.01, 5) m");
  if (!(plan_seconds > 0 && plan_seconds <= 600)) throw std::invalid_argument("ExperimentOptions.plan_seconds must be in (0, 600]");
  if (metrics_every < 1) throw std::invalid_argument("ExperimentOptions.metrics_every must be >= 1");
  if (out.empty()) throw std::invalid_argument("ExperimentOptions.out is empty");
}

void ApplyPreset(const std::string& name, ExperimentOptions* options) {
  if (name == "paper") {
    options->goal_space = StateSpace::kYaw;
    options->plan_space = StateSpace::kSe3;
    options->alpha = 3.0;
    options->gammas = {0.7};
    options->inlier_threshold = 0.05;
    options->agents = 2;
  } else if (name == "ground") {
    options->goal_space = StateSpace::kSe2;
    options->plan_space = StateSpace::kSe2;
    options->camera_height = 0.5;
    options->alpha = 7.0;
    options->gammas = {0.7};
    options->inlier_threshold = 0.10;
    options->agents = 2;
  } else {
    throw std::invalid_argument("unknown preset '" + name + "' (paper, ground)");
  }
  options->weight_baseline = options->weight_vergence = options->weight_intersection = 1.0;
  options->preset = name;
}

std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options) {
  options.Check();
  std::filesystem::create_directories(options.out);
  const World world(scene, options);
  {
    PlyPointSet truth;
    truth.points = world.truth;
    SavePly(truth, options.out / "ground_truth.ply");
    PlyPointSet dataset;
    for (std::size_t i = 0; i < world.dataset.size(); ++i) {
      if (i > 0) dataset.edges.push_back({int(i) - 1, int(i)});
      dataset.points.push_back(world.dataset[i].position);
    }
    SavePly(dataset, options.out / "dataset.ply");
  }
  std::vector<MetricsRow> all;
  std::string pair_rows;
  nlohmann::json summary;
  summary["version"] = kVersion;
  {
    const SnapErrors& e = world.random_snapping;
    summary["ground_truth"] = {{"mesh_samples", world.mesh_samples}, {"visible_samples", world.truth.size()},
                               {"visible_fraction", world.mesh_samples ? double(world.truth.size()) / world.mesh_samples : 0.0},
                               {"seconds", world.seconds}};
    summary["dataset"] = {{"poses", world.dataset.size()},
                          {"random_snapping", {{"poses", e.count}, {"position_median_m", e.position_median},
                                               {"position_p90_m", e.position_p90},
                                               {"rotation_median_deg", e.rotation_median * 180 / M_PI},
                                               {"rotation_p90_deg", e.rotation_p90 * 180 / M_PI}}}};
  }
  summary["seed"] = options.seed;
  summary["parameters"] = {{"preset", options.preset}, {"agents", options.agents}, {"pairs", options.pairs},
                           {"dataset_poses", options.dataset.poses}, {"dataset_sweeps", options.dataset.sweeps},
                           {"snap_rotation_weight", options.snap_rotation_weight}, {"batch_pairs", options.batch_pairs},
                           {"max_angle_step", options.max_angle_step}, {"plan_iterations", options.plan_iterations},
                           {"visibility_cell", options.visibility_cell},
                           {"particles", options.particles}, {"gammas", options.gammas}, {"alpha", options.alpha},
                           {"weights", {options.weight_baseline, options.weight_vergence, options.weight_intersection}},
                           {"inlier_threshold", options.inlier_threshold},
                           {"goal_space", ToString(options.goal_space)}, {"plan_space", ToString(options.plan_space)},
                           {"camera_height", options.camera_height}, {"step", options.step},
                           {"plan_seconds", options.plan_seconds},
                           {"sensor", options.synthetic_sensor ? "synthetic" : "images"},
                           {"poses", options.snap_to_dataset ? "dataset" : "free"}};
  bool batch_done = false;
  for (double gamma : options.gammas) {
    for (const std::string& planner : options.planners) {
      if (planner == "batch" && batch_done) continue;  // batch does not depend on gamma
      Run run(world, options, planner, gamma);
      if (planner == "batch") {
        RunBatch(&run);
        batch_done = true;
      } else {
        RunActive(&run);
      }
      run.WritePly();
      const MetricsRow& last = run.rows.back();
      nlohmann::json result = {{"planner", planner}, {"gamma", gamma}, {"pairs", last.pairs},
                               {"coverage", last.coverage}, {"mean_error", last.mean_error},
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
      if (planner != "batch") result["footprint_voxels_cleared"] = run.footprint_cleared;
      result["short_baseline_pairs"] = run.short_pairs;
      result["short_baseline_fraction"] = run.pairs ? double(run.short_pairs) / run.pairs : 0.0;
      result["time_capped_plans"] = run.time_capped_plans;
      if (!run.snap_position.empty()) {
        const SnapErrors e = SummariseSnapErrors(run.snap_position, run.snap_rotation);
        result["snapping"] = {{"moves", e.count}, {"position_median_m", e.position_median},
                              {"position_p90_m", e.position_p90}, {"rotation_median_deg", e.rotation_median * 180 / M_PI},
                              {"rotation_p90_deg", e.rotation_p90 * 180 / M_PI}};
      }
      result["stopped"] = run.stop_reason;
      result["views"] = planner == "batch" ? 2 * last.pairs : last.pairs + options.agents - 1;
      if (planner == "batch")
        for (const MetricsRow& row : run.rows)
          if (row.pairs == options.pairs) result["coverage_at_active_pairs"] = row.coverage;
      summary["planners"][run.label] = result;
      all.insert(all.end(), run.rows.begin(), run.rows.end());
      pair_rows += run.pair_log.str();
    }
  }
  std::ostringstream csv;
  csv << "planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,gamma,smc_seconds,plan_seconds,"
         "sensor_seconds,mode,short_baseline_pairs,particle_spread\n";
  for (const MetricsRow& r : all)
    csv << r.planner << ',' << r.pairs << ',' << r.coverage << ',' << r.mean_error << ',' << r.outlier_ratio << ','
        << r.points << ',' << r.path_length << ',' << r.seconds << ',' << r.gamma << ',' << r.smc_seconds << ','
        << r.plan_seconds << ',' << r.sensor_seconds << ',' << r.mode << ',' << r.short_pairs << ',' << r.particle_spread << '\n';
  WriteFileAtomically(options.out / "metrics.csv", csv.str());
  WriteFileAtomically(options.out / "summary.json", summary.dump(2) + "\n");
  WriteFileAtomically(options.out / "pairs.csv",
                      "planner,gamma,pair,baseline_m,rotation_deg,baseline_to_axis_deg,matched,kept,"
                      "rejected_small_angle,rejected_forward_backward,degenerate,short_baseline\n" + pair_rows);
  return all;
}

}  // namespace scenic
