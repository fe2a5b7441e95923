#include "planning/frontier_planner.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <unordered_set>

#include "geometry/option_check.h"
#include "planning/ompl_planners.h"
#include "raycast/ray_march.h"

namespace scenic {
namespace {

// The 26 neighbours of a packed key (keys at the range's edge wrap harmlessly: never frontier).
std::array<std::uint64_t, 26> Neighbours(std::uint64_t packed) {
  const VoxelKey k = UnpackKey(packed);
  std::array<std::uint64_t, 26> out{};
  int n = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dx || dy || dz)
          out[std::size_t(n++)] = PackKey(VoxelKey(std::uint16_t(k[0] + dx), std::uint16_t(k[1] + dy), std::uint16_t(k[2] + dz)));
  return out;
}

}  // namespace

std::vector<FrontierCluster> ClusterFrontier(const VoxelMap& map, int min_size) {
  const std::vector<std::uint64_t> keys = map.SortedFrontierKeys();
  std::unordered_set<std::uint64_t> unvisited(keys.begin(), keys.end());
  std::vector<FrontierCluster> clusters;
  for (std::uint64_t seed : keys) {
    if (!unvisited.erase(seed)) continue;
    FrontierCluster cluster;
    std::vector<std::uint64_t> stack = {seed};
    while (!stack.empty()) {
      const std::uint64_t k = stack.back();
      stack.pop_back();
      cluster.voxels.push_back(k);
      for (std::uint64_t n : Neighbours(k))
        if (unvisited.erase(n)) stack.push_back(n);
    }
    if (int(cluster.voxels.size()) < min_size) continue;
    std::sort(cluster.voxels.begin(), cluster.voxels.end());
    for (std::uint64_t k : cluster.voxels) cluster.centroid += map.CentreOf(UnpackKey(k));
    cluster.centroid /= double(cluster.voxels.size());
    clusters.push_back(std::move(cluster));
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const FrontierCluster& a, const FrontierCluster& b) { return a.voxels.size() > b.voxels.size(); });
  return clusters;
}

void FrontierOptions::Check() const {
  const OptionCheckFailure fail("FrontierOptions");
  if (min_cluster_size < 1) fail("min_cluster_size", min_cluster_size, "must be >= 1");
  if (view_distances.empty()) fail("view_distances", 0, "must list at least one distance");
  for (double d : view_distances)
    if (!(d > 0 && d < 50)) fail("view_distances", d, "must be in (0, 50) m");
  if (view_bearings < 1) fail("view_bearings", view_bearings, "must be >= 1");
  if (max_clusters_tried < 1) fail("max_clusters_tried", max_clusters_tried, "must be >= 1");
  if (!(view_range > 0)) fail("view_range", view_range, "must be positive");
  camera.Check();
  state_space.Check();
  navigability.Check();
}

FrontierPlanner::FrontierPlanner(const VoxelMap& map, const FrontierOptions& options)
    : map_(map), options_(options), navigability_(map, options.navigability),
      grid_(std::make_unique<DenseStateGrid>(map)) {
  options_.Check();
}

FrontierPlanner::~FrontierPlanner() = default;

// Cluster voxels (at most 200, evenly spread) in the camera's image within the view range that
// the camera sees: no occupied voxel on the way.
int FrontierPlanner::VisibleVoxels(const Pose& view, const FrontierCluster& cluster) const {
  const DenseStateGrid& grid = *grid_;
  const std::size_t stride = std::max<std::size_t>(1, cluster.voxels.size() / 200);
  int seen = 0;
  for (std::size_t i = 0; i < cluster.voxels.size(); i += stride) {
    const Eigen::Vector3d target = map_.CentreOf(UnpackKey(cluster.voxels[i]));
    const Eigen::Vector3d local = view.WorldToCamera(target);
    if (!(local.z() > options_.camera.near) || (target - view.position).norm() > options_.view_range) continue;
    const double u = options_.camera.fx * local.x() / local.z() + options_.camera.cx;
    const double v = options_.camera.fy * local.y() / local.z() + options_.camera.cy;
    if (u < 0 || v < 0 || u > options_.camera.width - 1 || v > options_.camera.height - 1) continue;
    const double distance = (target - view.position).norm() - 0.5 * map_.resolution();
    if (!MarchRay(grid, view.position, target - view.position, distance).hit_occupied) ++seen;
  }
  return seen;
}

std::optional<Pose> FrontierPlanner::BestViewpoint(const FrontierCluster& cluster) const {
  std::optional<Pose> best;
  int best_seen = 0;
  for (double distance : options_.view_distances)
    for (int b = 0; b < options_.view_bearings; ++b) {
      const double bearing = 2 * M_PI * b / options_.view_bearings;
      Eigen::Vector3d position = cluster.centroid + distance * Eigen::Vector3d(std::cos(bearing), std::sin(bearing), 0);
      if (options_.state_space.space == StateSpace::kSe2) position.z() = options_.state_space.se2_height;
      if (!navigability_.IsPositionFree(position)) continue;
      const Eigen::Vector3d to = cluster.centroid - position;
      const double yaw = std::atan2(to.y(), to.x());
      double pitch = 0;
      if (options_.state_space.space == StateSpace::kSe3)
        pitch = std::clamp(std::atan2(to.z(), to.head<2>().norm()), -options_.state_space.max_pitch, options_.state_space.max_pitch);
      const Pose view = Pose::FromPositionYawPitch(position, yaw, pitch);
      const int seen = VisibleVoxels(view, cluster);
      if (seen > best_seen) {
        best_seen = seen;
        best = view;
      }
    }
  return best;
}

PlanResult FrontierPlanner::Solve(const PlanRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  PlanResult result;
  if (!request.start.IsFinite() || !navigability_.IsPositionFree(request.start.position)) {
    result.status = PlanResult::Status::kInvalidStart;
    return result;
  }
  std::vector<FrontierCluster> clusters = ClusterFrontier(map_, options_.min_cluster_size);
  std::stable_sort(clusters.begin(), clusters.end(), [&](const FrontierCluster& a, const FrontierCluster& b) {
    return (a.centroid - request.start.position).squaredNorm() < (b.centroid - request.start.position).squaredNorm();
  });
  OmplPlannerOptions ompl;
  ompl.algorithm = OmplPlannerOptions::Algorithm::kRrtStar;
  ompl.range = options_.range;
  ompl.state_space = options_.state_space;
  ompl.navigability = options_.navigability;
  ompl.seed = options_.seed;
  int tried = 0;
  for (const FrontierCluster& cluster : clusters) {
    if (tried == options_.max_clusters_tried) break;
    const double left = request.time_budget - std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (left <= 0) break;
    const std::optional<Pose> view = BestViewpoint(cluster);
    if (!view) continue;
    ++tried;
    PlanRequest to_view = request;
    to_view.goal = *view;
    to_view.time_budget = left;
    PlanResult planned = OmplPlanner(map_, ompl).Solve(to_view);
    // RRT* ends within the goal tolerance; the view itself ends the path, so that its camera looks
    // at the cluster.
    if (planned.Solved() && navigability_.IsMotionFree(planned.path.back().position, view->position)) {
      planned.path.push_back(*view);
      planned.length = PathLength(planned.path);
    }
    if (planned.Solved() || planned.status == PlanResult::Status::kPartial) {
      planned.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return planned;
    }
  }
  result.status = PlanResult::Status::kNoPath;
  result.path = {request.start};
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace scenic
