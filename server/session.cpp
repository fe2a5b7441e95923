#include "server/session.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "geometry/navigability.h"
#include "geometry/point_fusion.h"
#include "planning/ompl_planners.h"
#include "planning/scenic_planner.h"

namespace scenic::server {
namespace {

double SecondsLeft(Deadline deadline) {
  return std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
}

void RequireTime(Deadline deadline, const char* what) {
  if (SecondsLeft(deadline) <= 0) throw TimeoutError(std::string(what) + ": the request's time budget ran out before it started");
}

constexpr std::size_t kMaxPendingChanges = 2'000'000;  // beyond this an agent re-scores all particles

}  // namespace

void SessionConfig::Check() const {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("configure: " + field + " " + why);
  };
  if (!(resolution >= 0.005 && resolution <= 1.0)) fail("resolution", "must be in [0.005, 1] m");
  try {
    camera.Check();
  } catch (const std::invalid_argument& e) {
    fail("camera", e.what());
  }
  if (agents.empty() || agents.size() > 16) fail("agents", "must list 1 to 16 agents");
  for (std::size_t i = 0; i < agents.size(); ++i)
    if (!agents[i].IsFinite()) fail("agents[" + std::to_string(i) + "]", "pose must be finite");
  if (!(alpha > 0.5 && alpha < 100)) fail("alpha", "must be in (0.5, 100)");
  if (!(gamma >= 0 && gamma <= 1)) fail("gamma", "must be in [0, 1]");
  for (double w : {weight_baseline, weight_vergence, weight_intersection})
    if (!(w >= 0 && w < 1e6)) fail("weights", "must be finite and >= 0");
  if (!std::isfinite(se2_height)) fail("se2_height", "must be finite");
  if (particles < 10 || particles > 100000) fail("particles", "must be in [10, 100000]");
  if (!(robot_radius >= 0 && robot_radius <= 5)) fail("robot_radius", "must be in [0, 5] m");
  if (!(step > 0.01 && step <= 5)) fail("step", "must be in (0.01, 5] m");
}

Session::Session(const SessionConfig& config) : config_(config), map_([&] {
  config.Check();
  VoxelMapOptions o;
  o.resolution = config.resolution;
  return o;
}()) {
  scene_ = std::make_unique<MapScene>(device_, map_);
  NbvCostOptions cost;
  cost.gamma = config_.gamma;
  evaluator_ = std::make_unique<NbvCostEvaluator>(*scene_, config_.camera, cost);
  for (std::size_t i = 0; i < config_.agents.size(); ++i) {
    auto agent = std::make_unique<Agent>();
    agent->pose = config_.agents[i];
    SmcOptions o;
    o.particles = config_.particles;
    o.state_space.space = config_.state_space;
    o.state_space.se2_height = config_.se2_height;
    o.navigability.robot_radius = config_.robot_radius;
    o.seed = config_.seed + 17 * i;
    agent->smc = std::make_unique<SmcGoalEstimator>(o);
    agents_.push_back(std::move(agent));
  }
}

void Session::CheckAgent(int agent) const {
  if (agent < 0 || std::size_t(agent) >= agents_.size())
    throw std::invalid_argument("agent " + std::to_string(agent) + " does not exist (the session has " +
                                std::to_string(agents_.size()) + ")");
}

void Session::SetAgentPose(int agent, const Pose& pose) {
  CheckAgent(agent);
  if (!pose.IsFinite()) throw std::invalid_argument("pose must be finite");
  std::lock_guard lock(poses_mutex_);
  agents_[std::size_t(agent)]->pose = pose;
}

Pose Session::AgentPose(int agent) const {
  CheckAgent(agent);
  std::lock_guard lock(poses_mutex_);
  return agents_[std::size_t(agent)]->pose;
}

void Session::AfterMapChange(const IntegrationReport& report) {
  scene_->Rebuild(map_);
  ++version_;
  for (auto& agent : agents_) {
    if (agent->pending_overflow) continue;
    AppendChanges(report, &agent->pending);
    if (agent->pending.state_changes.size() + agent->pending.points_changed.size() > kMaxPendingChanges) {
      agent->pending = IntegrationReport{};
      agent->pending_overflow = true;
    }
  }
}

