#include "mission/mission.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "geometry/navigability.h"
#include "geometry/point_fusion.h"
#include "planning/execution.h"

namespace scenic {
namespace {

// OMPL's random generator is process-wide: one OMPL planning call at a time in the process.
std::mutex& OmplMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

struct Mission::Agent {
  Pose pose;
  std::unique_ptr<SmcGoalEstimator> smc;
  std::atomic<int> iterations{0};  // read by round() while other agents iterate
  std::uint64_t seen_version = 0;  // map version of its last iteration (0: never)
  PendingChanges pending;          // changes since then (everything: re-score every particle)
  std::optional<Particle> goal;
  Pose still_at;                   // never-sit: where the agent has kept its position since
  int still_iterations = -1;       // SMC iterations since then (-1: none yet)
  std::vector<Pose> rhnbv_branch;  // rhnbv: the last best branch after its first edge (the next tree's seed)
};

Mission::Mission(const MissionOptions& options, const std::vector<Pose>& agent_poses)
    : options_(options), map_([&] {
        options.Check();
        return options.Map();
      }()) {
  if (agent_poses.empty() || agent_poses.size() > 16)
    throw std::invalid_argument("Mission: 1 to 16 agents, got " + std::to_string(agent_poses.size()));
  for (std::size_t i = 0; i < agent_poses.size(); ++i)
    if (!agent_poses[i].IsFinite()) throw std::invalid_argument("Mission: agent " + std::to_string(i) + "'s pose is not finite");
  scene_ = std::make_unique<MapScene>(device_, map_, options_.Scene());
  free_grid_ = std::make_unique<SharedFreeGrid>(map_, options_.Body());
  evaluator_ = std::make_unique<NbvCostEvaluator>(*scene_, options_.camera, options_.Cost());
  if (options_.gain != ViewGain::kPaper)
    gain_evaluator_ = std::make_unique<ExplorationGainCost>(map_, options_.camera, options_.Gain());
  for (std::size_t i = 0; i < agent_poses.size(); ++i) {
    auto agent = std::make_unique<Agent>();
    agent->pose = agent_poses[i];
    agent->smc = std::make_unique<SmcGoalEstimator>(options_.Smc(int(i)));
    agents_.push_back(std::move(agent));
  }
}

Mission::~Mission() = default;

Mission::Agent& Mission::At(int agent) {
  return const_cast<Agent&>(static_cast<const Mission*>(this)->At(agent));
}

const Mission::Agent& Mission::At(int agent) const {
  if (agent < 0 || std::size_t(agent) >= agents_.size())
    throw std::invalid_argument("agent " + std::to_string(agent) + " does not exist (the mission has " +
                                std::to_string(agents_.size()) + ")");
  return *agents_[std::size_t(agent)];
}

int Mission::round() const {
  int most = 0;
  for (const auto& agent : agents_) most = std::max(most, agent->iterations.load());
  return most;
}

Pose Mission::AgentPose(int agent) const {
  const Agent& a = At(agent);
  std::lock_guard lock(poses_mutex_);
  return a.pose;
}

void Mission::SetAgentPose(int agent, const Pose& pose) {
  Agent& a = At(agent);
  if (!pose.IsFinite()) throw std::invalid_argument("agent " + std::to_string(agent) + ": pose must be finite");
  std::lock_guard lock(poses_mutex_);
  a.pose = pose;
}

const SmcGoalEstimator& Mission::estimator(int agent) const { return *At(agent).smc; }
std::optional<Particle> Mission::goal(int agent) const { return At(agent).goal; }

void PendingChanges::Add(const IntegrationReport& report) {
  if (everything) return;
  AppendChanges(report, &changes);
  const std::size_t size = changes.state_changes.size() + changes.points_changed.size() + changes.frontier_added.size() +
                           changes.frontier_removed.size();
  if (size > kMaxChanges) Everything();
}

void PendingChanges::Everything() {
  changes = IntegrationReport{};
  everything = true;
}

void PendingChanges::Clear() {
  changes = IntegrationReport{};
  everything = false;
}

void Mission::AfterChange(const IntegrationReport& report) {
  ++version_;
  scene_pending_.Add(report);
  for (auto& agent : agents_) agent->pending.Add(report);
}

IntegrationReport Mission::ObservePair(const ReconstructionResult& pair, const Pose& left, const Pose& right) {
  if (!left.IsFinite() || !right.IsFinite()) throw std::invalid_argument("observe pair: poses must be finite");
  IntegrationReport report = IntegrateReconstruction(&map_, pair, left, right);
  AfterChange(report);
  return report;
}

IntegrationReport Mission::ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Matrix3d>& covariances,
                                         const std::vector<Eigen::Vector3d>& origins) {
  if (points.size() != covariances.size())
    throw std::invalid_argument("observe_points: " + std::to_string(points.size()) + " points but " +
                                std::to_string(covariances.size()) + " covariances");
  // Everything is validated first: a rejected observation changes nothing (Integrate itself
  // would skip bad points and apply the rest).
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite() || !map_.KeyOf(points[i]))
      throw std::invalid_argument("observe_points: points[" + std::to_string(i) + "] is not finite or outside the map");
    if (!covariances[i].allFinite() || !IsSymmetricPositiveDefinite(covariances[i]))
      throw std::invalid_argument("observe_points: covariances[" + std::to_string(i) + "] is not symmetric positive definite");
  }
  for (std::size_t i = 0; i < origins.size(); ++i)
    if (!origins[i].allFinite() || !map_.KeyOf(origins[i]))
      throw std::invalid_argument("observe_points: origins[" + std::to_string(i) + "] is not finite or outside the map");
  IntegrationReport report = map_.Integrate(points, covariances, origins);
  AfterChange(report);
  return report;
}

