// The active-reconstruction core (the loop of sections 3.2-3.3): a team of agents over one map,
// the ray-casting scene kept in step with it, the NBV cost evaluator, one SMC goal estimator per
// agent with the map changes it has not seen yet, the clearing of the agents' bodies, and the
// operations observe, goal, plan and move. The experiment drives it with rendered image pairs;
// the server wraps it with locks, deadlines and sessions. Nothing here knows JSON, files of
// images or sockets.
//
// Thread safety (what the server's locking relies on):
//  - changes (Observe*, ClearFootprint, MoveAgent, ReplaceMap, SyncScene) run alone;
//  - after SyncScene, queries (Goal, Path, PlanJoint, Cost, Reachable) may run concurrently,
//    except that one agent's Goal must not overlap any query that reads that agent's particles
//    (its Goal, Path and PlanJoint): the caller serialises per agent;
//  - agent poses (Pose, SetPose) are guarded here and may be read and set at any time;
//  - OMPL planning calls are serialised here (OMPL's random generator is process-wide).
// Error policy: std::invalid_argument for a bad agent index, pose or observation, before anything
// changes; a query that needs what is not there yet (a goal, particles) returns a status.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "geometry/voxel_map.h"
#include "mission/mission_options.h"
#include "planning/collaboration.h"
#include "planning/planner.h"
#include "planning/planner_registry.h"
#include "planning/smc_goal.h"
#include "raycast/embree_device.h"
#include "raycast/map_scene.h"
#include "raycast/exploration_gain.h"
#include "raycast/map_depth.h"
#include "raycast/nbv_cost.h"
#include "recon/pair_reconstruction.h"

namespace scenic {

struct GoalUpdate {
  bool iterated = false;             // false: the map had not changed and the last goal stands
  SmcIterationReport report;         // of the iteration (when iterated)
  std::optional<Particle> goal;      // nullopt: no goal (report.status says why)
  // Where the call's time went (a server's latency decomposition): bringing the ray-casting scene
  // up to the map, and the SMC iteration (0 when not iterated).
  double scene_seconds = 0, smc_seconds = 0;
};

// One path query of one agent.
struct PathQuery {
  int agent = 0;
  PlannerKind planner = PlannerKind::kScenic;
  TreeMode mode = TreeMode::kSfm;
  std::optional<Pose> start;   // default: the agent's pose
  std::optional<Pose> goal;    // default: the agent's goal
  int other_agent = -1;        // kCollaborative: default the next agent
  double seconds = 30;         // wall-time cap (at most the options' plan_seconds)
};

// Changes a consumer (an agent's estimator, the ray-casting scene) has not followed yet, gathered
// with AppendChanges. Past kMaxChanges entries, or after the map was replaced, it keeps only the
// fact that everything changed, so that a consumer nobody calls for does not grow forever.
struct PendingChanges {
  static constexpr std::size_t kMaxChanges = 2'000'000;
  IntegrationReport changes;
  bool everything = false;
  void Add(const IntegrationReport& report);
  void Everything();
  void Clear();
  // The changes, or nullptr when only "everything" is known.
  const IntegrationReport* Exact() const { return everything ? nullptr : &changes; }
};

class Mission {
 public:
  // Throws std::invalid_argument for bad options or no / non-finite starting poses.
  Mission(const MissionOptions& options, const std::vector<Pose>& agent_poses);
  ~Mission();
  Mission(const Mission&) = delete;
  Mission& operator=(const Mission&) = delete;

  const MissionOptions& options() const { return options_; }
  const VoxelMap& map() const { return map_; }
  std::size_t agents() const { return agents_.size(); }
  // Increases with every change applied (observations, clearing, loads).
  std::uint64_t map_version() const { return version_; }
  // SMC rounds so far: the most iterations any agent's estimator has run. Seeds the planners.
  int round() const;

  Pose AgentPose(int agent) const;
  void SetAgentPose(int agent, const Pose& pose);
  const SmcGoalEstimator& estimator(int agent) const;
  std::optional<Particle> goal(int agent) const;

