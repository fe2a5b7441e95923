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

}  // namespace
}  // namespace scenic