IntegrationReport Mission::ClearFootprint(const Eigen::Vector3d& position) {
  IntegrationReport report = ClearRobotFootprint(&map_, position, options_.Body());
  AfterChange(report);
  return report;
}

Mission::Move Mission::MoveAgent(int agent, const Pose& to) {
  if (!to.IsFinite()) throw std::invalid_argument("move: agent " + std::to_string(agent) + "'s target is not finite");
  const Eigen::Vector3d from = AgentPose(agent).position;
  Move move;
  move.length = (to.position - from).norm();
  SetAgentPose(agent, to);
  const int steps = std::max(1, int(std::ceil(move.length / (0.5 * map_.resolution()))));
  for (int k = 1; k <= steps; ++k)
    move.voxels_cleared += ClearFootprint(from + (to.position - from) * (double(k) / steps)).state_changes.size();
  return move;
}

void Mission::ReplaceMap(VoxelMap map) {
  if (std::abs(map.resolution() - options_.resolution) > 1e-12)
    throw std::invalid_argument("the map's resolution " + std::to_string(map.resolution()) + " differs from the mission's " +
                                std::to_string(options_.resolution));
  map_ = std::move(map);
  ++version_;
  scene_pending_.Everything();
  for (auto& agent : agents_) agent->pending.Everything();
}

std::size_t Mission::scene_boxes() const { return scene_->num_boxes(); }
std::size_t Mission::scene_primitives() const { return scene_->num_runs(); }

