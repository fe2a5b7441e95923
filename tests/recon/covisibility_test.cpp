#include "recon/covisibility.h"

#include <cmath>

#include <gtest/gtest.h>

#include "recon_test_util.h"

namespace scenic {
namespace {

struct Views {
  RenderedImage left, right;
};

Views RenderViews(const TriangleMesh& mesh, const Pose& left, const Pose& right, const PinholeCamera& camera) {
  const EmbreeDevice device;
  const MeshScene scene(device, mesh);
  return {Render(scene, left, camera), Render(scene, right, camera)};
}

// By hand: two cameras 2 m above a plane, 0.3 m apart along the image x axis. The right view's
// footprint is 2 * 2 tan(30 deg) = 2.309 m wide and starts 0.3 m to the left's +x, so a left
// pixel's ground point x = 2 (u - cx) / fx is in it for u >= fx 0.3 / 2 (83.1 px); every row counts.
TEST(CovisibilityTest, ParallelPairOverlapIsTheSharedFootprint) {
  const PinholeCamera camera;
  const Pose left = LookingDown(0, 0, 2), right = LookingDown(0.3, 0, 2);
  const Views v = RenderViews(GroundPlane(), left, right, camera);
  const Covisibility c = MeasureCovisibility(ToDepth(v.left), ToDepth(v.right), ToGray(v.left), left, right, camera);
  const int stride = SamplingStride(camera, ReconstructionOptions{}.point_budget);
  std::size_t expected = 0, sampled = 0;
  const double first_column = camera.fx * 0.3 / 2.0;  // the right image's edge in the left image
  for (int vv = stride / 2; vv < camera.height; vv += stride)
    for (int u = stride / 2; u < camera.width; u += stride, ++sampled) expected += u >= first_column + 0.5 ? 1 : 0;
  EXPECT_EQ(c.sampled, sampled);
  EXPECT_NEAR(double(c.covisible), double(expected), 0.01 * double(sampled));
  EXPECT_GT(c.covisible_textured, c.covisible * 9 / 10);  // the plane is textured
  EXPECT_LE(c.covisible_textured, c.covisible);
}

TEST(CovisibilityTest, RightViewTurnedAwaySeesNothingOfTheLeft) {
  const PinholeCamera camera;
  const Pose left = LookingDown(0, 0, 2);
  const Pose right = Pose::FromPositionYawPitch({0.3, 0, 2}, 0.0, 0.0);  // horizontal: the plane is below its view
  const Views v = RenderViews(GroundPlane(), left, right, camera);
  const Covisibility c = MeasureCovisibility(ToDepth(v.left), ToDepth(v.right), ToGray(v.left), left, right, camera);
  EXPECT_EQ(c.covisible, 0u);
  EXPECT_DOUBLE_EQ(c.Fraction(), 0.0);
  ReconstructionReport report;
  report.kept = 10;
  EXPECT_DOUBLE_EQ(c.Recall(report), 0.0);
}

// By hand: a 0.2 x 0.2 m plate at height 1 below the middle of the pair (x in [0.2, 0.4]) hides
// the ground x in [0.1, 0.5], |y| <= 0.2 from the right camera at x = 0.3. Left pixels whose
// ground point lies there (and that see the ground, not the plate) are not co-visible.
TEST(CovisibilityTest, OccludedPointsAreNotCovisible) {
  const PinholeCamera camera;
  const Pose left = LookingDown(0, 0, 2), right = LookingDown(0.3, 0, 2);
  TriangleMesh mesh = GroundPlane();
  const std::uint32_t base = std::uint32_t(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), {{0.2, -0.1, 1}, {0.4, -0.1, 1}, {0.4, 0.1, 1}, {0.2, 0.1, 1}});
  mesh.triangles.push_back({base, base + 1, base + 2});
  mesh.triangles.push_back({base, base + 2, base + 3});
  const Views v = RenderViews(mesh, left, right, camera);
  const Covisibility c = MeasureCovisibility(ToDepth(v.left), ToDepth(v.right), ToGray(v.left), left, right, camera);
  const Views open = RenderViews(GroundPlane(), left, right, camera);
  const Covisibility without = MeasureCovisibility(ToDepth(open.left), ToDepth(open.right), ToGray(open.left), left, right, camera);
  // Count the left grid pixels whose ground point is hidden and which do not see the plate.
  const int stride = SamplingStride(camera, ReconstructionOptions{}.point_budget);
  std::size_t hidden = 0;
  for (int vv = stride / 2; vv < camera.height; vv += stride)
    for (int u = stride / 2; u < camera.width; u += stride) {
      const Eigen::Vector3d ray = left.rotation * camera.PixelToRay(u, vv);
      const Eigen::Vector3d at_plate = left.position + ray * (1.0 / -ray.z());
      if (at_plate.x() >= 0.2 && at_plate.x() <= 0.4 && std::abs(at_plate.y()) <= 0.1) continue;  // sees the plate
      const Eigen::Vector3d ground = left.position + ray * (2.0 / -ray.z());
      if (ground.x() > 0.1 && ground.x() < 0.5 && std::abs(ground.y()) < 0.2) ++hidden;
    }
  ASSERT_GT(hidden, 100u);
  EXPECT_NEAR(double(without.covisible - c.covisible), double(hidden), 0.1 * double(hidden));
}

TEST(CovisibilityTest, SizesMustMatchTheCamera) {
  const PinholeCamera camera;
  DepthImage empty;
  GrayImage gray;
  EXPECT_THROW(MeasureCovisibility(empty, empty, gray, LookingDown(0, 0, 2), LookingDown(0.3, 0, 2), camera),
               std::invalid_argument);
}

// The true-plane windows of a rendered pair of the mesh.
TruePlaneWindows MeasureOver(const TriangleMesh& mesh, const Pose& left, const Pose& right,
                             const ReconstructionOptions& options = {}) {
  const PinholeCamera camera;
  const Views v = RenderViews(mesh, left, right, camera);
  return MeasureTruePlaneWindows(ToDepth(v.left), ToDepth(v.right), ToGray(v.left), ToGray(v.right), left, right, camera,
                                 options);
}

// By hand: two cameras 2 m above the plane, 20 / fx m apart along the image x axis, so every point
// of the plane moves by exactly 10 pixels: the true plane's homography is a translation (scale
// change 1) and each left window meets the same texture at the same footprint in the right image.
TEST(TruePlaneWindowsTest, SidewaysPairOverAPlaneScoresItsWindowsNearOne) {
  const TruePlaneWindows t = MeasureOver(GroundPlane(), LookingDown(0, 0, 2), LookingDown(20 / PinholeCamera{}.fx, 0, 2));
  ASSERT_GT(t.windows, 1000u);
  EXPECT_NEAR(t.median_scale_change, 1.0, 1e-6);
  EXPECT_GT(t.median_zncc, 0.99);
  EXPECT_GT(t.PassingShare(), 0.95);
}

// By hand: the right camera twice as high (2.4 m against 1.2 m): the plane's homography scales by
// 1.2 / 2.4, so the scale change is 2 everywhere. The renderer fades a texture octave out between 3
// and 1.5 pixels per wavelength (RenderOptions): the 7.5 mm octave is 3.5 px in the left view (full
// weight) and 1.7 px in the right (0.15), so even on the true plane the left windows hold detail the
// right ones lack, and they correlate far less than the sideways pair's (measured: median 0.77,
// 8 % of the windows reach 0.9). This is what the stereo grid's wide cells meet (docs/stereo.md).
TEST(TruePlaneWindowsTest, AViewTwiceAsFarHasScaleChangeTwoAndLowerScores) {
  const TruePlaneWindows t = MeasureOver(GroundPlane(), LookingDown(0, 0, 1.2), LookingDown(0.1, 0, 2.4));
  ASSERT_GT(t.windows, 1000u);
  EXPECT_NEAR(t.median_scale_change, 2.0, 1e-6);
  EXPECT_LT(t.median_zncc, 0.85);
  EXPECT_LT(t.PassingShare(), 0.25);
}

// A step: the plane z = 0 for x < 0 and z = 0.5 for x >= 0, seen from straight above x = 0 (the
// step's face edge-on), with the right camera on the left one (the homography is the identity, so
// every window scores 1 and the count is the test). Windows crossing the step, whose centres lie
// within the window radius of the step's column cx, are not on one plane and are not scored: with
// a grid step of 8 px (stride 2, subsample 4), the centres u = 316 and 324, on every row of centres.
TEST(TruePlaneWindowsTest, WindowsAcrossADepthStepAreNotScored) {
  const PinholeCamera camera;
  const Pose pose = LookingDown(0, 0, 2);
  TriangleMesh step;
  step.vertices = {{-30, -30, 0}, {0, -30, 0}, {0, 30, 0}, {-30, 30, 0}, {0, -30, 0.5}, {30, -30, 0.5}, {30, 30, 0.5}, {0, 30, 0.5}};
  step.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
  ReconstructionOptions every_pixel;
  every_pixel.min_gradient = 0;  // texture plays no part in the count
  const TruePlaneWindows f = MeasureOver(GroundPlane(), pose, pose, every_pixel), s = MeasureOver(step, pose, pose, every_pixel);
  const int grid = SamplingStride(camera, every_pixel.point_budget) * 4, r = every_pixel.zncc_radius;
  std::size_t rows = 0, columns = 0;  // centres whose window lies inside the image
  for (int v = grid / 2; v < camera.height; v += grid) rows += v >= r && v + r < camera.height;
  for (int u = grid / 2; u < camera.width; u += grid) columns += u >= r && u + r < camera.width;
  EXPECT_EQ(f.windows, rows * columns);
  EXPECT_EQ(f.passing, f.windows);
  ASSERT_EQ(grid, 8);
  EXPECT_EQ(s.windows, rows * (columns - 2));
  EXPECT_NEAR(s.median_zncc, 1.0, 1e-9);
}

TEST(TruePlaneWindowsTest, BadInputIsRefused) {
  const PinholeCamera camera;
  const Pose left = LookingDown(0, 0, 2), right = LookingDown(0.1, 0, 2);
  const Views v = RenderViews(GroundPlane(), left, right, camera);
  const DepthImage d = ToDepth(v.left);
  const GrayImage g = ToGray(v.left);
  EXPECT_THROW(MeasureTruePlaneWindows(d, d, g, GrayImage{}, left, right, camera), std::invalid_argument);
  EXPECT_THROW(MeasureTruePlaneWindows(d, d, g, g, left, right, camera, {}, 0), std::invalid_argument);
  ReconstructionOptions no_window;
  no_window.zncc_radius = 0;
  EXPECT_THROW(MeasureTruePlaneWindows(d, d, g, g, left, right, camera, no_window), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
