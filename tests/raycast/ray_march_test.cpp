// The unobserved-space ray march and the exploration gain on hand-built maps where the answer is
// known, and the march against OctoMap (castRay with ignoreUnknownCells, then computeRayKeys).
#include "raycast/ray_march.h"

#include <random>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

// A corridor along +x at j = k = 0: empty voxels 0..9, unobserved 10..19, occupied 20, unobserved
// beyond (a point behind the wall).
VoxelMap Corridor() {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied{Cell(20, 0, 0)};
  for (int i = 0; i < 10; ++i) empty.push_back(Cell(i, 0, 0));
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  return map;
}

TEST(RayMarchTest, CountsUnobservedVoxelsUpToTheFirstOccupiedOne) {
  const VoxelMap map = Corridor();
  const DenseStateGrid grid(map);
  const RayMarch through = MarchRay(grid, Cell(0, 0, 0), {1, 0, 0}, 5.0);
  EXPECT_TRUE(through.hit_occupied);
  EXPECT_EQ(through.unobserved, 10u);  // 10..19; the wall and what lies behind it are not counted
  EXPECT_EQ(through.voxels, 21u);
  // A range that ends inside the unobserved part: voxels 10..14 (entered within 0.725 m).
  const RayMarch short_ray = MarchRay(grid, Cell(0, 0, 0), {1, 0, 0}, 0.7);
  EXPECT_FALSE(short_ray.hit_occupied);
  EXPECT_EQ(short_ray.unobserved, 5u);
  // Backwards: everything at i < 0 is unobserved (outside the known bounds as well).
  EXPECT_EQ(MarchRay(grid, Cell(0, 0, 0), {-1, 0, 0}, 0.5).unobserved, 10u);
  // Direction length does not matter.
  EXPECT_EQ(MarchRay(grid, Cell(0, 0, 0), {7, 0, 0}, 5.0).unobserved, 10u);
}

TEST(RayMarchTest, GainIsZeroBehindAWallAndCountsDistinctVoxels) {
  // A camera looking down +x from the middle of a fully known empty box: no gain; the same with
  // the far half unobserved: the gain is the unobserved volume its rays reach; with an occupied
  // wall in front of the camera: no gain again.
  VoxelMap map;
  std::vector<Eigen::Vector3d> near, far, wall;
  for (int i = 0; i < 40; ++i)
    for (int j = -20; j < 20; ++j)
      for (int k = -20; k < 20; ++k) (i < 20 ? near : far).push_back(Cell(i, j, k));
  for (int j = -20; j < 20; ++j)
    for (int k = -20; k < 20; ++k) wall.push_back(Cell(5, j, k));
  PinholeCamera camera;
  camera.far = 4;
  GainRays options;
  options.range = 1.5;
  const Pose pose = Pose::FromPositionYawPitch(Cell(1, 0, 0), 0.0);
  map.SetVoxelStates(near, VoxelState::kEmpty);
  map.SetVoxelStates(far, VoxelState::kEmpty);
  EXPECT_EQ(UnobservedGain(DenseStateGrid(map), pose, camera, options), 0.0);
  map.SetVoxelStates(far, VoxelState::kUnobserved);
  const double gain = UnobservedGain(DenseStateGrid(map), pose, camera, options);
  EXPECT_GT(gain, 0.0);
  // Distinct voxels: no more than the unobserved voxels in range, no fewer than one ray's worth.
  const double voxel = kRes * kRes * kRes;
  EXPECT_LE(gain, double(far.size()) * voxel);
  EXPECT_GE(gain, 10 * voxel);
  map.SetVoxelStates(wall, VoxelState::kOccupied);
  EXPECT_EQ(UnobservedGain(DenseStateGrid(map), pose, camera, options), 0.0);
  // Looking away from the unobserved half (and outside the known bounds: unobserved too).
  EXPECT_GT(UnobservedGain(DenseStateGrid(map), Pose::FromPositionYawPitch(Cell(1, 0, 0), M_PI), camera, options), 0.0);
}

TEST(RayMarchTest, EqualsOctoMapsCastRayAndRayKeys) {
  // A room with random furniture and an unobserved corner, random rays from inside.
  VoxelMap map;
  std::mt19937_64 rng(9);
  std::vector<Eigen::Vector3d> empty, occupied;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 50; ++j)
      for (int k = 0; k < 30; ++k) {
        const bool wall = i == 0 || j == 0 || k == 0 || i == 59 || j == 49 || k == 29;
        const bool unknown = i > 40 && j > 30 && k > 10;
        if (wall) occupied.push_back(Cell(i, j, k));
        else if (!unknown) empty.push_back(Cell(i, j, k));
      }
  std::uniform_int_distribution<int> ci(3, 56), cj(3, 46), ck(3, 26);
  for (int b = 0; b < 25; ++b) occupied.push_back(Cell(ci(rng), cj(rng), ck(rng)));
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  const DenseStateGrid grid(map);
  std::uniform_real_distribution<double> px(0.3, 2.7), py(0.3, 2.2), pz(0.3, 1.2), u(-1, 1), range(0.5, 3.0);
  int same_count = 0, same_hit = 0, total = 0, hits = 0;
  for (int n = 0; n < 4000; ++n) {
    const Eigen::Vector3d origin(px(rng), py(rng), pz(rng));
    const Eigen::Vector3d direction(u(rng), u(rng), u(rng));
    if (direction.norm() < 0.1) continue;
    const double r = range(rng);
    const RayMarch ours = MarchRay(grid, origin, direction, r);
    const RayMarch reference = ReferenceMarchRay(map, origin, direction, r);
    ++total;
    hits += reference.hit_occupied;
    same_count += ours.unobserved == reference.unobserved;
    if (ours.hit_occupied == reference.hit_occupied) {
      ++same_hit;
    } else {
      // Only at the end of the range: the last voxel, entered within a voxel of it, is counted
      // by one and not the other (OctoMap measures its range in float from the voxel centre).
      EXPECT_NEAR(double(ours.voxels), double(reference.voxels), 1.0) << origin.transpose() << " / " << direction.transpose();
    }
  }
  EXPECT_GT(hits, total / 2);
  EXPECT_GE(same_count, int(0.999 * total)) << same_count << " of " << total << " unobserved counts equal";
  EXPECT_GE(same_hit, int(0.98 * total)) << same_hit << " of " << total << " hit flags equal";
}

}  // namespace
}  // namespace scenic
