#include "geometry/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

namespace scenic {
namespace {

const Eigen::Matrix3d kSmall = Eigen::Matrix3d::Identity() * 1e-6;  // 1 mm standard deviation

// Centre of voxel (i, j, k) at the default 5 cm resolution (voxel i spans [0.05 i, 0.05 (i+1))).
Eigen::Vector3d Cell(int i, int j, int k) { return {0.05 * i + 0.025, 0.05 * j + 0.025, 0.05 * k + 0.025}; }

IntegrationReport Observe(VoxelMap* map, const Eigen::Vector3d& point, const Eigen::Vector3d& origin,
                          const Eigen::Matrix3d& covariance = kSmall) {
  const Eigen::Vector3d points[1] = {point};
  const Eigen::Matrix3d covariances[1] = {covariance};
  const Eigen::Vector3d origins[1] = {origin};
  return map->Integrate(points, covariances, origins);
}

bool Changed(const IntegrationReport& report, const VoxelKey& key, VoxelState before, VoxelState after) {
  return std::any_of(report.state_changes.begin(), report.state_changes.end(), [&](const VoxelChange& c) {
    return c.key == key && c.before == before && c.after == after;
  });
}

TEST(VoxelMapTest, RayCarvesFreeSpaceAndOccupiesEndVoxel) {
  VoxelMap map;
  const IntegrationReport report = Observe(&map, Cell(10, 0, 0), Cell(0, 0, 0));
  EXPECT_EQ(map.StateAt(Cell(10, 0, 0)), VoxelState::kOccupied);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(map.StateAt(Cell(i, 0, 0)), VoxelState::kEmpty) << i;
  EXPECT_EQ(map.StateAt(Cell(11, 0, 0)), VoxelState::kUnobserved);
  EXPECT_EQ(map.StateAt(Cell(5, 1, 0)), VoxelState::kUnobserved);
  EXPECT_EQ(report.state_changes.size(), 11u);
  EXPECT_TRUE(Changed(report, *map.KeyOf(Cell(10, 0, 0)), VoxelState::kUnobserved, VoxelState::kOccupied));
  EXPECT_TRUE(Changed(report, *map.KeyOf(Cell(3, 0, 0)), VoxelState::kUnobserved, VoxelState::kEmpty));
  ASSERT_EQ(report.points_changed.size(), 1u);
  EXPECT_EQ(report.points_changed[0], *map.KeyOf(Cell(10, 0, 0)));
  EXPECT_EQ(map.NumOccupied(), 1u);
  EXPECT_EQ(map.NumEmpty(), 10u);
  EXPECT_EQ(map.NumPoints(), 1u);
  EXPECT_EQ(map.PointsIn(*map.KeyOf(Cell(10, 0, 0))).size(), 1u);
}

TEST(VoxelMapTest, OccupiedVoxelBecomesEmptyAfterEnoughMissesAndLosesItsPoints) {
  VoxelMap map;
  Observe(&map, Cell(5, 0, 0), Cell(0, 0, 0));  // log-odds +0.85
  const VoxelKey key = *map.KeyOf(Cell(5, 0, 0));
  ASSERT_EQ(map.StateOf(key), VoxelState::kOccupied);
  // Each ray to (10, 0, 0) passes through (5, 0, 0): a miss of -0.41. Two misses leave it
  // occupied (+0.03), the third makes it empty.
  for (int miss = 1; miss <= 3; ++miss) {
    const IntegrationReport report = Observe(&map, Cell(10, 0, 0), Cell(0, 0, 0));
    if (miss < 3) {
      EXPECT_EQ(map.StateOf(key), VoxelState::kOccupied) << miss;
      EXPECT_FALSE(Changed(report, key, VoxelState::kOccupied, VoxelState::kEmpty));
    } else {
      EXPECT_EQ(map.StateOf(key), VoxelState::kEmpty);
      EXPECT_TRUE(Changed(report, key, VoxelState::kOccupied, VoxelState::kEmpty));
      EXPECT_EQ(report.points_removed_with_voxel, 1u);
    }
  }
  EXPECT_TRUE(map.PointsIn(key).empty());
  EXPECT_EQ(map.NumOccupied(), 1u);  // only (10, 0, 0)
  EXPECT_FALSE(map.occupied_index().Contains(PackKey(key)));
}

TEST(VoxelMapTest, EmptyVoxelBecomesOccupiedWhenHit) {
  VoxelMap map;
  Observe(&map, Cell(10, 0, 0), Cell(0, 0, 0));  // (5, 0, 0) carved: -0.41
  const VoxelKey key = *map.KeyOf(Cell(5, 0, 0));
  ASSERT_EQ(map.StateOf(key), VoxelState::kEmpty);
  const IntegrationReport report = Observe(&map, Cell(5, 0, 0), Cell(0, 0, 0));  // +0.85
  EXPECT_EQ(map.StateOf(key), VoxelState::kOccupied);
  EXPECT_TRUE(Changed(report, key, VoxelState::kEmpty, VoxelState::kOccupied));
  EXPECT_TRUE(map.occupied_index().Contains(PackKey(key)));
}

TEST(VoxelMapTest, SetVoxelStatesCoversEveryTransition) {
  VoxelMap map;
  const Eigen::Vector3d p[1] = {Cell(2, 2, 2)};
  const VoxelKey key = *map.KeyOf(p[0]);
  const VoxelState sequence[] = {VoxelState::kEmpty, VoxelState::kOccupied, VoxelState::kUnobserved,
                                 VoxelState::kOccupied, VoxelState::kEmpty, VoxelState::kUnobserved};
  VoxelState previous = VoxelState::kUnobserved;
  for (VoxelState state : sequence) {
    const IntegrationReport report = map.SetVoxelStates(p, state);
    EXPECT_EQ(map.StateOf(key), state);
    ASSERT_EQ(report.state_changes.size(), 1u);
    EXPECT_EQ(report.state_changes[0].before, previous);
    EXPECT_EQ(report.state_changes[0].after, state);
    EXPECT_EQ(map.NumOccupied(), state == VoxelState::kOccupied ? 1u : 0u);
    // An empty voxel makes its six unobserved neighbours frontier voxels.
    EXPECT_EQ(map.NumFrontier(), state == VoxelState::kEmpty ? 6u : 0u);
    previous = state;
  }
}

TEST(VoxelMapTest, OccupiedWinsOverFreeInOneUpdate) {
  VoxelMap map;
  // The ray to (8, 0, 0) passes through (4, 0, 0), which another point of the same update hits.
  const Eigen::Vector3d points[2] = {Cell(8, 0, 0), Cell(4, 0, 0)};
  const Eigen::Matrix3d covariances[2] = {kSmall, kSmall};
  const Eigen::Vector3d origins[1] = {Cell(0, 0, 0)};
  map.Integrate(points, covariances, origins);
  EXPECT_EQ(map.StateAt(Cell(4, 0, 0)), VoxelState::kOccupied);
  EXPECT_EQ(map.StateAt(Cell(6, 0, 0)), VoxelState::kEmpty);
}

TEST(VoxelMapTest, NoOriginsOnlyUpdatesEndVoxels) {
  VoxelMap map;
  const Eigen::Vector3d points[1] = {Cell(8, 0, 0)};
  const Eigen::Matrix3d covariances[1] = {kSmall};
  const IntegrationReport report = map.Integrate(points, covariances, {});
  EXPECT_EQ(report.state_changes.size(), 1u);
  EXPECT_EQ(map.StateAt(Cell(4, 0, 0)), VoxelState::kUnobserved);
}

TEST(VoxelMapTest, SecondObservationFusesInInformationForm) {
  VoxelMap map;
  const Eigen::Matrix3d c1 = Eigen::Vector3d(4e-6, 1e-6, 1e-6).asDiagonal();
  const Eigen::Matrix3d c2 = Eigen::Vector3d(1e-6, 4e-6, 1e-6).asDiagonal();
  const Eigen::Vector3d p1 = Cell(5, 5, 5), p2 = Cell(5, 5, 5) + Eigen::Vector3d(0.002, -0.001, 0.0);
  Observe(&map, p1, Cell(5, 5, 0), c1);
  const IntegrationReport report = Observe(&map, p2, Cell(5, 5, 0), c2);
  EXPECT_EQ(report.points_fused, 1u);
  const auto points = map.PointsIn(*map.KeyOf(p1));
  ASSERT_EQ(points.size(), 1u);
  // By hand, per axis: var = 1/(1/a + 1/b), mean = var (m1/a + m2/b).
  const double vx = 1.0 / (1.0 / 4e-6 + 1.0 / 1e-6), vy = vx, vz = 0.5e-6;
  EXPECT_NEAR(points[0].covariance(0, 0), vx, 1e-15);
  EXPECT_NEAR(points[0].covariance(1, 1), vy, 1e-15);
  EXPECT_NEAR(points[0].covariance(2, 2), vz, 1e-15);
  EXPECT_NEAR(points[0].mean.x(), vx * (p1.x() / 4e-6 + p2.x() / 1e-6), 1e-12);
  EXPECT_NEAR(points[0].mean.y(), vy * (p1.y() / 1e-6 + p2.y() / 4e-6), 1e-12);
  EXPECT_EQ(points[0].observations, 2u);

  // Far outside the gate (2 cm with 1 mm sigmas) in the same voxel: a second point.
  const IntegrationReport far = Observe(&map, p1 + Eigen::Vector3d(0, 0, 0.02), Cell(5, 5, 0));
  EXPECT_EQ(far.points_added, 1u);
  EXPECT_EQ(map.PointsIn(*map.KeyOf(p1)).size(), 2u);
}

TEST(VoxelMapTest, CapKeepsTheMostCertainPoints) {
  VoxelMapOptions options;
  options.max_points_per_voxel = 3;
  VoxelMap map(options);
  // Five well-separated points (corners of one voxel, inset 5 mm) with sigmas 1..5 mm, in a
  // scrambled order; the three with the smallest sigma must stay.
  const double sigmas_mm[5] = {4, 1, 5, 3, 2};
  const Eigen::Vector3d corner(0.005, 0.005, 0.005);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int i = 0; i < 5; ++i) {
    points.push_back(corner + 0.04 * Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1));
    covariances.push_back(Eigen::Matrix3d::Identity() * std::pow(sigmas_mm[i] * 1e-3, 2));
  }
  const IntegrationReport report = map.Integrate(points, covariances, {});
  EXPECT_EQ(report.points_dropped_by_cap, 2u);
  const auto stored = map.PointsIn(*map.KeyOf(corner));
  ASSERT_EQ(stored.size(), 3u);
  std::multiset<long> kept_sigmas_um;
  for (const MapPoint& p : stored) kept_sigmas_um.insert(std::lround(std::sqrt(p.covariance(0, 0)) * 1e6));
  EXPECT_EQ(kept_sigmas_um, (std::multiset<long>{1000, 2000, 3000}));
  EXPECT_EQ(map.NumPoints(), 3u);
}

