#include "geometry/types.h"
#include "geometry/ray_geometry.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

namespace scenic {
namespace {

TEST(PoseTest, YawZeroLooksAlongWorldXWithImageDownBeingWorldDown) {
  const Pose pose = Pose::FromPositionYawPitch({1, 2, 3}, 0.0);
  EXPECT_TRUE(pose.OpticalAxis().isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
  // Camera +X (image right) is world -Y when looking along +X with Z up; +Y (image down) is -Z.
  EXPECT_TRUE((pose.rotation * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d(0, -1, 0), 1e-12));
  EXPECT_TRUE((pose.rotation * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d(0, 0, -1), 1e-12));
  EXPECT_TRUE(pose.CameraToWorld(Eigen::Vector3d(0, 0, 2)).isApprox(Eigen::Vector3d(3, 2, 3), 1e-12));
}

TEST(PoseTest, YawPitchRoundTrip) {
  for (double yaw : {-3.0, -1.0, 0.0, 0.5, 2.0, 3.1}) {
    for (double pitch : {-1.2, -0.3, 0.0, 0.7, 1.4}) {
      const Pose pose = Pose::FromPositionYawPitch({0, 0, 0}, yaw, pitch);
      EXPECT_NEAR(pose.Yaw(), yaw, 1e-9);
      EXPECT_NEAR(pose.Pitch(), pitch, 1e-9);
      const Eigen::Vector3d expected(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                     std::sin(pitch));
      EXPECT_TRUE(pose.OpticalAxis().isApprox(expected, 1e-12));
      // Roll 0: image right stays horizontal.
      EXPECT_NEAR((pose.rotation * Eigen::Vector3d::UnitX()).z(), 0.0, 1e-12);
    }
  }
}

TEST(PoseTest, QuaternionRoundTripAndWorldCameraInverse) {
  const Pose a = Pose::FromPositionYawPitch({1, -2, 0.5}, 0.8, -0.2);
  const Eigen::Vector4d q = a.QuaternionWxyz();
  const Pose b = Pose::FromPositionQuaternion(a.position, q(0), q(1), q(2), q(3));
  EXPECT_TRUE(b.rotation.isApprox(a.rotation, 1e-12));
  const Eigen::Vector3d x(0.3, -0.1, 2.0);
  EXPECT_TRUE(b.WorldToCamera(b.CameraToWorld(x)).isApprox(x, 1e-12));
  EXPECT_TRUE((b.WorldFromCamera() * x).isApprox(b.CameraToWorld(x), 1e-12));
}

TEST(PoseTest, RejectsNonUnitAndNonFiniteInput) {
  EXPECT_THROW(Pose::FromPositionQuaternion({0, 0, 0}, 1.0 + 1e-5, 0, 0, 0), std::invalid_argument);
  EXPECT_NO_THROW(Pose::FromPositionQuaternion({0, 0, 0}, 1.0 + 1e-7, 0, 0, 0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Pose::FromPositionQuaternion({nan, 0, 0}, 1, 0, 0, 0), std::invalid_argument);
  EXPECT_THROW(Pose::FromPositionYawPitch({0, 0, 0}, nan), std::invalid_argument);
}

TEST(PinholeCameraTest, CheckNamesTheField) {
  PinholeCamera camera;
  EXPECT_NO_THROW(camera.Check());
  EXPECT_NEAR(camera.HorizontalFov(), M_PI / 3, 1e-3);
  camera.fx = -1;
  try {
    camera.Check();
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos);
  }
  camera = PinholeCamera{};
  camera.far = camera.near;
  EXPECT_THROW(camera.Check(), std::invalid_argument);
}

TEST(PinholeCameraTest, ProjectInvertsPixelToRay) {
  const PinholeCamera camera;
  const Eigen::Vector3d ray = camera.PixelToRay(100.0, 400.0);
  const Eigen::Vector2d pixel = camera.Project(3.0 * ray);
  EXPECT_NEAR(pixel.x(), 100.0, 1e-9);
  EXPECT_NEAR(pixel.y(), 400.0, 1e-9);
}

// Hand-computed: x axis and the line through (1, -1, 0) along y meet at (1, 0, 0); skew lines
// (0,0,0) + s (1,0,0) and (1,5,2) + t (0,-1,0) are closest at (1,0,0) and (1,0,2).
TEST(RayGeometryTest, ClosestPointsOfLinesHandComputed) {
  const auto meet = ClosestPointsOfLines({0, 0, 0}, {2, 0, 0}, {1, -1, 0}, {0, 3, 0});
  ASSERT_TRUE(meet.has_value());
  EXPECT_NEAR(meet->s, 0.5, 1e-12);
  EXPECT_NEAR(meet->t, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR((meet->Midpoint() - Eigen::Vector3d(1, 0, 0)).norm(), 0, 1e-12);
  EXPECT_TRUE(meet->InFrontOfBoth());
  const auto skew = ClosestPointsOfLines({0, 0, 0}, {1, 0, 0}, {1, 5, 2}, {0, -1, 0});
  ASSERT_TRUE(skew.has_value());
  EXPECT_NEAR((skew->on_first - Eigen::Vector3d(1, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((skew->on_second - Eigen::Vector3d(1, 0, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((skew->Midpoint() - Eigen::Vector3d(1, 0, 1)).norm(), 0, 1e-12);
  // Behind the first origin: s < 0.
  const auto behind = ClosestPointsOfLines({2, 0, 0}, {1, 0, 0}, {1, -1, 0}, {0, 1, 0});
  ASSERT_TRUE(behind.has_value());
  EXPECT_NEAR(behind->s, -1, 1e-12);
  EXPECT_FALSE(behind->InFrontOfBoth());
}

TEST(RayGeometryTest, ParallelAndZeroDirectionsHaveNoClosestPair) {
  EXPECT_FALSE(ClosestPointsOfLines({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}).has_value());
  EXPECT_FALSE(ClosestPointsOfLines({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-3, 0, 0}).has_value());
  EXPECT_FALSE(ClosestPointsOfLines({0, 0, 0}, {0, 0, 0}, {0, 1, 0}, {1, 0, 0}).has_value());
  // 1e-7 rad apart (sin^2 = 1e-14 < 1e-12): parallel; 1e-5 rad (1e-10): a closest pair exists.
  EXPECT_FALSE(ClosestPointsOfLines({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1e-7, 0}).has_value());
  EXPECT_TRUE(ClosestPointsOfLines({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1e-5, 0}).has_value());
}

// A region must be finite with min < max on every axis; BoxText writes it as --bounds takes it.
TEST(AlignedBoxTest, ProperBoxAndItsText) {
  EXPECT_TRUE(IsProperBox({{0, 0, 0}, {1, 2, 3}}));
  EXPECT_FALSE(IsProperBox({{0, 0, 0}, {1, 0, 3}}));   // flat in y
  EXPECT_FALSE(IsProperBox({{0, 0, 0}, {1, -1, 3}}));  // inverted in y
  EXPECT_FALSE(IsProperBox({{0, 0, std::nan("")}, {1, 2, 3}}));
  EXPECT_FALSE(IsProperBox({{0, 0, 0}, {1, 2, std::numeric_limits<double>::infinity()}}));
  EXPECT_EQ(BoxText({{0, -0.5, 0}, {1, 2, 3.25}}), "0,-0.5,0,1,2,3.25");
}

}  // namespace
}  // namespace scenic