ObservationResult Session::ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Matrix3d>& covariances,
                                         const std::vector<Eigen::Vector3d>& origins) {
  if (points.size() != covariances.size())
    throw std::invalid_argument("observe_points: " + std::to_string(points.size()) + " points but " +
                                std::to_string(covariances.size()) + " covariances");
  // Validate everything first: a rejected request changes nothing (Integrate itself would skip
  // bad points and apply the rest).
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite() || !map_.KeyOf(points[i]))
      throw std::invalid_argument("observe_points: points[" + std::to_string(i) + "] is not finite or outside the map");
    if (!covariances[i].allFinite() || !IsSymmetricPositiveDefinite(covariances[i]))
      throw std::invalid_argument("observe_points: covariances[" + std::to_string(i) + "] is not symmetric positive definite");
  }
  for (std::size_t i = 0; i < origins.size(); ++i)
    if (!origins[i].allFinite() || !map_.KeyOf(origins[i]))
      throw std::invalid_argument("observe_points: origins[" + std::to_string(i) + "] is not finite or outside the map");
  std::unique_lock lock(map_mutex_);
  ObservationResult result;
  result.report = map_.Integrate(points, covariances, origins);
  AfterMapChange(result.report);
  result.map_version = version_;
  return result;
}

ObservationResult Session::ObserveImages(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                         const Pose& right_pose, const std::vector<int>& agents_of_pair) {
  for (const GrayImage* image : {&left, &right})
    if (image->width != config_.camera.width || image->height != config_.camera.height ||
        image->pixels.size() != std::size_t(image->width) * std::size_t(image->height))
      throw std::invalid_argument("observe_images: an image is " + std::to_string(image->width) + " x " +
                                  std::to_string(image->height) + ", the session camera " +
                                  std::to_string(config_.camera.width) + " x " + std::to_string(config_.camera.height));
  if (!left_pose.IsFinite() || !right_pose.IsFinite()) throw std::invalid_argument("observe_images: poses must be finite");
  if (agents_of_pair.size() > 2) throw std::invalid_argument("observe_images: agents lists at most two agents (left, right)");
  for (int a : agents_of_pair) CheckAgent(a);
  // Matching runs outside the lock: it reads only the images.
  ReconstructionResult reconstruction = ReconstructPair(left, right, left_pose, right_pose, config_.camera);
  ObservationResult result;
  {
    std::unique_lock lock(map_mutex_);
    result.report = IntegrateReconstruction(&map_, reconstruction, left_pose, right_pose);
    // The cameras' bodies are free space (see ClearRobotFootprint), applied in the same step.
    NavigabilityOptions body;
    body.robot_radius = config_.robot_radius;
    for (const Pose* p : {&left_pose, &right_pose}) {
      const IntegrationReport cleared = ClearRobotFootprint(&map_, p->position, body);
      AppendChanges(cleared, &result.report);
    }
    AfterMapChange(result.report);
    result.map_version = version_;
  }
  if (agents_of_pair.size() >= 1) SetAgentPose(agents_of_pair[0], left_pose);
  if (agents_of_pair.size() == 2) SetAgentPose(agents_of_pair[1], right_pose);
  result.reconstruction = reconstruction.report;
  return result;
}

