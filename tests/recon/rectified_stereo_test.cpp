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
  EXPECT_EQ(ChooseMatcher(left, ahead_off, camera).matcher, ReconstructionOptions::Matcher::kSweep);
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

// Oracle of UniqueAlongRow: PatchZncc at every whole step of the range (right patch inside the
// image), then the same run rule.
bool UniqueAlongRowOracle(const GrayImage& a, const GrayImage& b, const Eigen::Vector2d& p, double disparity,
                          double lo, double hi, int radius, double min_zncc) {
  std::vector<int> passing;
  const int match = int(std::lround(hi - disparity));
  for (int k = 0; k <= int(std::floor(hi - lo)); ++k) {
    const double x = p.x() - hi + k;
    if (x - radius < 0 || x + radius > b.width - 1) continue;
    if (PatchZncc(a, p, b, {x, p.y()}, radius) >= min_zncc) passing.push_back(k);
  }
  int low = match, high = match;
  const auto passes = [&](int k) { return std::find(passing.begin(), passing.end(), k) != passing.end(); };
  while (passes(low - 1)) --low;
  while (passes(high + 1)) ++high;
  for (int k : passing)
    if (k < low || k > high) return false;
  return true;
}

GrayImage RowTexture(int width, int height, int period, std::uint32_t seed) {
  GrayImage image{width, height, std::vector<std::uint8_t>(std::size_t(width) * std::size_t(height))};
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> tile(std::size_t(period > 0 ? period : width) * std::size_t(height));
  for (auto& t : tile) t = std::uint8_t(rng() % 200 + 20);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const int tu = period > 0 ? u % period : u;
      image.pixels[std::size_t(v * width + u)] = tile[std::size_t(v * (period > 0 ? period : width) + tu)];
    }
  return image;
}

// By hand: a row texture repeating every 24 pixels, shifted by 10: the match at 10 correlates
// again at 34 and 58 (ambiguous); the same shift of a texture that does not repeat is unique.
// Oracle: the fast path equals PatchZncc at every step on both images and random matches.
TEST(UniqueAlongRowTest, RepeatingTextureIsAmbiguousAndTheFastPathIsTheOracle) {
  for (int period : {24, 0}) {
    const GrayImage a = RowTexture(120, 40, period, 9);
    GrayImage b = a;  // b(x) = a(x + 10): disparity 10
    for (int v = 0; v < 40; ++v)
      for (int u = 0; u < 120; ++u) b.pixels[std::size_t(v * 120 + u)] = a.pixels[std::size_t(v * 120 + std::min(u + 10, 119))];
    const Eigen::Vector2d p(80, 20);
    EXPECT_NEAR(PatchZncc(a, p, b, {70, 20}, 5), 1.0, 1e-9);
    EXPECT_EQ(UniqueAlongRow(a, b, p, 10.0, 0, 60, 5, 0.9), period == 0) << period;
    // A range that does not reach the next period cannot see it.
    EXPECT_TRUE(UniqueAlongRow(a, b, p, 10.0, 0, 20, 5, 0.9)) << period;
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> x(6, 113), y(6, 33), d(0, 40);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2d q(x(rng), y(rng));
      const double disparity = d(rng), lo = std::max(0.0, disparity - d(rng)), hi = disparity + d(rng);
      EXPECT_EQ(UniqueAlongRow(a, b, q, disparity, lo, hi, 5, 0.6), UniqueAlongRowOracle(a, b, q, disparity, lo, hi, 5, 0.6))
          << period << " " << q.transpose() << " " << disparity << " [" << lo << ", " << hi << "]";
    }
  }
}

// By hand: a disparity image with a step of 5 px between columns 9 and 10 and a hole at (30, 5):
// the mask is the step's 2 radius + 2 columns, and with invalid_is_edge also the hole's square.
TEST(NearDisparityEdgesTest, StepAndHole) {
  DisparityImage d;
  d.width = 40;
  d.height = 12;
  d.disparity.assign(480, 20.f);
  for (int v = 0; v < 12; ++v)
    for (int u = 10; u < 40; ++u) d.disparity[std::size_t(v * 40 + u)] = 25.f + 0.1f * float(u);  // a slanted far side
  d.disparity[std::size_t(5 * 40 + 30)] = NAN;
  const auto masked = [&](const std::vector<std::uint8_t>& m, int u, int v) { return m[std::size_t(v * 40 + u)] != 0; };
  const auto step_only = NearDisparityEdges(d, 2.0, 3, false), with_holes = NearDisparityEdges(d, 2.0, 3, true);
  for (int u = 0; u < 40; ++u) {
    EXPECT_EQ(masked(step_only, u, 0), u >= 9 - 3 && u <= 10 + 3) << u;
    EXPECT_EQ(masked(step_only, u, 5), u >= 9 - 3 && u <= 10 + 3) << u;  // a slope of 0.1 px/px is no edge
    EXPECT_EQ(masked(with_holes, u, 5), (u >= 6 && u <= 13) || (u >= 29 - 3 && u <= 31 + 3)) << u;
  }
  EXPECT_FALSE(masked(with_holes, 30, 10));  // rows 2..8 around the hole at row 5 (radius 3 from rows 4..6)
  EXPECT_TRUE(masked(with_holes, 30, 9));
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