  // ---- changes -------------------------------------------------------------------------------
  // A reconstructed pair, carving free space from both camera centres (no body clearing).
  IntegrationReport ObservePair(const ReconstructionResult& pair, const Pose& left, const Pose& right);
  // Points with covariances, free space carved from `origins`. All must be finite, symmetric
  // positive definite and inside the map, else std::invalid_argument naming the first bad index
  // and nothing changes.
  IntegrationReport ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Matrix3d>& covariances,
                                  const std::vector<Eigen::Vector3d>& origins);
  // The space a body at `position` occupies is free, as a robot knows (ClearRobotFootprint with
  // the options' robot radius): without it a planner refuses a start in collision, or the SMC
  // finds no free space around an agent whose pair gave no points.
  IntegrationReport ClearFootprint(const Eigen::Vector3d& position);
  // Moves an agent to `to`; the volume its body swept on the way is free as well (it flew
  // through it), cleared every half voxel.
  struct Move {
    double length = 0;                 // metres travelled
    std::size_t voxels_cleared = 0;    // state changes of the clearing
  };
  Move MoveAgent(int agent, const Pose& to);
  // Replaces the map (a loaded file): every estimator re-scores everything at its next goal.
  // The resolution must be the options'.
  void ReplaceMap(VoxelMap map);
  // Rebuilds the ray-casting scene if the map changed since the last rebuild. Queries that cast
  // rays call it themselves; a caller that runs queries concurrently calls it after each change.
  // If it throws (Embree out of memory), the old scene stays usable (MapScene's strong guarantee)
  // but behind the map: the next Goal retries the rebuild, so such a caller must then call it
  // again under its exclusive lock before queries run concurrently.
  void SyncScene();
  // What SyncScene has cost so far (s), and the scene's size now: its boxes (voxels) and the runs
  // Embree indexes (MapScene::num_boxes, num_runs). For the scale measurements.
  double scene_seconds() const { return scene_seconds_; }
  std::size_t scene_boxes() const;
  std::size_t scene_primitives() const;

  // ---- queries -------------------------------------------------------------------------------
  // One SMC iteration for `agent` at its pose with the changes it has not seen, if the map changed
  // since its last one or `force`; else the last goal. With options().never_sit, a goal the agent
  // has reached or sat at is first excluded and the goal estimated again (an iteration even on an
  // unchanged map).
  GoalUpdate Goal(int agent, bool force);
  // Whether Goal(agent, force) would run an SMC iteration now (the map changed since the agent's
  // last, force, no goal yet, or the never-sit rule), changing nothing: a caller may hold a lock
  // only around the updates that iterate.
  bool GoalIterates(int agent, bool force) const;
  // A path from the query's start to its goal. nullopt when the agent has no goal (and the query
  // gives none) or, for the scenic planner, no particles to sample yet. Exploration planners
  // (rhnbv, frontier) need no goal: they choose their own and end their path there; rhnbv keeps
  // its best branch for the agent's next call (receding horizon).
  std::optional<PlanResult> Path(const PathQuery& query);
  // The joint decision of section 3.3.2 over all agents from their poses to `goals` (default:
  // each agent's goal). nullopt when an agent has neither a goal nor particles.
  std::optional<CollaborationDecision> PlanJoint(double seconds_per_tree,
                                                 const std::optional<std::vector<Pose>>& goals = std::nullopt);
  // The execution rule (planning/execution.h) for `agent`: the pose it moves to next, given the
  // first pose of its path (nullopt: none) and its goal.
  Pose ExecutedMove(int agent, const std::optional<Pose>& first_path_pose, const Pose& goal) const;
  // The depths the map already holds in the view of a camera at `pose` (KnownDepthRange of
  // raycast/map_depth.h with the options' camera), for the rectified stereo path's disparity
  // range; nullopt where it does not hold them. The scene must be in step with the map (SyncScene;
  // std::logic_error otherwise, as Cost).
  std::optional<DepthRange> KnownDepths(const Pose& pose) const;
  // The reconstruction options for a pair whose left camera is at `left`: the defaults, with the
  // map's known depths in that view (KnownDepths) where it holds them. Same precondition.
  ReconstructionOptions PairReconstructionOptions(const Pose& left) const;
  // C_view of each pose (eq. 4, or 1 - the information gain the options choose).
  std::vector<double> Cost(std::span<const Pose> poses) const;
  // What each ray of the paper's cost grid sees from `pose` (occupied, frontier = unobserved, or
  // nothing within range), whatever the options' gain. Same precondition as Cost.
  std::vector<RayResult> CastView(const Pose& pose) const;
  // A sampler over `agent`'s particle set (SAMPLENBVCOSTSPACE); valid while the mission lives.
  PoseSampler SamplerOf(int agent) const;

 private:
  struct Agent;
  Agent& At(int agent);
  const Agent& At(int agent) const;
  void AfterChange(const IntegrationReport& report);
  bool GoalSpent(const Agent& agent, const Pose& pose, const ExecutionRule& rule) const;

  MissionOptions options_;
  VoxelMap map_;
  EmbreeDevice device_;
  std::unique_ptr<MapScene> scene_;
  double scene_seconds_ = 0;
  std::unique_ptr<NbvCostEvaluator> evaluator_;
  std::unique_ptr<ExplorationGainCost> gain_evaluator_;  // options.gain != kPaper
  std::uint64_t version_ = 1, scene_version_ = 1;
  PendingChanges scene_pending_;  // what the scene has not followed since scene_version_
  // The free grid of the map at scene_version_, computed by the first agent whose SMC needs it
  // and searched by the others (replaced by SyncScene, under the caller's exclusive lock).
  std::unique_ptr<SharedFreeGrid> free_grid_;
  std::vector<std::unique_ptr<Agent>> agents_;
  mutable std::mutex poses_mutex_;
};

}  // namespace scenic