TEST(VoxelMapTest, BadPointsAreCountedAndNeverInserted) {
  VoxelMap map;
  Observe(&map, Cell(3, 3, 3), Cell(0, 0, 0));
  const std::string before = map.Serialize();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::Matrix3d asymmetric = kSmall;
  asymmetric(0, 1) = 1e-7;
  Eigen::Matrix3d infinite = kSmall;
  infinite(1, 1) = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d points[5] = {{nan, 0, 0}, Cell(1, 1, 1), Cell(2, 2, 2), Cell(4, 4, 4), {1e7, 0, 0}};
  const Eigen::Matrix3d covariances[5] = {kSmall, infinite, asymmetric, -kSmall, kSmall};
  const Eigen::Vector3d origins[1] = {Cell(0, 0, 0)};
  const IntegrationReport report = map.Integrate(points, covariances, origins);
  EXPECT_EQ(report.points_in, 5u);
  EXPECT_EQ(report.points_accepted, 0u);
  EXPECT_EQ(report.rejected_non_finite, 2u);
  EXPECT_EQ(report.rejected_not_spd, 2u);
  EXPECT_EQ(report.rejected_out_of_bounds, 1u);
  EXPECT_EQ(map.Serialize(), before);
}

TEST(VoxelMapTest, BrokenContractThrowsAndChangesNothing) {
  VoxelMap map;
  Observe(&map, Cell(3, 3, 3), Cell(0, 0, 0));
  const std::string before = map.Serialize();
  const Eigen::Vector3d points[1] = {Cell(6, 6, 6)};
  const Eigen::Matrix3d covariances[1] = {kSmall};
  const Eigen::Vector3d nan_origin[1] = {{0, std::numeric_limits<double>::quiet_NaN(), 0}};
  EXPECT_THROW(map.Integrate(points, covariances, nan_origin), std::invalid_argument);
  const Eigen::Vector3d origins[1] = {Cell(0, 0, 0)};
  EXPECT_THROW(map.Integrate(points, std::span<const Eigen::Matrix3d>(), origins), std::invalid_argument);
  const Eigen::Vector3d bad_positions[2] = {Cell(1, 1, 1), {INFINITY, 0, 0}};
  EXPECT_THROW(map.SetVoxelStates(bad_positions, VoxelState::kOccupied), std::invalid_argument);
  EXPECT_EQ(map.Serialize(), before);
  VoxelMapOptions bad;
  bad.resolution = -1;
  EXPECT_THROW(VoxelMap{bad}, std::invalid_argument);
}