GoalResult Session::Goal(int agent_index, bool force, Deadline deadline) {
  CheckAgent(agent_index);
  RequireTime(deadline, "goal");
  std::shared_lock map_lock(map_mutex_);
  Agent& agent = *agents_[std::size_t(agent_index)];
  std::lock_guard agent_lock(agent.mutex);
  GoalResult result;
  const bool changed = agent.seen_version != version_;
  if (changed || force || !agent.goal) {
    const Pose pose = AgentPose(agent_index);
    const bool first = agent.seen_version == 0;
    const IntegrationReport* changes = first || agent.pending_overflow ? nullptr : &agent.pending;
    result.report = agent.smc->Iterate(map_, *evaluator_, pose.position, changed, changes);
    result.iterated = true;
    agent.seen_version = version_;
    agent.pending = IntegrationReport{};
    agent.pending_overflow = false;
    agent.goal = result.report.status == SmcIterationReport::Status::kOk ? agent.smc->goal() : std::nullopt;
  }
  if (!agent.goal) {
    std::ostringstream why;
    why << "goal: agent " << agent_index << " has no goal: "
        << (result.report.status == SmcIterationReport::Status::kAgentOutsideMap ? "it is outside the known map"
            : result.report.status == SmcIterationReport::Status::kAgentBlocked  ? "its position is not free"
                                                                                  : "no reachable free space is known yet");
    throw PreconditionError(why.str());
  }
  result.goal = *agent.goal;
  const auto& particles = agent.smc->particles();
  result.particles = particles.size();
  for (const Particle& p : particles) {
    result.best_weight = std::max(result.best_weight, p.weight);
    result.mean_weight += p.weight / double(particles.size());
    result.particle_mean += p.pose.position / double(particles.size());
  }
  return result;
}

std::optional<Pose> Session::CurrentGoal(int agent) const {
  const auto& g = agents_[std::size_t(agent)]->goal;
  return g ? std::optional<Pose>(g->pose) : std::nullopt;
}

PoseSampler Session::SamplerOf(int agent) const {
  const SmcGoalEstimator* smc = agents_[std::size_t(agent)]->smc.get();
  return [smc](std::mt19937_64* rng) { return smc->SampleForPlanner(rng); };
}

ScenicPlannerOptions Session::PlannerOptions() const {
  ScenicPlannerOptions o;
  o.step = config_.step;
  o.state_space.space = config_.state_space;
  o.state_space.se2_height = config_.se2_height;
  o.stereo.alpha = config_.alpha;
  o.stereo.sigma_baseline = config_.weight_baseline;
  o.stereo.sigma_vergence = config_.weight_vergence;
  o.stereo.sigma_intersection = config_.weight_intersection;
  o.navigability.robot_radius = config_.robot_radius;
  o.seed = config_.seed;
  return o;
}

PlanResult Session::Path(const PathQuery& query, Deadline deadline) {
  CheckAgent(query.agent);
  if (query.planner != "scenic" && query.planner != "rrtstar" && query.planner != "prm")
    throw std::invalid_argument("path: planner must be scenic, rrtstar or prm");
  RequireTime(deadline, "path");
  std::shared_lock map_lock(map_mutex_);
  Agent& agent = *agents_[std::size_t(query.agent)];
  std::lock_guard agent_lock(agent.mutex);  // the sampler reads the agent's particles
  PlanRequest request;
  request.start = query.start ? *query.start : AgentPose(query.agent);
  const std::optional<Pose> goal = query.goal ? query.goal : CurrentGoal(query.agent);
  if (!goal) throw PreconditionError("path: agent " + std::to_string(query.agent) + " has no goal yet (ask for one with goal, or give \"goal\")");
  request.goal = *goal;
  request.goal_tolerance = config_.step;
  request.time_budget = std::max(1e-3, SecondsLeft(deadline));
  if (query.planner == "scenic") {
    ScenicPlannerOptions o = PlannerOptions();
    o.mode = query.mode;
    if (query.mode == TreeMode::kCollaborative) {
      const int other = query.other_agent >= 0 ? query.other_agent : (query.agent + 1) % int(agents_.size());
      CheckAgent(other);
      if (other == query.agent) throw std::invalid_argument("path: other_agent must differ from agent");
      o.other_agent = AgentPose(other);
    }
    if (agent.smc->particles().empty())
      throw PreconditionError("path: the scenic planner samples the agent's particles: ask for a goal first");
    return ScenicPlanner(map_, SamplerOf(query.agent), o).Solve(request);
  }
  OmplPlannerOptions o;
  o.algorithm = query.planner == "prm" ? OmplPlannerOptions::Algorithm::kPrm : OmplPlannerOptions::Algorithm::kRrtStar;
  o.range = config_.step;
  o.state_space.space = config_.state_space;
  o.state_space.se2_height = config_.se2_height;
  o.navigability.robot_radius = config_.robot_radius;
  o.seed = config_.seed;
  std::lock_guard ompl_lock(ompl_mutex_);
  request.time_budget = std::max(1e-3, SecondsLeft(deadline));
  return OmplPlanner(map_, o).Solve(request);
}

