#include "raycast/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "geometry/scenes.h"

namespace scenic {
namespace {

// Brute-force first hit (Moller-Trumbore over every triangle), in double precision.
std::optional<double> BruteForceDepth(const TriangleMesh& mesh, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                      double t_near, double t_far) {
  std::optional<double> best;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d a = mesh.Vertex(tri[0]), e1 = mesh.Vertex(tri[1]) - a, e2 = mesh.Vertex(tri[2]) - a;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-12) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t >= t_near && t <= t_far && (!best || t < *best)) best = t;
  }
  return best;
}

TEST(RenderTest, DepthEqualsBruteForceRayTriangleLoop) {
  TriangleMesh mesh = MakeBox({-1, -1, -1}, {5, 4, 3});  // seen from inside: the room's walls
  mesh.Append(MakeBox({1.5, 0.2, 0.0}, {2.0, 0.8, 1.2}));
  mesh.Append(MakeBox({3.0, 1.0, -0.5}, {3.3, 2.5, 0.6}));
  const EmbreeDevice device;
  const MeshScene scene(device, mesh);
  PinholeCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 50;
  camera.cx = 31.5;
  camera.cy = 23.5;
  const Pose pose = Pose::FromPositionYawPitch({0.2, 0.5, 0.4}, 0.3, -0.2);
  const RenderedImage image = Render(scene, pose, camera);
  int compared = 0, hits = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d d = pose.rotation * camera.PixelToRay(u, v);
      const auto expected = BruteForceDepth(mesh, pose.position, d, camera.near, camera.far);
      ++compared;
      if (!expected) {
        EXPECT_EQ(image.Depth(u, v), 0.0f);
        continue;
      }
      ++hits;
      EXPECT_NEAR(image.Depth(u, v), *expected, 1e-4 * *expected) << u << " " << v;
      EXPECT_GT(image.Gray(u, v), 0);
    }
  EXPECT_EQ(hits, compared);  // closed room: every pixel hits something
}

TEST(RenderTest, TexturedPlaneHasContrastEverywhereAtSeveralDistances) {
  TriangleMesh plane;
  plane.vertices = {{-20, -20, 0}, {20, -20, 0}, {20, 20, 0}, {-20, 20, 0}};
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  const EmbreeDevice device;
  const MeshScene scene(device, plane);
  const PinholeCamera camera;
  for (double distance : {0.5, 2.0, 6.0}) {
    // Looking straight down at the plane from `distance` metres.
    const Pose pose = Pose::FromPositionYawPitch({0.3, 0.1, distance}, 0.0, -M_PI / 2);
    const RenderedImage image = Render(scene, pose, camera);
    // Contrast bound: in every 16 x 16 block, the intensity standard deviation is at least 4
    // gray levels and the mean absolute horizontal gradient at least 1 level per pixel.
    int weakest_block_stddev = 1000;
    double weakest_block_gradient = 1e9;
    for (int bv = 0; bv + 16 <= camera.height; bv += 16)
      for (int bu = 0; bu + 16 <= camera.width; bu += 16) {
        double sum = 0, sum2 = 0, gradient = 0;
        for (int v = bv; v < bv + 16; ++v)
          for (int u = bu; u < bu + 16; ++u) {
            const double g = image.Gray(u, v);
            sum += g;
            sum2 += g * g;
            if (u + 1 < camera.width) gradient += std::abs(double(image.Gray(u + 1, v)) - g);
          }
        const double mean = sum / 256, stddev = std::sqrt(std::max(0.0, sum2 / 256 - mean * mean));
        weakest_block_stddev = std::min(weakest_block_stddev, int(stddev));
        weakest_block_gradient = std::min(weakest_block_gradient, gradient / 256);
      }
    EXPECT_GE(weakest_block_stddev, 4) << "at " << distance << " m";
    EXPECT_GE(weakest_block_gradient, 1.0) << "at " << distance << " m";
    // Depth of a plane seen head-on is the distance everywhere.
    EXPECT_NEAR(image.Depth(320, 240), distance, 1e-4);
  }
}

TEST(RenderTest, DeterministicAndRejectsBadInput) {
  const EmbreeDevice device;
  const MeshScene scene(device, MakeDefaultRoom());
  PinholeCamera camera;
  camera.width = 80;
  camera.height = 60;
  camera.fx = camera.fy = 70;
  camera.cx = 39.5;
  camera.cy = 29.5;
  const Pose pose = Pose::FromPositionYawPitch({3, 2.5, 1.4}, 1.0);
  const RenderedImage a = Render(scene, pose, camera), b = Render(scene, pose, camera);
  EXPECT_EQ(a.gray, b.gray);
  EXPECT_EQ(a.depth, b.depth);
  // Depth only (for the synthetic sensor): the same depth, no image.
  RenderOptions depth_only;
  depth_only.depth_only = true;
  const RenderedImage d = Render(scene, pose, camera, depth_only);
  EXPECT_EQ(d.depth, a.depth);
  EXPECT_TRUE(std::all_of(d.gray.begin(), d.gray.end(), [](std::uint8_t g) { return g == 0; }));
  Pose nan = pose;
  nan.position.z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Render(scene, nan, camera), std::invalid_argument);
  camera.fx = 0;
  EXPECT_THROW(Render(scene, pose, camera), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