// `n` points at random voxel centres of the 20^3 cells from the origin, seen from a random cell
// and from the block's centre.
IntegrationReport IntegrateRandomCells(VoxelMap* map, std::mt19937* rng, int n) {
  std::uniform_int_distribution<int> cell(0, 19);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int i = 0; i < n; ++i) {
    points.push_back(Cell(cell(*rng), cell(*rng), cell(*rng)));
    covariances.push_back(kSmall);
  }
  const Eigen::Vector3d origins[2] = {Cell(cell(*rng), cell(*rng), cell(*rng)), Cell(10, 10, 10)};
  return map->Integrate(points, covariances, origins);
}

// Frontier and indices must equal what a from-scratch scan of the tree gives, after many
// incremental updates of every kind.
TEST(VoxelMapTest, IncrementalFrontierAndIndexMatchBruteForce) {
  VoxelMap map;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> cell(0, 19);
  for (int round = 0; round < 30; ++round) {
    IntegrateRandomCells(&map, &rng, 40);
    if (round % 5 == 4) {
      const Eigen::Vector3d forced[3] = {Cell(cell(rng), cell(rng), cell(rng)), Cell(cell(rng), cell(rng), cell(rng)),
                                         Cell(cell(rng), cell(rng), cell(rng))};
      map.SetVoxelStates(forced, VoxelState(round % 3));
    }
  }
  std::set<std::uint64_t> expected_frontier, expected_occupied;
  map.ForEachVoxel(VoxelState::kEmpty, [&](const VoxelKey& key) {
    for (const VoxelKey& n : FaceNeighbours(key))
      if (map.StateOf(n) == VoxelState::kUnobserved) expected_frontier.insert(PackKey(n));
  });
  map.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) { expected_occupied.insert(PackKey(key)); });
  EXPECT_EQ(std::set<std::uint64_t>(map.frontier().begin(), map.frontier().end()), expected_frontier);
  EXPECT_EQ(map.NumOccupied(), expected_occupied.size());
  for (std::uint64_t k : expected_occupied) EXPECT_TRUE(map.occupied_index().Contains(k));
  EXPECT_EQ(map.frontier_index().size(), expected_frontier.size());
  for (const auto& [key, points] : map.point_store()) {
    EXPECT_EQ(map.StateOf(UnpackKey(key)), VoxelState::kOccupied);
    EXPECT_FALSE(points.empty());
  }

  // Closest occupied voxel and radius queries of the map against a linear scan.
  std::vector<Eigen::Vector3d> occupied_centres;
  for (std::uint64_t k : expected_occupied) occupied_centres.push_back(map.CentreOf(UnpackKey(k)));
  ASSERT_FALSE(occupied_centres.empty());
  std::uniform_real_distribution<double> coordinate(-0.2, 1.2);
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng));
    double best = INFINITY;
    std::size_t within = 0;
    for (const auto& c : occupied_centres) {
      best = std::min(best, (c - p).norm());
      if ((c - p).norm() <= 0.15) ++within;
    }
    const auto nearest = map.occupied_index().FindNearest(p);
    ASSERT_TRUE(nearest.has_value());
    EXPECT_NEAR(nearest->distance, best, 1e-12);
    EXPECT_EQ(map.StateOf(UnpackKey(nearest->entry.key)), VoxelState::kOccupied);
    EXPECT_EQ(map.occupied_index().FindWithinRadius(p, 0.15).size(), within);
  }
}

