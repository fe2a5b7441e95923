// The exploration planners on hand-built maps: rhnbv's values are the discounted gains summed
// along each branch, its best branch heads for the unobserved part and seeds the next tree;
// frontier clusters are the connected components of the frontier, the nearest is planned to.
#include <cmath>

#include <gtest/gtest.h>

#include "planning/frontier_planner.h"
#include "planning/rhnbv_planner.h"

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

// A 4 x 3 x 2 m room, shell occupied; the inside empty except the boxes given as unobserved.
struct Box {
  int i0, i1, j0, j1;  // unobserved columns [i0, i1) x [j0, j1), full height
};
VoxelMap Room(const std::vector<Box>& unobserved) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied;
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 60; ++j)
      for (int k = 0; k < 40; ++k) {
        const bool shell = i == 0 || j == 0 || k == 0 || i == 79 || j == 59 || k == 39;
        bool hidden = false;
        for (const Box& b : unobserved) hidden |= i >= b.i0 && i < b.i1 && j >= b.j0 && j < b.j1;
        if (shell) occupied.push_back(Cell(i, j, k));
        else if (!hidden) empty.push_back(Cell(i, j, k));
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  return map;
}

PlanRequest From(const Eigen::Vector3d& p) {
  PlanRequest r;
  r.start = Pose::FromPositionYawPitch(p, 0.0);
  r.max_iterations = 2000;
  r.time_budget = 10;
  return r;
}

RhnbvOptions Rhnbv() {
  RhnbvOptions o;
  o.camera.far = 4;
  o.navigability.robot_radius = 0.15;
  return o;
}

TEST(RhnbvTest, ValuesAreDiscountedGainsAlongTheBranchAndTheBestBranchSeesTheUnknown) {
  const VoxelMap map = Room({{60, 79, 1, 59}});  // the far end (x > 3 m) is unobserved
  RhnbvPlanner planner(map, Rhnbv());
  const PlanResult result = planner.Solve(From({0.8, 1.5, 1.0}));
  ASSERT_EQ(result.status, PlanResult::Status::kReachedGoal);
  const auto& tree = planner.tree();
  ASSERT_GE(tree.size(), 31u);  // the root and the initial 30 nodes
  for (std::size_t i = 1; i < tree.size(); ++i) {
    const auto& node = tree[i];
    const auto& parent = tree[std::size_t(node.parent)];
    EXPECT_NEAR(node.distance, parent.distance + (node.pose.position - parent.pose.position).norm(), 1e-12);
    EXPECT_NEAR(node.value, parent.value + node.gain * std::exp(-0.5 * node.distance), 1e-12);  // lambda 0.5
    EXPECT_LE((node.pose.position - parent.pose.position).norm(), 1.0 + 1e-9);  // the extension range
  }
  // The best node: the largest value, and it sees some of the unobserved end.
  double best = 0;
  for (const auto& node : tree) best = std::max(best, node.value);
  EXPECT_DOUBLE_EQ(-result.cost, best);
  DenseStateGrid grid(map);
  EXPECT_GT(UnobservedGain(grid, result.path.back(), Rhnbv().camera, Rhnbv().gain), 0.0);
}

TEST(RhnbvTest, AnExploredRoomHasNoGainAndTheSeedBranchComesFirst) {
  const VoxelMap known = Room({});
  RhnbvOptions options = Rhnbv();
  options.cutoff_iterations = 60;
  const PlanResult none = RhnbvPlanner(known, options).Solve(From({0.8, 1.5, 1.0}));
  EXPECT_EQ(none.status, PlanResult::Status::kPartial);  // nothing left to see
  ASSERT_EQ(none.path.size(), 1u);

  const VoxelMap map = Room({{60, 79, 1, 59}});
  options.seed_branch = {Pose::FromPositionYawPitch({1.5, 1.5, 1.0}, 0.0), Pose::FromPositionYawPitch({2.3, 1.5, 1.0}, 0.0)};
  RhnbvPlanner planner(map, options);
  planner.Solve(From({0.8, 1.5, 1.0}));
  ASSERT_GE(planner.tree().size(), 3u);
  EXPECT_EQ(planner.tree()[1].pose.position, options.seed_branch[0].position);
  EXPECT_EQ(planner.tree()[2].parent, 1);
  EXPECT_EQ(planner.tree()[2].pose.position, options.seed_branch[1].position);
}

TEST(FrontierTest, ClustersAreConnectedComponentsAndTheNearestIsPlannedTo) {
  // Two unobserved pockets: a large one at the far end, a small one near the start.
  const VoxelMap map = Room({{70, 79, 1, 59}, {20, 26, 40, 46}});
  const std::vector<FrontierCluster> clusters = ClusterFrontier(map, 10);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_GT(clusters[0].voxels.size(), clusters[1].voxels.size());  // largest first
  for (const FrontierCluster& c : clusters)
    for (std::uint64_t k : c.voxels) EXPECT_TRUE(map.IsFrontier(UnpackKey(k)));
  EXPECT_EQ(clusters[0].voxels.size() + clusters[1].voxels.size(), map.NumFrontier());
  EXPECT_GT(clusters[0].centroid.x(), 3.4);
  // From near the small pocket, the planner goes to look at it (the nearest), from a free view.
  FrontierOptions options;
  options.navigability.robot_radius = 0.15;
  options.camera.far = 4;
  FrontierPlanner planner(map, options);
  const PlanResult result = planner.Solve(From({0.8, 2.0, 1.0}));
  ASSERT_TRUE(result.Solved()) << ToString(result.status);
  const Pose& view = result.path.back();
  const Eigen::Vector3d small = clusters[1].centroid;
  EXPECT_LT((view.position - small).norm(), 2.5);
  EXPECT_GT(view.OpticalAxis().dot((small - view.position).normalized()), 0.9);  // it looks at it
  // No frontier left: nothing to plan to.
  EXPECT_EQ(FrontierPlanner(Room({}), options).Solve(From({0.8, 2.0, 1.0})).status, PlanResult::Status::kNoPath);
}

}  // namespace
}  // namespace scenic
