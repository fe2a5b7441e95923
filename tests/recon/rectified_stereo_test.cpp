#include "recon/rectified_stereo.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "recon/pair_reconstruction.h"
#include "recon/photometric.h"
#include "recon_test_util.h"

namespace scenic {
namespace {

Eigen::Vector2d Apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d x = h * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return x.head<2>() / x.z();
}

// Depth of a world point along the rectified optical axis, from the left centre.
double RectifiedDepth(const StereoRectification& r, const Pose& left, const Eigen::Vector3d& world) {
  return (r.rectified_rotation.transpose() * (world - left.position)).z();
}

Pose Turned(Pose pose, double yaw_degrees, double pitch_degrees, double roll_degrees) {
  const double d = M_PI / 180;
  pose.rotation = pose.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(yaw_degrees * d, Eigen::Vector3d::UnitY())) *
                  Eigen::Quaterniond(Eigen::AngleAxisd(pitch_degrees * d, Eigen::Vector3d::UnitX())) *
                  Eigen::Quaterniond(Eigen::AngleAxisd(roll_degrees * d, Eigen::Vector3d::UnitZ()));
  return pose;
}

// Every point both cameras see lands on one rectified row, at the disparity its depth gives.
void ExpectRowsAligned(const Pose& left, const Pose& right, const PinholeCamera& camera) {
  std::string reason;
  const auto r = RectifyPair(left, right, camera, &reason);
  ASSERT_TRUE(r) << reason;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, camera.width - 1), v(0, camera.height - 1), depth(0.5, 6.0);
  int checked = 0;
  for (int i = 0; i < 2000 && checked < 200; ++i) {
    const Eigen::Vector3d world = left.CameraToWorld(depth(rng) * camera.PixelToRay(u(rng), v(rng)));
    const Eigen::Vector3d in_right = right.WorldToCamera(world);
    if (in_right.z() <= 0) continue;
    const Eigen::Vector2d pr = camera.Project(in_right), pl = camera.Project(left.WorldToCamera(world));
    if (pr.x() < 0 || pr.y() < 0 || pr.x() > camera.width - 1 || pr.y() > camera.height - 1) continue;
    const Eigen::Vector2d a = Apply(r->left_to_rectified, pl), b = Apply(r->right_to_rectified, pr);
    EXPECT_NEAR(a.y(), b.y(), 1e-6);
    EXPECT_NEAR(a.x() - b.x(), r->DisparityAtDepth(RectifiedDepth(*r, left, world)), 1e-6);
    EXPECT_GT(RectifiedDepth(*r, left, world), 0.0);
    ++checked;
  }
  EXPECT_GE(checked, 100);
}

