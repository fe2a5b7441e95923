// The plane sweep's feature families (recon/sweep_directions.h): RANSAC planes on hand-built points,
// SIFT matches under the epipolar geometry of a rendered pair scored against its depth, and the
// families they give on a wide pair of the room, whose boxes are all axis-aligned.
#include "recon/sweep_directions.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "geometry/scenes.h"
#include "raycast/embree_device.h"
#include "raycast/mesh_scene.h"
#include "recon/plane_sweep.h"
#include "recon_test_util.h"

namespace scenic {
namespace {

constexpr double kDegrees = M_PI / 180;

double AngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDegrees;
}

// Points on the floor (z = 0, 200), a wall x = 3 (150), a parallel wall x = 4.5 (60), a box's side
// y = 2 (40) and 50 scattered: seen from (0, 0, 1.5), the normals away from the viewpoint are the
// floor's (0, 0, -1), then the wall's (1, 0, 0) (the parallel wall is no new direction), then the
// box's (0, 1, 0); the scattered points make no plane of 30.
TEST(DominantPlaneNormalsTest, HandBuiltPlanes) {
  std::mt19937 random(3);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 200; ++i) points.emplace_back(0.5 + 4 * unit(random), -2 + 4 * unit(random), 0);
  for (int i = 0; i < 150; ++i) points.emplace_back(3, -2 + 4 * unit(random), 2.5 * unit(random));
  for (int i = 0; i < 60; ++i) points.emplace_back(4.5, -2 + 4 * unit(random), 2.5 * unit(random));
  for (int i = 0; i < 40; ++i) points.emplace_back(1 + unit(random), 2, unit(random));
  for (int i = 0; i < 50; ++i) points.emplace_back(5 * unit(random), -2 + 4 * unit(random), 0.2 + 2 * unit(random));
  const Eigen::Vector3d viewpoint(0, 0, 1.5);
  const std::vector<Eigen::Vector3d> found = DominantPlaneNormals(points, viewpoint, {}, 4, 30, 0.01);
  ASSERT_EQ(found.size(), 3u);
  EXPECT_LT(AngleDegrees(found[0], {0, 0, -1}), 0.01);
  EXPECT_LT(AngleDegrees(found[1], {1, 0, 0}), 0.01);
  EXPECT_LT(AngleDegrees(found[2], {0, 1, 0}), 0.01);
  // An excluded direction (here the floor's, as the horizontal families are) is not found again.
  const std::vector<Eigen::Vector3d> without_floor = DominantPlaneNormals(points, viewpoint, {{0, 0, -1}}, 1, 30, 0.01);
  ASSERT_EQ(without_floor.size(), 1u);
  EXPECT_LT(AngleDegrees(without_floor[0], {1, 0, 0}), 0.01);
  EXPECT_EQ(DominantPlaneNormals(points, viewpoint, {}, 4, 30, 0.01), found);  // deterministic
  // Points a few ulps off (as another CPU's SIMD path may give SIFT's keypoints): the same normals,
  // bit for bit (they are rounded).
  std::vector<Eigen::Vector3d> nudged = points;
  for (std::size_t i = 0; i < nudged.size(); ++i) nudged[i] *= 1 + 1e-12 * double(i % 7);
  EXPECT_EQ(DominantPlaneNormals(nudged, viewpoint, {}, 4, 30, 0.01), found);
  EXPECT_TRUE(DominantPlaneNormals(points, viewpoint, {}, 0, 30, 0.01).empty());
  EXPECT_TRUE(DominantPlaneNormals({}, viewpoint, {}, 2, 30, 0.01).empty());
  EXPECT_THROW(DominantPlaneNormals(points, viewpoint, {}, -1, 30, 0.01), std::invalid_argument);
  EXPECT_THROW(DominantPlaneNormals(points, viewpoint, {}, 2, 2, 0.01), std::invalid_argument);
  EXPECT_THROW(DominantPlaneNormals(points, viewpoint, {}, 2, 30, 0), std::invalid_argument);
}

// A wide pair in the room: 1 m apart, their views 30 degrees apart, looking at a corner 2-3 m off.
struct WideRoomPair {
  EmbreeDevice device;
  MeshScene scene{device, MakeDefaultRoom()};
  PinholeCamera camera;
  Pose left = Pose::FromPositionYawPitch({2.2, 1.6, 1.3}, 0.55, -0.12);
  Pose right = Pose::FromPositionYawPitch({3.0, 1.0, 1.3}, 1.07, -0.12);
  RenderedImage rendered_left = Render(scene, left, camera), rendered_right = Render(scene, right, camera);
  GrayImage a = ToGray(rendered_left), b = ToGray(rendered_right);
};

