// The CGAL-backed voxel index against a brute-force scan, through many incremental updates
// (additions into the small tree, in-place removals, merges into the large tree).
#include "geometry/voxel_index.h"

#include <algorithm>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "geometry/voxel_map.h"

namespace scenic {
namespace {

TEST(VoxelIndexTest, NearestAndRadiusMatchBruteForceThroughIncrementalUpdates) {
  VoxelIndex index;
  std::map<std::uint64_t, Eigen::Vector3d> truth;
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> coordinate(0, 99);
  std::uniform_real_distribution<double> query(-0.5, 5.5);
  auto centre = [](std::uint64_t key) {
    const VoxelKey k = UnpackKey(key);
    return Eigen::Vector3d(0.05 * k[0] + 0.025, 0.05 * k[1] + 0.025, 0.05 * k[2] + 0.025);
  };
  for (int round = 0; round < 12; ++round) {
    std::vector<VoxelIndex::Entry> added;
    std::vector<std::uint64_t> removed;
    // Remove about a fifth of what is there, add a varying batch (some rounds trigger merges).
    for (const auto& [key, c] : truth)
      if (rng() % 5 == 0) removed.push_back(key);
    for (std::uint64_t key : removed) truth.erase(key);
    const int additions = round % 4 == 0 ? 6000 : 300;
    for (int i = 0; i < additions; ++i) {
      const std::uint64_t key = PackKey(VoxelKey(std::uint16_t(coordinate(rng)), std::uint16_t(coordinate(rng)),
                                                 std::uint16_t(coordinate(rng))));
      if (truth.count(key) || std::find(removed.begin(), removed.end(), key) != removed.end()) continue;
      if (std::any_of(added.begin(), added.end(), [&](const auto& e) { return e.key == key; })) continue;
      added.push_back({centre(key), key});
    }
    for (const auto& e : added) truth[e.key] = e.centre;
    index.Update(added, removed);
    ASSERT_EQ(index.size(), truth.size());

    for (int q = 0; q < 200; ++q) {
      const Eigen::Vector3d p(query(rng), query(rng), query(rng));
      double best = INFINITY;
      for (const auto& [key, c] : truth) best = std::min(best, (c - p).norm());
      const auto nearest = index.FindNearest(p);
      ASSERT_TRUE(nearest.has_value());
      EXPECT_NEAR(nearest->distance, best, 1e-12);
      EXPECT_NEAR((nearest->entry.centre - p).norm(), best, 1e-12);
      EXPECT_TRUE(truth.count(nearest->entry.key));

      const double radius = 0.3;
      std::vector<std::uint64_t> expected;
      for (const auto& [key, c] : truth)
        if ((c - p).norm() <= radius) expected.push_back(key);
      std::vector<std::uint64_t> found;
      for (const auto& e : index.FindWithinRadius(p, radius)) found.push_back(e.key);
      std::sort(found.begin(), found.end());
      EXPECT_EQ(found, expected);
      EXPECT_EQ(index.AnyWithinRadius(p, radius), !expected.empty());
    }
  }
  EXPECT_GE(index.rebuild_count(), 1u);
}

TEST(VoxelIndexTest, EmptyIndexAndContractViolations) {
  VoxelIndex index;
  EXPECT_FALSE(index.FindNearest({0, 0, 0}).has_value());
  EXPECT_TRUE(index.FindWithinRadius({0, 0, 0}, 1.0).empty());
  index.Update({{{0, 0, 0}, 1}}, {});
  EXPECT_THROW(index.Update({{{0, 0, 0}, 1}}, {}), std::logic_error);
  EXPECT_THROW(index.Update({}, {2}), std::logic_error);
  EXPECT_THROW(index.Update({{{0, 0, 0}, 5}, {{1, 0, 0}, 5}}, {}), std::logic_error);  // added twice
  EXPECT_THROW(index.Update({}, {1, 1}), std::logic_error);                             // removed twice
  EXPECT_EQ(index.size(), 1u);
  EXPECT_TRUE(index.Contains(1));
  EXPECT_FALSE(index.Contains(5));
  index.Update({{{1, 0, 0}, 1}}, {1});  // removed and added again in one update: moved
  EXPECT_EQ(index.size(), 1u);
  EXPECT_NEAR(index.FindNearest({1, 0, 0})->distance, 0.0, 1e-12);
}

}  // namespace
}  // namespace scenic
