// A server session: the mission core (mission/mission.h) behind the locks, deadlines and error
// types of the protocol. The behaviour is the mission's; what the server adds is written here.
//
// Concurrency: queries (Goal, Path, PlanJoint, Cost, Stats, Save) hold the map lock shared and run
// concurrently; observations and Load hold it exclusively and bring the ray-casting scene in step
// before they release it, so no query ever sees a half-applied observation or rebuilds anything.
// Goal, Path and PlanJoint additionally hold the locks of the agents whose particles they read
// (in index order), since an estimator is single-threaded; TakeSnapshot takes each agent's lock
// only while it copies that agent's state.
#pragma once

#include <atomic>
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
  // Where the call's time went: waiting for the map's and the agent's locks (a writer holds the
  // map while it integrates an observation), the scene update, the SMC iteration.
  double lock_seconds = 0, scene_seconds = 0, smc_seconds = 0;
};

// What `snapshot` returns: the map's state for a viewer, at one map version, within size limits.
struct SnapshotOptions {
  std::size_t max_voxels = 200000;  // occupied + frontier cells; past it, cells of 2^k voxels (level of detail)
  std::size_t max_points = 100000;  // map points; past it, every n-th point
  bool particles = true;            // each agent's particle set
  std::size_t max_particles = 5000; // per agent; past it, every n-th particle
  void Check() const;               // std::invalid_argument for a zero limit or one above the hard caps
  static constexpr std::size_t kMaxVoxels = 2000000, kMaxPoints = 2000000, kMaxParticles = 100000;
};

struct Snapshot {
  std::uint64_t version = 0;
  double resolution = 0;
  double cell = 0;                                    // edge of the cells below: resolution * 2^level
  int level = 0;
  std::size_t occupied_total = 0, frontier_total = 0, points_total = 0;
  std::vector<Eigen::Vector3d> occupied, frontier;    // cell centres (a cell is occupied if any voxel in it is)
  std::vector<Eigen::Vector3d> points;                // map points (every point_stride-th)
  std::size_t point_stride = 1;
  std::vector<Pose> agents;
  std::vector<std::optional<Particle>> goals;         // per agent, its last goal
  std::vector<std::vector<Particle>> particles;       // per agent (empty if not asked for)
  std::vector<std::vector<Pose>> paths;               // per agent, the last path planned for it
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
  // The map, the agents, their goals, particles and last paths, at one map version.
  Snapshot TakeSnapshot(const SnapshotOptions& options, Deadline deadline);
  // For watchers, readable without a lock: the map version, and a count of agent, goal and path
  // changes (a new pose, goal or planned path).
  std::uint64_t version() const { return version_.load(); }
  std::uint64_t activity() const { return activity_.load(); }
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);  // the map's resolution must match the session's

 private:
  std::unique_lock<std::mutex> LockAgent(int agent);
  void Changed();  // under the exclusive lock: the scene follows, the version counts the request
  void RememberPath(int agent, const std::vector<Pose>& path);

  mutable WriterFirstSharedMutex map_mutex_;  // observations are not starved by overlapping queries
  Mission mission_;
  std::vector<std::unique_ptr<std::mutex>> agent_mutexes_;
  // The agents' goal updates (SMC iterations) one at a time, each on every core: two side by side
  // took ~136 ms each on the load test's map against ~74 ms alone (2 cores), so one after the other
  // the first is answered in half the time and the second no later. Taken after the agent's lock,
  // and only by an update that iterates (Mission::GoalIterates): one that returns the last goal
  // waits for nobody's.
  std::mutex iteration_mutex_;
  std::atomic<std::uint64_t> version_{1};  // one per accepted observation or load (the protocol's map_version)
  std::atomic<std::uint64_t> activity_{0};
  mutable std::mutex paths_mutex_;
  std::vector<std::vector<Pose>> last_paths_;  // per agent
};

}  // namespace scenic::server
