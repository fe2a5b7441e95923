#include "raycast/map_depth.h"

#include <cmath>

#include <gtest/gtest.h>

#include "raycast/embree_device.h"

namespace scenic {
namespace {

constexpr double kResolution = 0.05;

// A wall of occupied voxels filling x in [3, 3.05) for y, z in [-4, 4] (where `half`, only y > 0),
// the space in front of it empty.
VoxelMap Wall(bool half, bool observed) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> wall, empty;
  for (int j = -80; j < 80; ++j)
    for (int k = -80; k < 80; ++k) {
      if (half && j < 0) continue;
      wall.push_back(kResolution * Eigen::Vector3d(60.5, j + 0.5, k + 0.5));
      for (int i = 0; i < 60; ++i) empty.push_back(kResolution * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
    }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  if (observed) map.SetVoxelStates(wall, VoxelState::kOccupied);
  return map;
}

const Pose kLookingAtTheWall = Pose::FromPositionYawPitch({0.01, 0.01, 0.01}, 0.0);

// By hand: every ray of a camera facing a wall 3 m away meets the wall's near face at depth 3 (the
// optical axis is the wall's normal); the far end adds the voxel's diagonal.
TEST(KnownDepthRangeTest, AWallFillingTheViewIsAtItsDepth) {
  const EmbreeDevice device;
  const VoxelMap map = Wall(false, true);
  const MapScene scene(device, map);
  const auto range = KnownDepthRange(scene, kLookingAtTheWall, PinholeCamera{});
  ASSERT_TRUE(range);
  EXPECT_NEAR(range->min, 3.0 - 0.01, 1e-4);
  EXPECT_NEAR(range->max, 3.0 - 0.01 + std::sqrt(3.0) * kResolution, 1e-4);
}

// Half the view on nothing, or the wall not yet observed (its boxes are the frontier of the empty
// space): the depths there are unknown, so no range.
TEST(KnownDepthRangeTest, UnknownDepthsInViewGiveNoRange) {
  const EmbreeDevice device;
  const VoxelMap half = Wall(true, true), unobserved = Wall(false, false);
  const MapScene half_scene(device, half), unobserved_scene(device, unobserved);
  EXPECT_FALSE(KnownDepthRange(half_scene, kLookingAtTheWall, PinholeCamera{}));
  EXPECT_FALSE(KnownDepthRange(unobserved_scene, kLookingAtTheWall, PinholeCamera{}));
  KnownDepthOptions lenient;
  lenient.min_known_share = 0.4;  // half the rays do meet the wall
  EXPECT_TRUE(KnownDepthRange(half_scene, kLookingAtTheWall, PinholeCamera{}, lenient));
}

TEST(KnownDepthRangeTest, BadInputThrows) {
  const EmbreeDevice device;
  const VoxelMap map = Wall(false, true);
  const MapScene scene(device, map);
  Pose nan = kLookingAtTheWall;
  nan.position.x() = NAN;
  EXPECT_THROW(KnownDepthRange(scene, nan, PinholeCamera{}), std::invalid_argument);
  KnownDepthOptions bad;
  bad.min_known_share = 0;
  EXPECT_THROW(KnownDepthRange(scene, kLookingAtTheWall, PinholeCamera{}, bad), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
