#include "planning/scenic_planner.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "planning/ompl_planners.h"
#include "planning/stereo_cost.h"

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

// An empty box of free space (no occupied voxel at all) of nx x ny x nz cells.
VoxelMap EmptySpace(int nx, int ny, int nz) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) empty.push_back(Cell(i, j, k));
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  return map;
}

PoseSampler BoxSampler(Eigen::Vector3d lo, Eigen::Vector3d hi) {
  return [lo, hi](std::mt19937_64* rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0), yaw(-M_PI, M_PI);
    const Eigen::Vector3d p = lo + Eigen::Vector3d(u(*rng), u(*rng), u(*rng)).cwiseProduct(hi - lo);
    return Pose::FromPositionYawPitch(p, yaw(*rng));
  };
}

double ClosestApproach(const std::vector<Pose>& path, const Eigen::Vector3d& point) {
  double best = INFINITY;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector3d a = path[i].position, b = path[i + 1].position;
    const double t = std::clamp((point - a).dot(b - a) / std::max(1e-12, (b - a).squaredNorm()), 0.0, 1.0);
    best = std::min(best, (a + t * (b - a) - point).norm());
  }
  return best;
}

TEST(ScenicPlannerTest, EdgeCostIsEq10) {
  EXPECT_DOUBLE_EQ(EdgeCost(1.0, 3.0, 0.5), 1.0);  // (1 + 3) / 2 * 0.5
  EXPECT_DOUBLE_EQ(EdgeCost(0.0, 0.0, 2.0), 0.0);
}

// In empty space, sampling around the straight line, the scenic path is within a factor 1.6 of it.
TEST(ScenicPlannerTest, EmptyMapPathIsNearlyStraight) {
  const VoxelMap map = EmptySpace(100, 40, 30);
  ScenicPlannerOptions options;
  options.navigability.robot_radius = 0.1;
  ScenicPlanner planner(map, BoxSampler({0.3, 0.3, 0.5}, {4.7, 1.7, 1.0}), options);
  PlanRequest request;
  request.start = Pose::FromPositionYawPitch({0.5, 1.0, 0.75}, 0.0);
  request.goal = Pose::FromPositionYawPitch({4.5, 1.0, 0.75}, 0.0);
  const PlanResult result = planner.Solve(request);
  ASSERT_EQ(result.status, PlanResult::Status::kReachedGoal);
  RecordProperty("length_over_straight", std::to_string(result.length / 4.0));
  EXPECT_LT(result.length, 1.6 * 4.0);
}

// A dense particle cluster 1.2 m off the straight line: the scenic path, whose samples come from
// the particles, passes measurably closer to it than OMPL RRT*'s shortest path.
TEST(ScenicPlannerTest, PathIsDrawnTowardsTheParticleCluster) {
  const VoxelMap map = EmptySpace(100, 60, 30);
  const Eigen::Vector3d cluster(2.5, 2.4, 0.75);
  PoseSampler particles = [cluster](std::mt19937_64* rng) {
    std::normal_distribution<double> n(0.0, 0.15);
    std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
    return Pose::FromPositionYawPitch(cluster + Eigen::Vector3d(n(*rng), n(*rng), 0.3 * n(*rng)), yaw(*rng));
  };
  ScenicPlannerOptions options;
  options.navigability.robot_radius = 0.1;
  ScenicPlanner scenic(map, particles, options);
  OmplPlannerOptions ompl_options;
  ompl_options.navigability.robot_radius = 0.1;
  OmplPlanner rrtstar(map, ompl_options);
  PlanRequest request;
  request.start = Pose::FromPositionYawPitch({0.5, 1.2, 0.75}, 0.0);
  request.goal = Pose::FromPositionYawPitch({4.5, 1.2, 0.75}, 0.0);
  request.time_budget = 2.0;
  double scenic_mean = 0, rrt_mean = 0;
  const int trials = 5;
  for (int t = 0; t < trials; ++t) {
    const PlanResult a = scenic.Solve(request), b = rrtstar.Solve(request);
    ASSERT_EQ(a.status, PlanResult::Status::kReachedGoal);
    ASSERT_EQ(b.status, PlanResult::Status::kReachedGoal);
    scenic_mean += ClosestApproach(a.path, cluster) / trials;
    rrt_mean += ClosestApproach(b.path, cluster) / trials;
  }
  RecordProperty("scenic_closest_approach", std::to_string(scenic_mean));
  RecordProperty("rrtstar_closest_approach", std::to_string(rrt_mean));
  EXPECT_LT(scenic_mean, rrt_mean - 0.3);
}