// The change report of every update against a brute-force diff of the voxel states and the
// frontier over the whole region the observations can reach (cells -1..20 on each axis), before
// and after: the report's lists must be exactly those differences.
TEST(VoxelMapTest, ChangeReportEqualsTheBruteForceDiffOfEveryUpdate) {
  VoxelMap map;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> cell(0, 19);
  auto snapshot = [&map] {
    std::map<std::uint64_t, VoxelState> states;
    for (int i = -1; i <= 20; ++i)
      for (int j = -1; j <= 20; ++j)
        for (int k = -1; k <= 20; ++k) {
          const VoxelKey key = *map.KeyOf(Cell(i, j, k));
          states[PackKey(key)] = map.StateOf(key);
        }
    return states;
  };
  std::size_t changes_seen = 0;
  for (int round = 0; round < 25; ++round) {
    const std::map<std::uint64_t, VoxelState> before = snapshot();
    const std::set<std::uint64_t> frontier_before(map.frontier().begin(), map.frontier().end());
    IntegrationReport report;
    if (round % 6 == 5) {
      const Eigen::Vector3d forced[2] = {Cell(cell(rng), cell(rng), cell(rng)), Cell(cell(rng), cell(rng), cell(rng))};
      report = map.SetVoxelStates(forced, VoxelState(round % 3));
    } else {
      report = IntegrateRandomCells(&map, &rng, 30);
    }
    const std::map<std::uint64_t, VoxelState> after = snapshot();
    std::set<std::tuple<std::uint64_t, int, int>> expected, reported;
    for (const auto& [key, state] : after)
      if (state != before.at(key)) expected.insert({key, int(before.at(key)), int(state)});
    for (const VoxelChange& c : report.state_changes) reported.insert({PackKey(c.key), int(c.before), int(c.after)});
    EXPECT_EQ(reported, expected) << "round " << round;
    EXPECT_EQ(report.state_changes.size(), reported.size()) << "a change reported twice, round " << round;
    changes_seen += expected.size();

    const std::set<std::uint64_t> frontier_after(map.frontier().begin(), map.frontier().end());
    std::set<std::uint64_t> added, removed, reported_added, reported_removed;
    std::set_difference(frontier_after.begin(), frontier_after.end(), frontier_before.begin(), frontier_before.end(),
                        std::inserter(added, added.end()));
    std::set_difference(frontier_before.begin(), frontier_before.end(), frontier_after.begin(), frontier_after.end(),
                        std::inserter(removed, removed.end()));
    for (const VoxelKey& k : report.frontier_added) reported_added.insert(PackKey(k));
    for (const VoxelKey& k : report.frontier_removed) reported_removed.insert(PackKey(k));
    EXPECT_EQ(reported_added, added) << "round " << round;
    EXPECT_EQ(reported_removed, removed) << "round " << round;
  }
  EXPECT_GT(changes_seen, 1000u);  // the observations did change the map
}

