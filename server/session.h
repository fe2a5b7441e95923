// A server session: one map shared by a team of agents, with each agent's SMC goal estimator, and
// the queries robot controllers make (goal, path, joint plan, view cost). The protocol layer
// (protocol.cpp) turns JSON into these calls; nothing here knows JSON or sockets.
//
// Concurrency: queries (Goal, Path, PlanJoint, Cost, Stats, Save) hold the map lock shared and run
// concurrently; observations and Load hold it exclusively, so no query ever sees a half-applied
// observation. Goal additionally holds its agent's lock (an estimator is single-threaded); OMPL
// planners are serialised (OMPL's RNG is process-wide).
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <vector>

#include "geometry/types.h"
#include "geometry/voxel_map.h"
#include "planning/collaboration.h"
#include "planning/planner.h"
#include "planning/smc_goal.h"
#include "planning/state_space.h"
#include "raycast/embree_device.h"
#include "raycast/map_scene.h"
#include "raycast/nbv_cost.h"
#include "recon/pair_reconstruction.h"

namespace scenic::server {

struct SessionConfig {
  double resolution = 0.05;
  PinholeCamera camera;
  std::vector<Pose> agents;  // starting poses (at least one)
  double alpha = 3.0, gamma = 0.7;
  double weight_baseline = 1.0, weight_vergence = 1.0, weight_intersection = 1.0;
  StateSpace state_space = StateSpace::kYaw;  // of goals and planners
  double se2_height = 1.0;
  int particles = 1000;
  double robot_radius = 0.2;
  double step = 0.3;  // planner Delta_q
  std::uint64_t seed = 1;
  void Check() const;  // std::invalid_argument naming the field
};

// The deadline of a request: queries check it before starting and planners get what is left.
using Deadline = std::chrono::steady_clock::time_point;

// A request that ran out of its time budget before it could give a result.
struct TimeoutError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// A query that needs something the session does not have yet (no goal, no particles).
struct PreconditionError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ObservationResult {
  IntegrationReport report;
  std::optional<ReconstructionReport> reconstruction;  // observe_images only
  std::uint64_t map_version = 0;
};

struct GoalResult {
  Particle goal;
  SmcIterationReport report;
  bool iterated = false;  // false: the map had not changed since the last goal, which is returned
  std::size_t particles = 0;
  double best_weight = 0, mean_weight = 0;
  Eigen::Vector3d particle_mean = Eigen::Vector3d::Zero();
};

struct PathQuery {
  int agent = 0;
  std::optional<Pose> start;   // default: the agent's current pose
  std::optional<Pose> goal;    // default: the agent's SMC goal
  std::string planner = "scenic";  // scenic, rrtstar, prm
  TreeMode mode = TreeMode::kSfm;
  int other_agent = -1;        // collaborative: default the next agent
};

struct MapStats {
  std::size_t occupied = 0, empty = 0, frontier = 0, points = 0;
  double resolution = 0;
  std::uint64_t version = 0;
  std::size_t agents = 0;
};

class Session {
 public:
  explicit Session(const SessionConfig& config);  // Check()s the config

  const SessionConfig& config() const { return config_; }
  std::size_t agents() const { return agents_.size(); }

  // Points must all be finite, with symmetric positive definite covariances, inside the map:
  // otherwise std::invalid_argument naming the first bad index, and nothing changes.
  ObservationResult ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Matrix3d>& covariances,
                                  const std::vector<Eigen::Vector3d>& origins);
  // Reconstructs the pair with the session camera and integrates it; the listed agents (left,
  // right) take the pair's poses. Images must match the camera's size.
  ObservationResult ObserveImages(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                  const Pose& right_pose, const std::vector<int>& agents_of_pair);

  // Sets an agent's current pose (std::invalid_argument for a bad index).
  void SetAgentPose(int agent, const Pose& pose);
  Pose AgentPose(int agent) const;

  // One SMC iteration if the map changed since this agent's last one (or `force`), else the last goal.
  GoalResult Goal(int agent, bool force, Deadline deadline);
  PlanResult Path(const PathQuery& query, Deadline deadline);
  CollaborationDecision PlanJoint(Deadline deadline);
  std::vector<double> Cost(const std::vector<Pose>& poses, Deadline deadline) const;
  MapStats Stats() const;
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);  // the map's resolution must match the session's

 private:
  struct Agent {
    Pose pose;
    std::unique_ptr<SmcGoalEstimator> smc;
    std::mutex mutex;                 // one Iterate at a time
    std::uint64_t seen_version = 0;   // map version of its last iteration (0: never)
    IntegrationReport pending;        // changes since then (guarded by the map lock, exclusive)
    bool pending_overflow = false;    // too many to keep: re-score everything
    std::optional<Particle> goal;
  };
  void CheckAgent(int agent) const;
  void AfterMapChange(const IntegrationReport& report);  // under the exclusive lock
  std::optional<Pose> CurrentGoal(int agent) const;
  PoseSampler SamplerOf(int agent) const;
  ScenicPlannerOptions PlannerOptions() const;

  SessionConfig config_;
  mutable std::shared_mutex map_mutex_;
  VoxelMap map_;
  EmbreeDevice device_;
  std::unique_ptr<MapScene> scene_;
  std::unique_ptr<NbvCostEvaluator> evaluator_;
  std::vector<std::unique_ptr<Agent>> agents_;
  mutable std::mutex poses_mutex_;  // agent poses (set by observations and queries)
  std::uint64_t version_ = 1;
  std::mutex ompl_mutex_;
};

}  // namespace scenic::server
