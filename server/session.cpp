#include "server/session.h"

#include <algorithm>
#include <chrono>
#include <iterator>
#include <sstream>
#include <string>

namespace scenic::server {
namespace {

double SecondsLeft(Deadline deadline) {
  return std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
}

void RequireTime(Deadline deadline, const char* what) {
  if (SecondsLeft(deadline) <= 0) throw TimeoutError(std::string(what) + ": the request's time budget ran out before it started");
}

std::string NoGoalReason(int agent, SmcIterationReport::Status status) {
  std::ostringstream why;
  why << "goal: agent " << agent << " has no goal: "
      << (status == SmcIterationReport::Status::kAgentOutsideMap ? "it is outside the known map"
          : status == SmcIterationReport::Status::kAgentBlocked  ? "its position is not free"
                                                                 : "no reachable free space is known yet");
  return why.str();
}

}  // namespace

Session::Session(const MissionOptions& options, const std::vector<Pose>& agents)
    : mission_(options, agents), last_paths_(agents.size()) {
  for (std::size_t i = 0; i < agents.size(); ++i) agent_mutexes_.push_back(std::make_unique<std::mutex>());
}

void SnapshotOptions::Check() const {
  auto in_range = [](std::size_t value, std::size_t cap, const char* name) {
    if (value < 1 || value > cap)
      throw std::invalid_argument(std::string("snapshot: ") + name + " must be in [1, " + std::to_string(cap) + "], not " +
                                  std::to_string(value));
  };
  in_range(max_voxels, kMaxVoxels, "max_voxels");
  in_range(max_points, kMaxPoints, "max_points");
  in_range(max_particles, kMaxParticles, "max_particles");
}

void Session::RememberPath(int agent, const std::vector<Pose>& path) {
  std::lock_guard lock(paths_mutex_);
  last_paths_[std::size_t(agent)] = path;
  ++activity_;
}

std::unique_lock<std::mutex> Session::LockAgent(int agent) {
  mission_.AgentPose(agent);  // std::invalid_argument for a bad index
  return std::unique_lock<std::mutex>(*agent_mutexes_[std::size_t(agent)]);
}

void Session::SetAgentPose(int agent, const Pose& pose) {
  mission_.SetAgentPose(agent, pose);
  ++activity_;
}
Pose Session::AgentPose(int agent) const { return mission_.AgentPose(agent); }

void Session::Changed() {
  mission_.SyncScene();
  ++version_;
}

ObservationResult Session::ObservePoints(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Matrix3d>& covariances,
                                         const std::vector<Eigen::Vector3d>& origins) {
  std::unique_lock lock(map_mutex_);
  ObservationResult result;
  result.report = mission_.ObservePoints(points, covariances, origins);  // validates first
  Changed();
  result.map_version = version_;
  return result;
}

ObservationResult Session::ObserveImages(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                         const Pose& right_pose, const std::vector<int>& agents_of_pair) {
  const PinholeCamera& camera = options().camera;
  for (const GrayImage* image : {&left, &right})
    if (image->width != camera.width || image->height != camera.height ||
        image->pixels.size() != std::size_t(image->width) * std::size_t(image->height))
      throw std::invalid_argument("observe_images: an image is " + std::to_string(image->width) + " x " +
                                  std::to_string(image->height) + ", the session camera " +
                                  std::to_string(camera.width) + " x " + std::to_string(camera.height));
  if (!left_pose.IsFinite() || !right_pose.IsFinite()) throw std::invalid_argument("observe_images: poses must be finite");
  if (agents_of_pair.size() > 2) throw std::invalid_argument("observe_images: agents lists at most two agents (left, right)");
  for (int a : agents_of_pair) mission_.AgentPose(a);  // std::invalid_argument for a bad index
  // The depths the map holds in view, read under the shared lock; matching runs outside the lock
  // (it reads only the images and these options).
  ReconstructionOptions reconstruction_options;
  {
    std::shared_lock lock(map_mutex_);
    reconstruction_options = mission_.PairReconstructionOptions(left_pose);
  }
  const ReconstructionResult reconstruction =
      ReconstructPair(left, right, left_pose, right_pose, camera, reconstruction_options);
  ObservationResult result;
  {
    std::unique_lock lock(map_mutex_);
    result.report = mission_.ObservePair(reconstruction, left_pose, right_pose);
    // The cameras' bodies are free space, applied in the same step.
    for (const Pose* p : {&left_pose, &right_pose}) AppendChanges(mission_.ClearFootprint(p->position), &result.report);
    Changed();
    result.map_version = version_;
  }
  if (agents_of_pair.size() >= 1) SetAgentPose(agents_of_pair[0], left_pose);
  if (agents_of_pair.size() == 2) SetAgentPose(agents_of_pair[1], right_pose);
  result.reconstruction = reconstruction.report;
  return result;
}

GoalResult Session::Goal(int agent, bool force, Deadline deadline) {
  mission_.AgentPose(agent);  // a bad index is an invalid field, not a timeout
  RequireTime(deadline, "goal");
  const auto waiting = std::chrono::steady_clock::now();
  std::shared_lock map_lock(map_mutex_);
  const std::unique_lock agent_lock = LockAgent(agent);
  std::unique_lock iteration_lock(iteration_mutex_, std::defer_lock);  // only an update that iterates waits
  if (mission_.GoalIterates(agent, force)) iteration_lock.lock();
  const double lock_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - waiting).count();
  const GoalUpdate update = mission_.Goal(agent, force);
  if (!update.goal) throw PreconditionError(NoGoalReason(agent, update.report.status));
  if (update.iterated) ++activity_;
  GoalResult result;
  result.goal = *update.goal;
  result.report = update.report;
  result.iterated = update.iterated;
  result.lock_seconds = lock_seconds;
  result.scene_seconds = update.scene_seconds;
  result.smc_seconds = update.smc_seconds;
  const auto& particles = mission_.estimator(agent).particles();
  result.particles = particles.size();
  for (const Particle& p : particles) {
    result.best_weight = std::max(result.best_weight, p.weight);
    result.mean_weight += p.weight / double(particles.size());
    result.particle_mean += p.pose.position / double(particles.size());
  }
  return result;
}