// Oracle for the incrementally kept known bounds: OctoMap's leaves, each a box of its size.
std::optional<AlignedBox> LeafBounds(const VoxelMap& map) {
  const octomap::OcTree& tree = map.octree();
  if (tree.getRoot() == nullptr) return std::nullopt;
  AlignedBox box{Eigen::Vector3d::Constant(INFINITY), Eigen::Vector3d::Constant(-INFINITY)};
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const Eigen::Vector3d centre(it.getX(), it.getY(), it.getZ());
    box.min = box.min.cwiseMin(centre - Eigen::Vector3d::Constant(it.getSize() / 2));
    box.max = box.max.cwiseMax(centre + Eigen::Vector3d::Constant(it.getSize() / 2));
  }
  return box;
}

void ExpectBoundsMatchLeaves(const VoxelMap& map, const std::string& step) {
  const std::optional<AlignedBox> expected = LeafBounds(map), actual = map.KnownBounds();
  ASSERT_EQ(actual.has_value(), expected.has_value()) << step;
  if (!expected) return;
  EXPECT_LT((actual->min - expected->min).cwiseAbs().maxCoeff(), 1e-9) << step;
  EXPECT_LT((actual->max - expected->max).cwiseAbs().maxCoeff(), 1e-9) << step;
}

TEST(VoxelMapTest, KnownBoundsFollowEveryUpdateAndMatchOctomapLeaves) {
  VoxelMap map;
  EXPECT_FALSE(map.KnownBounds().has_value());
  // Hand case: one ray along x from voxel 0 to voxel 10 knows voxels 0..10 of row (0, 0).
  Observe(&map, Cell(10, 0, 0), Cell(0, 0, 0));
  ASSERT_TRUE(map.KnownBounds().has_value());
  EXPECT_LT((map.KnownBounds()->min - Eigen::Vector3d(0, 0, 0)).norm(), 1e-9);
  EXPECT_LT((map.KnownBounds()->max - Eigen::Vector3d(0.55, 0.05, 0.05)).norm(), 1e-9);
  // Forgetting the far end shrinks them to voxels 0..9.
  const Eigen::Vector3d end[1] = {Cell(10, 0, 0)};
  map.SetVoxelStates(end, VoxelState::kUnobserved);
  EXPECT_LT((map.KnownBounds()->max - Eigen::Vector3d(0.50, 0.05, 0.05)).norm(), 1e-9);
  // Random integrations (negative coordinates too), forced states, forgetting, a save and load.
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> cell(-15, 15);
  auto random_cell = [&] { return Cell(cell(rng), cell(rng), cell(rng)); };
  for (int round = 0; round < 25; ++round) {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix3d> covariances;
    for (int i = 0; i < 20; ++i) {
      points.push_back(random_cell());
      covariances.push_back(kSmall);
    }
    const Eigen::Vector3d origins[1] = {random_cell()};
    map.Integrate(points, covariances, origins);
    ExpectBoundsMatchLeaves(map, "integrate " + std::to_string(round));
    const Eigen::Vector3d forced[2] = {random_cell(), random_cell()};
    map.SetVoxelStates(forced, VoxelState(round % 3));
    ExpectBoundsMatchLeaves(map, "set states " + std::to_string(round));
  }
  const VoxelMap loaded = VoxelMap::Deserialize(map.Serialize());
  ExpectBoundsMatchLeaves(loaded, "loaded");
  // Forgetting every known voxel leaves no bounds.
  std::vector<Eigen::Vector3d> all;
  for (VoxelState state : {VoxelState::kEmpty, VoxelState::kOccupied})
    map.ForEachVoxel(state, [&](const VoxelKey& key) { all.push_back(map.CentreOf(key)); });
  map.SetVoxelStates(all, VoxelState::kUnobserved);
  EXPECT_FALSE(map.KnownBounds().has_value());
}