CollaborationDecision Session::PlanJoint(Deadline deadline) {
  if (agents_.size() < 2) throw PreconditionError("plan_joint: the session has one agent");
  RequireTime(deadline, "plan_joint");
  std::shared_lock map_lock(map_mutex_);
  std::vector<std::unique_lock<std::mutex>> agent_locks;  // in index order (the lock order everywhere)
  for (auto& agent : agents_) agent_locks.emplace_back(agent->mutex);
  std::vector<AgentPlanInput> inputs;
  for (std::size_t i = 0; i < agents_.size(); ++i) {
    const std::optional<Pose> goal = CurrentGoal(int(i));
    if (!goal || agents_[i]->smc->particles().empty())
      throw PreconditionError("plan_joint: agent " + std::to_string(i) + " has no goal yet (ask for one with goal)");
    inputs.push_back({AgentPose(int(i)), *goal, SamplerOf(int(i))});
  }
  CollaborationOptions options;
  options.planner = PlannerOptions();
  const double trees = double(agents_.size() * agents_.size());
  options.budget.time_budget = std::max(1e-3, SecondsLeft(deadline) / trees);
  options.budget.goal_tolerance = config_.step;
  return scenic::PlanJoint(map_, inputs, options);
}

std::vector<double> Session::Cost(const std::vector<Pose>& poses, Deadline deadline) const {
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (!poses[i].IsFinite()) throw std::invalid_argument("cost: poses[" + std::to_string(i) + "] is not finite");
  std::shared_lock lock(map_mutex_);
  std::vector<double> costs;
  costs.reserve(poses.size());
  constexpr std::size_t kChunk = 512;  // the deadline is checked between chunks
  for (std::size_t begin = 0; begin < poses.size(); begin += kChunk) {
    RequireTime(deadline, "cost");
    const std::size_t end = std::min(poses.size(), begin + kChunk);
    const std::vector<double> chunk = evaluator_->Evaluate(std::span<const Pose>(poses.data() + begin, end - begin));
    costs.insert(costs.end(), chunk.begin(), chunk.end());
  }
  return costs;
}

MapStats Session::Stats() const {
  std::shared_lock lock(map_mutex_);
  MapStats s;
  s.occupied = map_.NumOccupied();
  s.empty = map_.NumEmpty();
  s.frontier = map_.NumFrontier();
  s.points = map_.NumPoints();
  s.resolution = map_.resolution();
  s.version = version_;
  s.agents = agents_.size();
  return s;
}

void Session::Save(const std::filesystem::path& path) const {
  std::shared_lock lock(map_mutex_);
  map_.Save(path);
}

void Session::Load(const std::filesystem::path& path) {
  VoxelMapOptions o;
  o.resolution = config_.resolution;
  VoxelMap loaded(o);
  loaded.Load(path);  // throws on a broken file; the session's map is untouched
  if (std::abs(loaded.resolution() - config_.resolution) > 1e-12)
    throw std::invalid_argument("load_map: the file's resolution " + std::to_string(loaded.resolution()) +
                                " differs from the session's " + std::to_string(config_.resolution));
  std::unique_lock lock(map_mutex_);
  map_ = std::move(loaded);
  scene_->Rebuild(map_);
  ++version_;
  for (auto& agent : agents_) {
    agent->pending = IntegrationReport{};
    agent->pending_overflow = true;  // everything changed
  }
}

}  // namespace scenic::server