PlanResult Session::Path(PathQuery query, Deadline deadline) {
  mission_.AgentPose(query.agent);
  RequireTime(deadline, "path");
  std::shared_lock map_lock(map_mutex_);
  const std::unique_lock agent_lock = LockAgent(query.agent);  // the sampler reads the agent's particles
  const bool explores = IsExplorationPlanner(query.planner);  // they choose their own goal
  if (!explores && !query.goal && !mission_.goal(query.agent))
    throw PreconditionError("path: agent " + std::to_string(query.agent) +
                            " has no goal yet (ask for one with goal, or give \"goal\")");
  if (query.planner == PlannerKind::kScenic && mission_.estimator(query.agent).particles().empty())
    throw PreconditionError("path: the scenic planner samples the agent's particles: ask for a goal first");
  query.seconds = std::max(1e-3, SecondsLeft(deadline));
  PlanResult result = *mission_.Path(query);
  RememberPath(query.agent, result.path);
  return result;
}

CollaborationDecision Session::PlanJoint(Deadline deadline) {
  if (agents() < 2) throw PreconditionError("plan_joint: the session has one agent");
  RequireTime(deadline, "plan_joint");
  std::shared_lock map_lock(map_mutex_);
  std::vector<std::unique_lock<std::mutex>> agent_locks;  // in index order (the lock order everywhere)
  for (std::size_t i = 0; i < agents(); ++i) agent_locks.push_back(LockAgent(int(i)));
  for (std::size_t i = 0; i < agents(); ++i)
    if (!mission_.goal(int(i)) || mission_.estimator(int(i)).particles().empty())
      throw PreconditionError("plan_joint: agent " + std::to_string(i) + " has no goal yet (ask for one with goal)");
  const double trees = double(agents() * agents());
  CollaborationDecision decision = *mission_.PlanJoint(std::max(1e-3, SecondsLeft(deadline) / trees));
  for (std::size_t i = 0; i < decision.paths.size() && i < agents(); ++i) RememberPath(int(i), decision.paths[i].path);
  return decision;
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
    const std::vector<double> chunk = mission_.Cost(std::span<const Pose>(poses.data() + begin, end - begin));
    costs.insert(costs.end(), chunk.begin(), chunk.end());
  }
  return costs;
}

MapStats Session::Stats() const {
  std::shared_lock lock(map_mutex_);
  const VoxelMap& map = mission_.map();
  MapStats s;
  s.occupied = map.NumOccupied();
  s.empty = map.NumEmpty();
  s.frontier = map.NumFrontier();
  s.points = map.NumPoints();
  s.resolution = map.resolution();
  s.version = version_;
  s.agents = agents();
  return s;
}