// Oracle: ForEachKnownLeaf visits OctoMap's leaves in its leaf iterator's order, with the same
// index keys, sizes and states, on a map with pruned free space (leaves of 8^3 and more), and
// ForEachVoxel expands them voxel by voxel; ForEachKnownLeafInParallel visits the same leaves.
TEST(VoxelMapTest, ForEachKnownLeafIsOctomapsLeafIteration) {
  VoxelMap map;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> cell(-40, 40);
  for (int round = 0; round < 12; ++round) {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix3d> covariances;
    for (int i = 0; i < 60; ++i) {
      points.push_back(Cell(cell(rng), cell(rng), cell(rng)));
      covariances.push_back(kSmall);
    }
    const Eigen::Vector3d origins[1] = {Cell(cell(rng) / 4, cell(rng) / 4, cell(rng) / 4)};
    map.Integrate(points, covariances, origins);
  }
  std::vector<Eigen::Vector3d> block;  // a free block of 24^3 voxels: pruned into 8^3 leaves
  for (int z = 0; z < 24; ++z)
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) block.push_back(Cell(48 + x, 48 + y, 48 + z));
  map.SetVoxelStates(block, VoxelState::kEmpty);
  struct Leaf {
    VoxelKey base;
    unsigned size;
    VoxelState state;
    bool operator==(const Leaf& o) const { return base == o.base && size == o.size && state == o.state; }
  };
  std::vector<Leaf> visited, iterated;
  map.ForEachKnownLeaf([&](const VoxelKey& base, unsigned size, VoxelState state) { visited.push_back({base, size, state}); });
  const octomap::OcTree& tree = map.octree();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    iterated.push_back({it.getIndexKey(), 1u << (tree.getTreeDepth() - it.getDepth()),
                        tree.isNodeOccupied(*it) ? VoxelState::kOccupied : VoxelState::kEmpty});
  ASSERT_EQ(visited.size(), iterated.size());
  EXPECT_TRUE(visited == iterated);
  // The parallel walk visits the same leaves, each once (sorted, since its order is free).
  std::mutex mutex;
  std::vector<std::tuple<std::uint64_t, unsigned, int>> parallel, sequential;
  map.ForEachKnownLeafInParallel([&](const VoxelKey& base, unsigned size, VoxelState state) {
    const std::lock_guard lock(mutex);
    parallel.emplace_back(PackKey(base), size, int(state));
  });
  for (const Leaf& leaf : visited) sequential.emplace_back(PackKey(leaf.base), leaf.size, int(leaf.state));
  std::sort(parallel.begin(), parallel.end());
  std::sort(sequential.begin(), sequential.end());
  EXPECT_TRUE(parallel == sequential);
  std::size_t pruned = 0, voxels = 0, expanded = 0;
  for (const Leaf& leaf : visited) {
    pruned += leaf.size >= 8;
    voxels += std::size_t(leaf.size) * leaf.size * leaf.size;
  }
  EXPECT_GT(pruned, 10u);
  for (VoxelState state : {VoxelState::kEmpty, VoxelState::kOccupied})
    map.ForEachVoxel(state, [&](const VoxelKey&) { ++expanded; });
  EXPECT_EQ(expanded, voxels);
  EXPECT_EQ(expanded, map.NumEmpty() + map.NumOccupied());
}

