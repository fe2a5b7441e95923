#include "raycast/map_covisibility.h"

#include <cmath>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kResolution = 0.05;

// A wall of occupied voxels `thickness` voxels thick from x = 3 m, for y, z in [-4, 4] m, the
// space in front of it empty.
VoxelMap Wall(int thickness) {
  VoxelMap map;
  std::vector<Eigen::Vector3d> wall, empty;
  for (int j = -80; j < 80; ++j)
    for (int k = -80; k < 80; ++k) {
      for (int t = 0; t < thickness; ++t) wall.push_back(kResolution * Eigen::Vector3d(60.5 + t, j + 0.5, k + 0.5));
      for (int i = 0; i < 60; i += 4) empty.push_back(kResolution * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
    }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(wall, VoxelState::kOccupied);
  return map;
}

const Pose kFacingTheWall = Pose::FromPositionYawPitch({0.01, 0.01, 0.01}, 0.0);

// By hand: the same camera twice sees everything it sees (every ray meets the wall, which fills
// the view); a partner looking away sees none of it; a camera looking away from the wall meets no
// occupied voxel with any ray.
TEST(MapCovisibleShareTest, SamePoseAllFacingAwayNothing) {
  const VoxelMap map = Wall(1);
  const PinholeCamera camera;
  EXPECT_DOUBLE_EQ(MapCovisibleShare(map, kFacingTheWall, kFacingTheWall, camera), 1.0);
  const Pose away = Pose::FromPositionYawPitch({0.01, 0.01, 0.01}, M_PI);
  EXPECT_DOUBLE_EQ(MapCovisibleShare(map, kFacingTheWall, away, camera), 0.0);
  EXPECT_DOUBLE_EQ(MapCovisibleShare(map, away, kFacingTheWall, camera), 0.0);
  EXPECT_DOUBLE_EQ(MapCovisibleShare(VoxelMap(), kFacingTheWall, kFacingTheWall, camera), 0.0);
}

// A partner 1 m to the side, facing the wall as well: 3 m away the left view spans
// 2 * 3 * 320 / 554.26 = 3.46 m across, the right one the same span shifted by 1 m, so the left
// rays whose wall point lies in the shared 2.46 m see 2.46 / 3.46 of the columns: 11 or 12 of 16
// (which, at the boundary column, depends on the voxel its ray meets), on either side.
TEST(MapCovisibleShareTest, SideBySidePairSharesTheOverlapOfItsViews) {
  const VoxelMap map = Wall(1);
  const PinholeCamera camera;
  const Pose left_side = Pose::FromPositionYawPitch({0.01, 1.01, 0.01}, 0.0);
  const Pose right_side = Pose::FromPositionYawPitch({0.01, -0.99, 0.01}, 0.0);
  const double a = MapCovisibleShare(map, kFacingTheWall, left_side, camera);
  const double b = MapCovisibleShare(map, kFacingTheWall, right_side, camera);
  for (double share : {a, b}) {
    EXPECT_GE(share, 11.0 / 16 - 1e-12);
    EXPECT_LE(share, 12.0 / 16 + 1e-12);
  }
}

// The partner behind a wall half a metre thick, facing its back: it looks at the wall's points
// through the wall, and sees none of them (its rays stop at the back face, 10 voxels away). Behind
// a wall one voxel thick its rays do reach the very voxels the left camera sees, from their other
// side: still nothing shared.
TEST(MapCovisibleShareTest, APartnerBehindTheWallSeesNothingOfItsFront) {
  const Pose behind = Pose::FromPositionYawPitch({5.01, 0.01, 0.01}, M_PI);
  EXPECT_DOUBLE_EQ(MapCovisibleShare(Wall(10), kFacingTheWall, behind, PinholeCamera{}), 0.0);
  EXPECT_DOUBLE_EQ(MapCovisibleShare(Wall(1), kFacingTheWall, behind, PinholeCamera{}), 0.0);
}

TEST(MapCovisibleShareTest, BadInputThrows) {
  const VoxelMap map = Wall(1);
  Pose bad = kFacingTheWall;
  bad.position.x() = NAN;
  EXPECT_THROW(MapCovisibleShare(map, bad, kFacingTheWall, PinholeCamera{}), std::invalid_argument);
  MapCovisibilityOptions options;
  options.rays_x = 0;
  EXPECT_THROW(MapCovisibleShare(map, kFacingTheWall, kFacingTheWall, PinholeCamera{}, options), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