namespace {

// The packed keys of the cells twice as large (each key's coordinates halved) that hold any of
// `cells`, sorted: one level of detail coarser.
std::vector<std::uint64_t> Coarser(const std::vector<std::uint64_t>& cells) {
  std::vector<std::uint64_t> coarser;
  coarser.reserve(cells.size());
  for (const std::uint64_t packed : cells) {
    const VoxelKey k = UnpackKey(packed);
    coarser.push_back(PackKey(VoxelKey(std::uint16_t(k[0] >> 1), std::uint16_t(k[1] >> 1), std::uint16_t(k[2] >> 1))));
  }
  std::sort(coarser.begin(), coarser.end());
  coarser.erase(std::unique(coarser.begin(), coarser.end()), coarser.end());
  return coarser;
}

// The centre of a cell of 2^level voxels: halfway between its first and its last voxel's centres.
Eigen::Vector3d CellCentre(const VoxelMap& map, std::uint64_t cell, int level) {
  const VoxelKey c = UnpackKey(cell);
  const int last = (1 << level) - 1;
  const VoxelKey first(std::uint16_t(c[0] << level), std::uint16_t(c[1] << level), std::uint16_t(c[2] << level));
  const VoxelKey end(std::uint16_t((c[0] << level) + last), std::uint16_t((c[1] << level) + last),
                     std::uint16_t((c[2] << level) + last));
  return 0.5 * (map.CentreOf(first) + map.CentreOf(end));
}

// The stride that keeps at most `limit` of `count` items.
std::size_t StrideFor(std::size_t count, std::size_t limit) { return std::max<std::size_t>(1, (count + limit - 1) / limit); }

template <class T>
std::vector<T> EveryNth(const std::vector<T>& items, std::size_t limit) {
  const std::size_t stride = StrideFor(items.size(), limit);
  std::vector<T> kept;
  for (std::size_t i = 0; i < items.size(); i += stride) kept.push_back(items[i]);
  return kept;
}

}  // namespace

Snapshot Session::TakeSnapshot(const SnapshotOptions& options, Deadline deadline) {
  options.Check();
  RequireTime(deadline, "snapshot");
  std::shared_lock map_lock(map_mutex_);
  const VoxelMap& map = mission_.map();
  Snapshot s;
  s.version = version_;
  s.resolution = map.resolution();
  // The level of detail: the finest cells that fit the limit, each level made from the one below
  // (a cell holding an occupied voxel is occupied, else frontier if it holds a frontier voxel).
  std::vector<std::uint64_t> occupied_cells = map.occupied_index().SortedKeys();
  std::vector<std::uint64_t> any_frontier_cells = map.SortedFrontierKeys();  // before removing occupied cells
  s.occupied_total = occupied_cells.size();
  s.frontier_total = any_frontier_cells.size();
  std::vector<std::uint64_t> frontier_cells;
  for (s.level = 0;; ++s.level) {
    if (s.level > 0) {
      occupied_cells = Coarser(occupied_cells);
      any_frontier_cells = Coarser(any_frontier_cells);
    }
    frontier_cells.clear();
    std::set_difference(any_frontier_cells.begin(), any_frontier_cells.end(), occupied_cells.begin(), occupied_cells.end(),
                        std::back_inserter(frontier_cells));
    if (occupied_cells.size() + frontier_cells.size() <= options.max_voxels || s.level == 15) break;
  }
  s.cell = map.resolution() * double(1 << s.level);
  for (const std::uint64_t c : occupied_cells) s.occupied.push_back(CellCentre(map, c, s.level));
  for (const std::uint64_t c : frontier_cells) s.frontier.push_back(CellCentre(map, c, s.level));
  // Every point_stride-th point of the point store in key order (the same snapshot for the same
  // map), picked while walking it: the store is not copied.
  s.points_total = map.NumPoints();
  s.point_stride = StrideFor(s.points_total, options.max_points);
  std::vector<std::uint64_t> stored;
  for (const auto& [key, list] : map.point_store()) stored.push_back(key);
  std::sort(stored.begin(), stored.end());
  std::size_t index = 0;
  for (const std::uint64_t key : stored)
    for (const MapPoint& p : map.point_store().at(key))
      if (index++ % s.point_stride == 0) s.points.push_back(p.mean);
  // Each agent's state under its own lock, one at a time and only for the copy: a snapshot does
  // not hold up the agents' goals while it reads the map.
  for (std::size_t i = 0; i < agents(); ++i) {
    const std::unique_lock agent_lock = LockAgent(int(i));
    s.agents.push_back(mission_.AgentPose(int(i)));
    s.goals.push_back(mission_.goal(int(i)));
    s.particles.push_back(options.particles ? EveryNth(mission_.estimator(int(i)).particles(), options.max_particles)
                                            : std::vector<Particle>{});
  }
  std::lock_guard lock(paths_mutex_);
  s.paths = last_paths_;
  return s;
}

void Session::Save(const std::filesystem::path& path) const {
  std::shared_lock lock(map_mutex_);
  mission_.map().Save(path);
}

void Session::Load(const std::filesystem::path& path) {
  VoxelMap loaded(options().Map());
  loaded.Load(path);  // throws on a broken file; the session's map is untouched
  if (std::abs(loaded.resolution() - options().resolution) > 1e-12)
    throw std::invalid_argument("load_map: the file's resolution " + std::to_string(loaded.resolution()) +
                                " differs from the session's " + std::to_string(options().resolution));
  std::unique_lock lock(map_mutex_);
  mission_.ReplaceMap(std::move(loaded));
  Changed();
}

}  // namespace scenic::server