// Oracle: the carved set equals the union of OctoMap's own ray keys (minus the end voxels), also
// for rays whose ends lie exactly on voxel boundaries, where OctoMap's float traversal can step one
// key past the key box of the ends (this once wrote outside the bitmap of free keys).
TEST(VoxelMapTest, CarvedVoxelsMatchOctomapRayKeysOnVoxelBoundaries) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> grid(-40, 40);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 3000; ++i) points.emplace_back(0.05 * grid(rng), 0.05 * grid(rng), 0.05 * grid(rng));
  const std::vector<Eigen::Vector3d> origins = {{0.0, 0.0, 0.0}, {0.3, -0.25, 0.1}};
  const std::vector<Eigen::Matrix3d> covariances(points.size(), kSmall);
  VoxelMap map;
  map.Integrate(points, covariances, origins);
  octomap::OcTree oracle(0.05);
  std::set<std::uint64_t> ends, carved;
  auto pack = [](const octomap::OcTreeKey& k) { return (std::uint64_t(k[2]) << 32) | (std::uint64_t(k[1]) << 16) | k[0]; };
  // The end voxels are the map's own keys of the points (computed in double; OctoMap's float
  // rounding can put a point on a boundary into the neighbouring voxel).
  for (const Eigen::Vector3d& p : points) ends.insert(pack(*map.KeyOf(p)));
  octomap::KeyRay ray;
  for (const Eigen::Vector3d& p : points)
    for (const Eigen::Vector3d& o : origins) {
      if (!oracle.computeRayKeys(octomap::point3d(o.x(), o.y(), o.z()), octomap::point3d(p.x(), p.y(), p.z()), ray)) continue;
      for (const octomap::OcTreeKey& k : ray)
        if (!ends.count(pack(k))) carved.insert(pack(k));
    }
  std::size_t not_empty = 0;
  for (std::uint64_t packed : carved) {
    const VoxelKey key(std::uint16_t(packed & 0xffff), std::uint16_t((packed >> 16) & 0xffff), std::uint16_t(packed >> 32));
    if (map.StateOf(key) != VoxelState::kEmpty) ++not_empty;
  }
  EXPECT_EQ(not_empty, 0u);
  EXPECT_EQ(map.NumEmpty(), carved.size());
  EXPECT_EQ(map.NumOccupied(), ends.size());
}