void Mission::SyncScene() {
  if (scene_version_ == version_) return;
  const auto t0 = std::chrono::steady_clock::now();
  // Strong guarantee: a throw leaves the old scene, version and pending changes.
  if (const IntegrationReport* changes = scene_pending_.Exact())
    scene_->Update(map_, *changes);  // only the chunks the changes touch
  else
    scene_->Rebuild(map_);
  if (gain_evaluator_) gain_evaluator_->Rebuild(map_);
  free_grid_ = std::make_unique<SharedFreeGrid>(map_, options_.Body());  // computed on first use
  scene_version_ = version_;
  scene_pending_.Clear();
  scene_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The never-sit rule (MissionOptions::never_sit): the agent at `pose` has reached its goal (within
// half a step and one rotation step), or has kept its position through more than 3 SMC iterations.
bool Mission::GoalSpent(const Agent& agent, const Pose& pose, const ExecutionRule& rule) const {
  if (!agent.goal) return false;
  return WithinView(pose, agent.goal->pose, rule.step / 2, rule.max_angle_step) || agent.still_iterations >= 3;
}

bool Mission::GoalIterates(int agent_index, bool force) const {
  const Agent& agent = At(agent_index);
  return agent.seen_version != version_ || force || !agent.goal ||
         (options_.never_sit && GoalSpent(agent, AgentPose(agent_index), options_.Execution()));
}

GoalUpdate Mission::Goal(int agent_index, bool force) {
  Agent& agent = At(agent_index);
  const auto start = std::chrono::steady_clock::now();
  SyncScene();
  GoalUpdate update;
  update.scene_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const bool changed = agent.seen_version != version_;
  const bool iterate = GoalIterates(agent_index, force);  // before the never-sit rule excludes a goal
  const Pose pose = AgentPose(agent_index);
  const ExecutionRule rule = options_.Execution();
  if (options_.never_sit && GoalSpent(agent, pose, rule)) {
    agent.smc->ExcludeFromGoal(agent.goal->pose, rule.step / 2, rule.max_angle_step);
    agent.still_iterations = -1;  // the new goal gets its own three iterations
  }
  if (iterate) {
    const bool sat = agent.still_iterations >= 0 && (pose.position - agent.still_at.position).norm() <= rule.step / 2;
    agent.still_iterations = sat ? agent.still_iterations + 1 : 0;
    if (!sat) agent.still_at = pose;
    const bool first = agent.seen_version == 0;
    // The entropy gain reads log-odds that change without a state change (not in the change
    // report): it re-scores every particle.
    const bool exact_changes = options_.gain != ViewGain::kEntropy;
    const IntegrationReport* changes = first || !exact_changes ? nullptr : agent.pending.Exact();
    const ViewCostEvaluator& cost = gain_evaluator_ ? static_cast<const ViewCostEvaluator&>(*gain_evaluator_) : *evaluator_;
    const auto smc_start = std::chrono::steady_clock::now();
    update.report = agent.smc->Iterate(map_, cost, pose.position, changed, changes, free_grid_.get());
    update.smc_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - smc_start).count();
    update.iterated = true;
    ++agent.iterations;
    agent.seen_version = version_;
    agent.pending.Clear();
    agent.goal = update.report.status == SmcIterationReport::Status::kOk ? agent.smc->goal() : std::nullopt;
  }
  update.goal = agent.goal;
  return update;
}

PoseSampler Mission::SamplerOf(int agent) const {
  const SmcGoalEstimator* smc = At(agent).smc.get();
  return [smc](std::mt19937_64* rng) { return smc->SampleForPlanner(rng); };
}

std::optional<PlanResult> Mission::Path(const PathQuery& query) {
  Agent& agent = At(query.agent);
  const bool explores = IsExplorationPlanner(query.planner);  // chooses its own goal
  std::optional<Pose> goal = query.goal ? query.goal : (agent.goal ? std::optional<Pose>(agent.goal->pose) : std::nullopt);
  if (!goal && explores) goal = query.start ? *query.start : AgentPose(query.agent);
  if (!goal) return std::nullopt;
  if (query.start && !query.start->IsFinite()) throw std::invalid_argument("path: start must be finite");
  if (!goal->IsFinite()) throw std::invalid_argument("path: goal must be finite");
  PlannerSettings settings = options_.Planner(query.planner, round(), query.agent);
  if (query.planner == PlannerKind::kScenic) {
    if (agent.smc->particles().empty()) return std::nullopt;
    settings.mode = query.mode;
    if (query.mode == TreeMode::kCollaborative) {
      const int other = query.other_agent >= 0 ? query.other_agent : (query.agent + 1) % int(agents_.size());
      if (other == query.agent) throw std::invalid_argument("path: other_agent must differ from agent");
      settings.other_agent = AgentPose(other);
    }
  }
  if (query.planner == PlannerKind::kRhnbv) settings.seed_branch = agent.rhnbv_branch;
  PlanRequest request = options_.Budget(query.seconds);
  request.start = query.start ? *query.start : AgentPose(query.agent);
  request.goal = *goal;
  const std::unique_ptr<Planner> planner = MakePlanner(query.planner, map_, SamplerOf(query.agent), settings);
  if (query.planner == PlannerKind::kScenic) return planner->Solve(request);
  if (query.planner == PlannerKind::kRhnbv) {
    const PlanResult result = planner->Solve(request);
    // Receding horizon: the first edge is executed, the rest of the best branch seeds the next tree.
    agent.rhnbv_branch.assign(result.path.size() > 2 ? result.path.begin() + 2 : result.path.end(), result.path.end());
    return result;
  }
  std::lock_guard lock(OmplMutex());  // RRT*, PRM, and frontier's RRT*
  return planner->Solve(request);
}

std::optional<CollaborationDecision> Mission::PlanJoint(double seconds_per_tree,
                                                        const std::optional<std::vector<Pose>>& goals) {
  if (goals && goals->size() != agents_.size())
    throw std::invalid_argument("plan_joint: one goal per agent (" + std::to_string(agents_.size()) + ")");
  std::vector<AgentPlanInput> inputs;
  for (std::size_t i = 0; i < agents_.size(); ++i) {
    const Agent& agent = *agents_[i];
    std::optional<Pose> goal = goals ? std::optional<Pose>((*goals)[i]) : std::nullopt;
    if (!goal && agent.goal) goal = agent.goal->pose;
    if (!goal || agent.smc->particles().empty()) return std::nullopt;
    inputs.push_back({AgentPose(int(i)), *goal, SamplerOf(int(i))});
  }
  return scenic::PlanJoint(map_, inputs, options_.Collaboration(round(), seconds_per_tree));
}

Pose Mission::ExecutedMove(int agent, const std::optional<Pose>& first_path_pose, const Pose& goal) const {
  const Pose current = AgentPose(agent);
  const bool goal_free = Navigability(map_, options_.Body()).IsMotionFree(current.position, goal.position);
  return scenic::ExecutedMove(options_.PlanSpace(), current, first_path_pose, goal, goal_free, options_.Execution());
}

std::optional<DepthRange> Mission::KnownDepths(const Pose& pose) const {
  if (scene_version_ != version_) throw std::logic_error("Mission::KnownDepths: the scene is behind the map (call SyncScene)");
  return KnownDepthRange(*scene_, pose, options_.camera);
}

ReconstructionOptions Mission::PairReconstructionOptions(const Pose& left) const {
  ReconstructionOptions options;
  if (const std::optional<DepthRange> known = KnownDepths(left)) {
    options.known_min_depth = known->min;
    options.known_max_depth = known->max;
  }
  return options;
}

std::vector<double> Mission::Cost(std::span<const Pose> poses) const {
  if (scene_version_ != version_) throw std::logic_error("Mission::Cost: the scene is behind the map (call SyncScene)");
  return gain_evaluator_ ? gain_evaluator_->Evaluate(poses) : evaluator_->Evaluate(poses);
}

std::vector<RayResult> Mission::CastView(const Pose& pose) const {
  if (scene_version_ != version_) throw std::logic_error("Mission::CastView: the scene is behind the map (call SyncScene)");
  if (!pose.IsFinite()) throw std::invalid_argument("Mission::CastView: the pose is not finite");
  return evaluator_->CastView(pose);
}

}  // namespace scenic
