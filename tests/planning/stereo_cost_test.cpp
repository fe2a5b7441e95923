#include "planning/stereo_cost.h"

#include <cmath>

#include <gtest/gtest.h>

namespace scenic {
namespace {

// A pose at `position` whose optical axis points at `target` (roll 0).
Pose LookAt(const Eigen::Vector3d& position, const Eigen::Vector3d& target) {
  const Eigen::Vector3d d = (target - position).normalized();
  return Pose::FromPositionYawPitch(position, std::atan2(d.y(), d.x()), std::asin(d.z()));
}

// The ideal pair of eq. 5 with alpha = 3 and d_B = 1: cameras at x = +-0.5, I on the y axis at
// distance 3 from both (y = sqrt(9 - 0.25)), both looking at I.
struct IdealPair {
  Eigen::Vector3d i{0, std::sqrt(9.0 - 0.25), 1};
  Pose left = LookAt({-0.5, 0, 1}, i);
  Pose right = LookAt({0.5, 0, 1}, i);
};

TEST(StereoCostTest, IdealPairHasZeroBaselineVergenceAndIntersectionCosts) {
  const IdealPair pair;
  const auto i = PrincipalRayIntersection(pair.left, pair.right);
  ASSERT_TRUE(i.has_value());
  EXPECT_TRUE(i->isApprox(pair.i, 1e-9));
  EXPECT_NEAR(BaselineCost(3.0, 3.0, 1.0, 3.0), 0.0, 1e-15);
  // The vergence of the ideal triangle is beta = acos(1 - 1/18) (2 asin(1/6) by hand).
  EXPECT_NEAR(IdealVergence(3.0), 2 * std::asin(1.0 / 6.0), 1e-12);
  EXPECT_NEAR(VergenceCost(pair.left.position, pair.right.position, pair.i, 3.0), 0.0, 1e-9);
  VoxelMap map;
  const Eigen::Vector3d g[1] = {pair.i};
  map.SetVoxelStates(g, VoxelState::kOccupied);  // geometry right at I (to within half a voxel)
  const StereoCostTerms terms = StereoPairCost(pair.left, pair.right, map);
  EXPECT_FALSE(terms.degenerate);
  EXPECT_NEAR(terms.baseline, 0.0, 1e-9);
  EXPECT_NEAR(terms.vergence, 0.0, 1e-9);
  EXPECT_NEAR(terms.intersection_angles, 0.0, 1e-9);
  EXPECT_TRUE(terms.has_geometry);
  // G is the centre of I's voxel: C_G is the two small angles to it, at most 2 asin(h / 3) with h
  // the voxel's half-diagonal.
  const Eigen::Vector3d centre = map.CentreOf(*map.KeyOf(pair.i));
  EXPECT_NEAR(terms.geometry,
              GeometryCost(pair.i - pair.left.position, centre - pair.left.position, pair.i - pair.right.position,
                           centre - pair.right.position),
              1e-9);
  EXPECT_LT(terms.geometry, 2 * std::asin(0.05 * std::sqrt(3.0) / 2 / 3.0));
  EXPECT_NEAR(terms.total, terms.baseline + terms.vergence + terms.intersection_angles + terms.geometry, 1e-12);
}

TEST(StereoCostTest, BaselineCostEq6HandComputed) {
  // d_LI = 2, d_RI = 4, d_B = 1, alpha = 3: |2-3|/3 + |4-3|/3 + |2-4|/1 = 8/3.
  EXPECT_NEAR(BaselineCost(2.0, 4.0, 1.0, 3.0), 8.0 / 3.0, 1e-15);
  // Too wide a baseline for the distance: d_LI = d_RI = 3, d_B = 2: 2 |3-6|/6 = 1.
  EXPECT_NEAR(BaselineCost(3.0, 3.0, 2.0, 3.0), 1.0, 1e-15);
}

TEST(StereoCostTest, VergenceCostIsNormalisedDeviationFromBeta) {
  // Cameras at (+-1, 0, 0), I at (0, 1, 0): the angle at I is 90 degrees.
  const double beta = IdealVergence(3.0);
  EXPECT_NEAR(VergenceCost({-1, 0, 0}, {1, 0, 0}, {0, 1, 0}, 3.0), std::abs(M_PI / 2 - beta) / beta, 1e-12);
}

TEST(StereoCostTest, IntersectionCostEq7AndGeometryCostEq8HandComputed) {
  // Principal ray along x, the ray to I along (1, 1, 0): 45 degrees; the right one meets I: 0.
  EXPECT_NEAR(IntersectionCost({1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 2, 0}), M_PI / 4, 1e-12);
  // The absolute value makes the sense irrelevant.
  EXPECT_NEAR(IntersectionCost({1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -3, 0}), 0.0, 1e-12);
  // Rays to I and to G at 30 and 60 degrees.
  EXPECT_NEAR(GeometryCost({1, 0, 0}, {std::cos(M_PI / 6), std::sin(M_PI / 6), 0}, {1, 0, 0},
                           {std::cos(M_PI / 3), 0, std::sin(M_PI / 3)}),
              M_PI / 6 + M_PI / 3, 1e-12);
}

TEST(StereoCostTest, SkewRaysGiveAPositiveIntersectionCost) {
  // Left looks along +y from the origin, right along +y tilted up from (1, 0, 0): skew rays.
  const Pose left = Pose::FromPositionYawPitch({0, 0, 0}, M_PI / 2, 0.0);
  const Pose right = Pose::FromPositionYawPitch({1, 0, 0}, M_PI / 2 + 0.3, 0.1);
  VoxelMap map;
  const StereoCostTerms terms = StereoPairCost(left, right, map);
  ASSERT_FALSE(terms.degenerate);
  EXPECT_GT(terms.intersection_angles, 0.0);
  EXPECT_FALSE(terms.has_geometry);  // empty map: C_G = 0 by definition
  EXPECT_EQ(terms.geometry, 0.0);
}

TEST(StereoCostTest, ParallelDivergingAndZeroBaselineAreFiniteAndLarge) {
  VoxelMap map;
  const StereoCostOptions options;
  const Pose a = Pose::FromPositionYawPitch({0, 0, 0}, 0.0), parallel = Pose::FromPositionYawPitch({0, 1, 0}, 0.0);
  EXPECT_FALSE(PrincipalRayIntersection(a, parallel).has_value());
  StereoCostTerms terms = StereoPairCost(a, parallel, map);
  EXPECT_TRUE(terms.degenerate);
  EXPECT_EQ(terms.total, options.degenerate_cost);
  EXPECT_TRUE(std::isfinite(terms.total));
  // Diverging: left looks along -y from y = 0, right along +y from y = 1.
  const Pose away_left = Pose::FromPositionYawPitch({0, 0, 0}, -M_PI / 2 - 0.1), away_right = Pose::FromPositionYawPitch({0.2, 1, 0}, M_PI / 2);
  EXPECT_TRUE(StereoPairCost(away_left, away_right, map).degenerate);
  EXPECT_TRUE(StereoPairCost(a, a, map).degenerate);  // zero baseline
  // A good pair costs less than the degenerate value.
  const IdealPair ideal;
  EXPECT_LT(StereoPairCost(ideal.left, ideal.right, map).total, options.degenerate_cost);
  StereoCostOptions bad;
  bad.alpha = 0.2;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