// The key arithmetic without a tree is OctoMap's own, coordinate for coordinate: random points,
// points on voxel faces and the ends of the addressable range, at two resolutions.
TEST(VoxelKeyTest, KeyAtResolutionAndCentreAreOctoMapsArithmetic) {
  std::mt19937_64 rng(5);
  for (double resolution : {0.05, 0.1}) {
    const octomap::OcTree tree(resolution);
    std::uniform_real_distribution<double> u(-20, 20);
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 20000; ++i) points.emplace_back(u(rng), u(rng), u(rng));
    for (int i = -40; i <= 40; ++i) points.emplace_back(i * resolution, -i * resolution, 0.5 * i * resolution);
    const double edge = 32768 * resolution;
    points.emplace_back(edge - 1e-9, -edge, 0);
    points.emplace_back(edge + resolution, 0, 0);  // outside
    points.emplace_back(std::nan(""), 0, 0);
    for (const Eigen::Vector3d& p : points) {
      octomap::OcTreeKey expected;
      const bool inside = p.allFinite() && tree.coordToKeyChecked(p.x(), p.y(), p.z(), expected);
      const std::optional<VoxelKey> key = KeyAtResolution(resolution, p);
      ASSERT_EQ(key.has_value(), inside) << p.transpose();
      if (!inside) continue;
      ASSERT_EQ(*key, expected) << p.transpose();
      const Eigen::Vector3d centre = CentreAtResolution(resolution, *key);
      for (int a = 0; a < 3; ++a) ASSERT_EQ(centre(a), tree.keyToCoord((*key)[a])) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace scenic