// Between two poses along a wall, looking at it from 1.2 m, the SfM tree keeps successive views
// a good stereo pair: their baselines stay near the alpha rule d_B = d_LI / alpha (0.4 m here;
// the step Delta_q = 0.5 m leaves room for it).
TEST(ScenicPlannerTest, SfmPathAlongAWallKeepsBaselinesNearTheAlphaRule) {
  VoxelMap map = EmptySpace(120, 60, 30);
  std::vector<Eigen::Vector3d> wall;
  for (int i = 0; i < 120; ++i)
    for (int k = 0; k < 30; ++k) wall.push_back(Cell(i, 59, k));
  map.SetVoxelStates(wall, VoxelState::kOccupied);
  const double wall_y = 59 * kRes;
  // Particles along the wall, 1.2 m from it, looking at it (roughly +y).
  PoseSampler particles = [wall_y](std::mt19937_64* rng) {
    std::uniform_real_distribution<double> x(0.5, 5.5), yaw(-0.4, 0.4);
    std::normal_distribution<double> n(0.0, 0.05);
    return Pose::FromPositionYawPitch({x(*rng), wall_y - 1.2 + n(*rng), 0.75}, M_PI / 2 + yaw(*rng));
  };
  ScenicPlannerOptions options;
  options.navigability.robot_radius = 0.1;
  options.step = 0.5;
  ScenicPlanner planner(map, particles, options);
  PlanRequest request;
  request.start = Pose::FromPositionYawPitch({0.8, wall_y - 1.2, 0.75}, M_PI / 2);
  request.goal = Pose::FromPositionYawPitch({5.2, wall_y - 1.2, 0.75}, M_PI / 2);
  request.max_iterations = 4000;
  const PlanResult result = planner.Solve(request);
  ASSERT_EQ(result.status, PlanResult::Status::kReachedGoal);
  std::vector<double> ratios;
  for (std::size_t i = 1; i < result.path.size(); ++i) {
    const auto intersection = PrincipalRayIntersection(result.path[i - 1], result.path[i]);
    if (!intersection) continue;
    const double d_b = (result.path[i].position - result.path[i - 1].position).norm();
    const double d_li = (*intersection - result.path[i - 1].position).norm();
    ratios.push_back(d_b / (d_li / options.stereo.alpha));
  }
  ASSERT_GE(ratios.size(), 4u);
  std::sort(ratios.begin(), ratios.end());
  const double median = ratios[ratios.size() / 2];
  RecordProperty("median_baseline_over_alpha_rule", std::to_string(median));
  EXPECT_GT(median, 0.5);
  EXPECT_LT(median, 1.5);
}

// Random maps of boxes: no returned path (complete or partial) ever collides.
TEST(ScenicPlannerTest, NoPathCollidesOnRandomMaps) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 6; ++trial) {
    VoxelMap map = EmptySpace(60, 60, 20);
    std::vector<Eigen::Vector3d> boxes;
    std::uniform_int_distribution<int> c(5, 50), s(2, 8);
    for (int b = 0; b < 8; ++b) {
      const int i0 = c(rng), j0 = c(rng), w = s(rng), h = s(rng);
      for (int i = i0; i < i0 + w; ++i)
        for (int j = j0; j < j0 + h; ++j)
          for (int k = 0; k < 20; ++k) boxes.push_back(Cell(i, j, k));
    }
    map.SetVoxelStates(boxes, VoxelState::kOccupied);
    ScenicPlannerOptions options;
    options.navigability.robot_radius = 0.1;
    options.seed = std::uint64_t(trial);
    const Navigability navigability(map, options.navigability);
    ScenicPlanner planner(map, BoxSampler({0.1, 0.1, 0.4}, {2.9, 2.9, 0.6}), options);
    std::uniform_real_distribution<double> u(0.2, 2.8);
    for (int q = 0; q < 4; ++q) {
      PlanRequest request;
      request.start = Pose::FromPositionYawPitch({u(rng), u(rng), 0.5}, 0.0);
      request.goal = Pose::FromPositionYawPitch({u(rng), u(rng), 0.5}, 1.0);
      request.max_iterations = 800;
      const PlanResult result = planner.Solve(request);
      if (result.status == PlanResult::Status::kInvalidStart || result.status == PlanResult::Status::kInvalidGoal) continue;
      for (std::size_t i = 1; i < result.path.size(); ++i)
        ASSERT_TRUE(navigability.IsMotionFree(result.path[i - 1].position, result.path[i].position));
      for (const Pose& p : result.path) ASSERT_TRUE(navigability.IsPositionFree(p.position));
    }
  }
}

}  // namespace
}  // namespace scenic
