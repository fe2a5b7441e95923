// The information gains on hand-computed cases: per-ray functions, and views in a corridor whose
// content is known voxel by voxel.
#include "raycast/exploration_gain.h"

#include <cmath>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

TEST(ExplorationGainTest, PerRayGainsHandComputed) {
  EXPECT_DOUBLE_EQ(OccupancyEntropy(0.5), 1.0);
  EXPECT_NEAR(OccupancyEntropy(0.25), 0.8112781244591328, 1e-12);
  EXPECT_EQ(OccupancyEntropy(0.0), 0.0);
  EXPECT_EQ(OccupancyEntropy(1.0), 0.0);
  EXPECT_DOUBLE_EQ(UnobservedRayGain(10, 1.0, 0.05), 0.5);   // 10 of the 20 voxels a 1 m ray crosses
  EXPECT_DOUBLE_EQ(UnobservedRayGain(50, 1.0, 0.05), 1.0);   // clamped
  EXPECT_DOUBLE_EQ(AverageEntropyRayGain({0.5, 0.25}), (1.0 + 0.8112781244591328) / 2);
  EXPECT_EQ(AverageEntropyRayGain({}), 0.0);
  EXPECT_EQ(RearSideRayGain(true, true), 1.0);
  EXPECT_EQ(RearSideRayGain(true, false), 0.0);
  EXPECT_EQ(RearSideRayGain(false, true), 0.0);
  EXPECT_EQ(ParseViewGain("rear-side"), ViewGain::kRearSide);
  EXPECT_FALSE(ParseViewGain("volume").has_value());
}

// A corridor along +x: empty voxels 0..9, unobserved 10..19, occupied 20, then unobserved (or
// empty at 21 with `known_behind`).
VoxelMap Corridor(bool known_behind) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied{Cell(20, 0, 0)};
  for (int i = 0; i < 10; ++i) empty.push_back(Cell(i, 0, 0));
  if (known_behind) empty.push_back(Cell(21, 0, 0));
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  return map;
}

ExplorationGainOptions Options(ViewGain gain) {
  ExplorationGainOptions o;
  o.gain = gain;
  o.rays.range = 5.0;
  o.rays.rays_x = o.rays.rays_y = 1;  // one ray, along the optical axis
  return o;
}

TEST(ExplorationGainTest, OneRayDownACorridor) {
  PinholeCamera camera;
  camera.width = camera.height = 1;
  camera.cx = camera.cy = 0;
  camera.fx = camera.fy = 1;
  const Pose pose = Pose::FromPositionYawPitch(Cell(0, 0, 0), 0.0);  // looking down +x
  const VoxelMap map = Corridor(false);
  EXPECT_NEAR(ExplorationGainCost(map, camera, Options(ViewGain::kUnobserved)).Gain(pose), 10.0 / 100.0, 1e-12);
  // 10 empty voxels at the lower clamp (OctoMap: p = 0.1192) and 10 unobserved (1 bit) before the wall.
  const double h_empty = OccupancyEntropy(map.octree().getClampingThresMin());  // empty at the lower clamp
  EXPECT_NEAR(ExplorationGainCost(map, camera, Options(ViewGain::kEntropy)).Gain(pose), (10 * h_empty + 10) / 20, 1e-6);
  EXPECT_EQ(ExplorationGainCost(map, camera, Options(ViewGain::kRearSide)).Gain(pose), 1.0);
  EXPECT_EQ(ExplorationGainCost(Corridor(true), camera, Options(ViewGain::kRearSide)).Gain(pose), 0.0);
  // The cost is 1 - the gain, per pose; a bad pose is refused before any work.
  const ExplorationGainCost unobserved(map, camera, Options(ViewGain::kUnobserved));
  EXPECT_NEAR(unobserved.Evaluate(std::vector<Pose>{pose})[0], 0.9, 1e-12);
  Pose bad = pose;
  bad.position.x() = std::nan("");
  EXPECT_THROW(unobserved.Evaluate(std::vector<Pose>{pose, bad}), std::invalid_argument);
  EXPECT_THROW(ExplorationGainCost(map, camera, Options(ViewGain::kPaper)), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