// By hand: a right camera 0.3 m along the left camera's x axis with the same orientation is already
// rectified: the rotation is the cameras', both principal points the camera's, disparity f B / Z.
TEST(RectifyPairTest, ParallelPairIsItsOwnRectification) {
  const PinholeCamera camera;
  const Pose left = LookingDown(0, 0, 2), right = LookingDown(0.3, 0, 2);
  std::string reason;
  const auto r = RectifyPair(left, right, camera, &reason);
  ASSERT_TRUE(r) << reason;
  EXPECT_TRUE(r->rectified_rotation.isApprox(left.rotation.toRotationMatrix(), 1e-12));
  EXPECT_NEAR(r->cx_left, camera.cx, 1e-9);
  EXPECT_NEAR(r->cx_right, camera.cx, 1e-9);
  EXPECT_NEAR(r->cy, camera.cy, 1e-9);
  EXPECT_NEAR(r->DisparityAtDepth(2.0), camera.fx * 0.3 / 2.0, 1e-9);
  EXPECT_NEAR(r->DepthAtDisparity(camera.fx * 0.3 / 2.0), 2.0, 1e-12);
  EXPECT_TRUE(r->left_to_rectified.isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  ExpectRowsAligned(left, right, camera);
}

TEST(RectifyPairTest, VergedRolledAndVerticalPairsAlignRows) {
  const PinholeCamera camera;
  const Pose left = Pose::FromPositionYawPitch({0, 0, 1}, 0.3, -0.1);
  Pose right = Turned(left, -20, 5, 8);
  right.position = left.CameraToWorld({0.6, 0.05, 0.1});
  ExpectRowsAligned(left, right, camera);
  // The right camera to the left of the left one: it is still at +x of the rectified frame.
  Pose mirrored = Turned(left, 15, 0, 0);
  mirrored.position = left.CameraToWorld({-0.5, 0, 0});
  ExpectRowsAligned(left, mirrored, camera);
  // One above the other (stereoRectify would rectify these in columns).
  Pose above = Turned(left, 0, -10, 0);
  above.position = left.CameraToWorld({0, -0.4, 0});
  ExpectRowsAligned(left, above, camera);
}

TEST(RectifyPairTest, ForwardMotionCannotBeRectified) {
  const PinholeCamera camera;
  const Pose left = Pose::FromPositionYawPitch({0, 0, 1}, 0.0);
  const Pose ahead = Pose::FromPositionYawPitch({0.5, 0, 1}, 0.0);
  std::string reason;
  EXPECT_FALSE(RectifyPair(left, ahead, camera, &reason));
  EXPECT_NE(reason.find("baseline"), std::string::npos) << reason;
  reason.clear();
  const Pose ahead_off = Pose::FromPositionYawPitch({0.5, 0.05, 1}, 0.0);
  EXPECT_FALSE(RectifyPair(left, ahead_off, camera, &reason));
  EXPECT_NE(reason.find("epipole"), std::string::npos) << reason;
  EXPECT_FALSE(RectifyPair(left, left, camera, &reason));
  EXPECT_EQ(ChooseMatcher(left, ahead_off, camera).matcher, ReconstructionOptions::Matcher::kDis);
}

TEST(DisparityImageTest, BilinearInsideOneSurfaceNoneAcrossAnEdge) {
  DisparityImage d;
  d.width = 3;
  d.height = 2;
  d.disparity = {10, 11, 20, 10, 11, NAN};
  EXPECT_NEAR(*d.At(0.5, 0.5, 1.0), 10.5, 1e-12);
  EXPECT_FALSE(d.At(1.5, 0.0, 1.0));   // 11 and 20 are two surfaces
  EXPECT_FALSE(d.At(1.5, 0.5, 100));   // a neighbour without disparity
  EXPECT_FALSE(d.At(-0.1, 0.5, 1.0));  // outside
  EXPECT_NEAR(*d.At(0.0, 1.0, 1.0), 10, 1e-12);  // a corner: the four around it still count
  EXPECT_FALSE(d.At(1.0, 1.0, 1.0));
}

TEST(MatchThroughDisparityTest, ParallelPairShiftsAlongTheRow) {
  const PinholeCamera camera;
  std::string reason;
  const auto r = RectifyPair(LookingDown(0, 0, 2), LookingDown(0.3, 0, 2), camera, &reason);
  ASSERT_TRUE(r);
  DisparityImage d;
  d.width = camera.width;
  d.height = camera.height;
  d.disparity.assign(std::size_t(d.width) * std::size_t(d.height), 83.25f);
  const auto q = MatchThroughDisparity(*r, d, {200.0, 100.0}, 1.0);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->right.x(), 200.0 - 83.25, 1e-9);
  EXPECT_NEAR(q->right.y(), 100.0, 1e-9);
}

// By hand: a patch correlates 1 with itself and with any gain and offset of itself, -1 with its
// negative; a flat patch or one leaving the image has no correlation (NaN).
TEST(PatchZnccTest, HandComputedCases) {
  GrayImage a{16, 16, std::vector<std::uint8_t>(256)}, negative = a, affine = a, flat = a;
  std::mt19937 rng(3);
  for (std::size_t i = 0; i < 256; ++i) {
    a.pixels[i] = std::uint8_t(rng() % 100 + 20);
    negative.pixels[i] = std::uint8_t(255 - a.pixels[i]);
    affine.pixels[i] = std::uint8_t(2 * a.pixels[i] + 10);
    flat.pixels[i] = 90;
  }
  const Eigen::Vector2d centre(8, 8);
  EXPECT_NEAR(PatchZncc(a, centre, a, centre, 3), 1.0, 1e-12);
  EXPECT_NEAR(PatchZncc(a, centre, affine, centre, 3), 1.0, 1e-12);
  EXPECT_NEAR(PatchZncc(a, centre, negative, centre, 3), -1.0, 1e-12);
  EXPECT_TRUE(std::isnan(PatchZncc(a, centre, flat, centre, 3)));
  EXPECT_TRUE(std::isnan(PatchZncc(a, {2.5, 8}, a, centre, 3)));  // leaves the image
  EXPECT_LT(std::abs(PatchZncc(a, centre, a, {4, 11}, 3)), 0.5);   // unrelated noise
  // A sub-pixel position on a horizontal ramp: the same patch, shifted by half a pixel.
  GrayImage ramp{16, 16, std::vector<std::uint8_t>(256)};
  for (int v = 0; v < 16; ++v)
    for (int u = 0; u < 16; ++u) ramp.pixels[std::size_t(v * 16 + u)] = std::uint8_t(10 * u + v);
  EXPECT_NEAR(PatchZncc(ramp, {7.5, 8}, ramp, {8, 8}, 3), 1.0, 1e-12);
}

TEST(SgbmOptionsTest, CheckNamesTheField) {
  SgbmOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_disparities = 100;
  try {
    options.Check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_disparities"), std::string::npos);
  }
  options = {};
  options.block_size = 4;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  EXPECT_EQ(ParseMatcher("sgbm"), ReconstructionOptions::Matcher::kSgbm);
  EXPECT_EQ(ToString(ParseMatcher("auto")), "auto");
  EXPECT_THROW(ParseMatcher("census"), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