// SIFT matches under the pair's epipolar geometry: many, in the searched depths, and mostly right:
// their triangulated points lie at the rendered depth of the left pixel (median error under 1 %,
// under 10 % of them more than 5 cm off: the room's noise-like textures have look-alikes along the
// epipolar line; the RANSAC of DominantPlaneNormals needs most points, not all, on their planes).
TEST(EpipolarFeatureMatchesTest, WideRoomPairMatchesAtTheRenderedDepth) {
  const WideRoomPair pair;
  const std::vector<FeatureMatch> matches =
      EpipolarFeatureMatches(pair.a, pair.b, pair.left, pair.right, pair.camera, 0.3, 10.0);
  RecordProperty("matches", int(matches.size()));
  ASSERT_GT(matches.size(), 200u);
  std::vector<double> relative;
  int gross = 0;
  for (const FeatureMatch& m : matches) {
    // A keypoint lies between pixels, often on a depth edge: its true depth is the nearest of its
    // 3 x 3 pixels' rendered depths.
    const double depth = (pair.left.rotation.conjugate() * (m.point - pair.left.position)).z();
    EXPECT_GE(depth, 0.3);
    EXPECT_LE(depth, 10.0);
    double true_depth = 0, error = INFINITY;
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const int u = std::clamp(int(std::lround(m.left.x())) + du, 0, pair.camera.width - 1);
        const int v = std::clamp(int(std::lround(m.left.y())) + dv, 0, pair.camera.height - 1);
        const double rendered = pair.rendered_left.Depth(u, v);
        if (rendered > 0 && std::abs(depth - rendered) < error) error = std::abs(depth - rendered), true_depth = rendered;
      }
    if (!(true_depth > 0)) continue;
    relative.push_back(error / true_depth);
    gross += error > 0.05;
  }
  ASSERT_GT(relative.size(), 200u);
  std::nth_element(relative.begin(), relative.begin() + long(relative.size() / 2), relative.end());
  EXPECT_LT(relative[relative.size() / 2], 0.01);
  RecordProperty("gross", gross);
  EXPECT_LT(double(gross), 0.1 * double(relative.size()));  // 14 of 315 (4.4 %) when written
  EXPECT_EQ(EpipolarFeatureMatches(pair.a, pair.b, pair.left, pair.right, pair.camera, 0.3, 10.0).size(), matches.size());
  EXPECT_THROW(EpipolarFeatureMatches(pair.a, GrayImage{}, pair.left, pair.right, pair.camera, 0.3, 10.0),
               std::invalid_argument);
  EXPECT_THROW(EpipolarFeatureMatches(pair.a, pair.b, pair.left, pair.right, pair.camera, 2.0, 1.0), std::invalid_argument);
}

// The room's boxes are axis-aligned: the feature planes' normals on the wide pair are the world's
// axes (within 5 degrees), and the sweep with the feature families (the default) matches over a
// fifth more grid pixels than without them, with no more gross errors (> 5 cm off the rendered
// depth) than half a percent of its matches.
TEST(DominantPlaneNormalsTest, TheWideRoomPairsPlanesAreTheRoomsAxes) {
  const WideRoomPair pair;
  std::vector<Eigen::Vector3d> points;
  for (const FeatureMatch& m : EpipolarFeatureMatches(pair.a, pair.b, pair.left, pair.right, pair.camera, 0.3, 10.0))
    points.push_back(m.point);
  const std::vector<Eigen::Vector3d> found = DominantPlaneNormals(points, pair.left.position, {}, 3, 30, 0.01);
  ASSERT_GE(found.size(), 2u);
  for (const Eigen::Vector3d& n : found) {
    double nearest = 180;
    for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()})
      nearest = std::min({nearest, AngleDegrees(n, axis), AngleDegrees(n, -axis)});
    EXPECT_LT(nearest, 5) << n.transpose();
  }
  PlaneSweepOptions with, without;
  without.feature_families = 0;
  const auto count = [&](const PlaneSweepOptions& options, int* gross) {
    const PlaneSweep sweep = SweepPair(pair.a, pair.b, pair.left, pair.right, pair.camera, 0.3, 10.0, 4, {}, options);
    return ForEachMatch(sweep, [&](std::size_t k, const Eigen::Vector2i& p) {
      *gross += std::abs(sweep.depth[k] - pair.rendered_left.Depth(p.x(), p.y())) > 0.05;
    });
  };
  int gross_with = 0, gross_without = 0;
  const int matched_with = count(with, &gross_with), matched_without = count(without, &gross_without);
  RecordProperty("matched_with_feature_families", matched_with);
  RecordProperty("matched_without", matched_without);
  EXPECT_GT(matched_with, matched_without + matched_without / 5);  // 5,184 against 3,620 when written
  EXPECT_LE(gross_with, gross_without + matched_with / 200);      // 0 and 0
}

}  // namespace
}  // namespace scenic
