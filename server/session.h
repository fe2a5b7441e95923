// A server session: the mission core (mission/mission.h) behind the locks, deadlines and error
// types of the protocol. The behaviour is the mission's; what the server adds is written here.
//
// Concurrency: queries (Goal, Path, PlanJoint, Cost, Stats, Save) hold the map lock shared and run
// concurrently; observations and Load hold it exclusively and bring the ray-casting scene in step
// before they release it, so no query ever sees a half-applied observation or rebuilds anything.
// Goal, Path and PlanJoint additionally hold the locks of the agents whose particles they read
// (in index order), since an estimator is single-threaded.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <stdexcept>
#include <vector>

#include "mission/mission.h"
#include "server/writer_first_mutex.h"

namespace scenic::server {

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

struct MapStats {
  std::size_t occupied = 0, empty = 0, frontier = 0, points = 0;
  double resolution = 0;
  std::uint64_t version = 0;
  std::size_t agents = 0;
};

class Session {
 public:
  // Throws std::invalid_argument for bad options or starting poses.
  Session(const MissionOptions& options, const std::vector<Pose>& agents);

  const MissionOptions& options() const { return mission_.options(); }
  std::size_t agents() const { return mission_.agents(); }

  // Points must all be finite, with symmetric positive definite covariances, inside the map:
  // otherwise std::invalid_argument naming the first bad index, and nothing changes.
  ObservationResult ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Matrix3d>& covariances,
                                  const std::vector<Eigen::Vector3d>& origins);
  // Reconstructs the pair with the session camera (outside the lock), integrates it and clears
  // the bodies at both camera poses in the same step; the listed agents (left, right) take the
  // pair's poses. Images must match the camera's size.
  ObservationResult ObserveImages(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                  const Pose& right_pose, const std::vector<int>& agents_of_pair);

  void SetAgentPose(int agent, const Pose& pose);  // std::invalid_argument for a bad index or pose
  Pose AgentPose(int agent) const;

  // One SMC iteration if the map changed since this agent's last one (or `force`), else the last goal.
  GoalResult Goal(int agent, bool force, Deadline deadline);
  // The planner gets min(what is left of the deadline, the options' plan_seconds).
  PlanResult Path(PathQuery query, Deadline deadline);
  // Each of the n^2 trees gets an equal share of what is left of the deadline.
  CollaborationDecision PlanJoint(Deadline deadline);
  std::vector<double> Cost(const std::vector<Pose>& poses, Deadline deadline) const;
  MapStats Stats() const;
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);  // the map's resolution must match the session's

 private:
  std::unique_lock<std::mutex> LockAgent(int agent);
  void Changed();  // under the exclusive lock: the scene follows, the version counts the request

  mutable WriterFirstSharedMutex map_mutex_;  // observations are not starved by overlapping queries
  Mission mission_;
  std::vector<std::unique_ptr<std::mutex>> agent_mutexes_;
  std::uint64_t version_ = 1;  // one per accepted observation or load (the protocol's map_version)
};

}  // namespace scenic::server
