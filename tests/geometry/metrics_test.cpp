#include "geometry/metrics.h"

#include <gtest/gtest.h>

namespace scenic {
namespace {

// A 10 x 10 m plane at z = 0, as two triangles.
TriangleMesh Plane() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

TEST(MetricsTest, PlaneWithPointsAtKnownHeights) {
  const MeshSurface surface(Plane());
  EXPECT_NEAR(surface.Distance({5, 5, 0.3}), 0.3, 1e-12);
  EXPECT_NEAR(surface.Distance({12, 5, 0}), 2.0, 1e-12);  // to the edge
  // Reconstructed: 3 inliers at 0.01, 0.02, 0.04 m, 1 outlier at 0.2 m (d_i = 0.05).
  const std::vector<Eigen::Vector3d> reconstructed = {{1, 1, 0.01}, {2, 2, -0.02}, {3, 3, 0.04}, {4, 4, 0.2}};
  // Ground truth: 4 samples; two within 5 cm of a reconstructed point, two far away.
  const std::vector<Eigen::Vector3d> truth = {{1, 1, 0}, {3.03, 3, 0}, {8, 8, 0}, {9, 1, 0}};
  const ReconstructionMetrics m = ComputeMetrics(reconstructed, surface, truth);
  EXPECT_DOUBLE_EQ(m.outlier_ratio, 0.25);
  EXPECT_NEAR(m.mean_inlier_error, (0.01 + 0.02 + 0.04) / 3.0, 1e-12);
  // (1, 1, 0) is 1 cm from (1, 1, 0.01); (3.03, 3, 0) is 5 cm from (3, 3, 0.04): within d_i.
  EXPECT_DOUBLE_EQ(m.coverage, 0.5);
  MetricsOptions strict;
  strict.inlier_threshold = 0.015;
  const ReconstructionMetrics s = ComputeMetrics(reconstructed, surface, truth, strict);
  EXPECT_DOUBLE_EQ(s.outlier_ratio, 0.75);
  EXPECT_DOUBLE_EQ(s.coverage, 0.25);
}

TEST(MetricsTest, RayCastHitsThePlane) {
  const MeshSurface surface(Plane());
  const auto hit = surface.CastRay({5, 5, 2}, Eigen::Vector3d(0, 0.6, -0.8), 10.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(*hit, 2.5, 1e-12);
  EXPECT_FALSE(surface.CastRay({5, 5, 2}, Eigen::Vector3d(0, 0, 1), 10.0).has_value());
  EXPECT_FALSE(surface.CastRay({5, 5, 2}, Eigen::Vector3d(0, 0, -1), 1.0).has_value());
}

TEST(MetricsTest, EmptyInputsAndBadOptions) {
  const MeshSurface surface(Plane());
  const ReconstructionMetrics m = ComputeMetrics({}, surface, {{1, 1, 0}});
  EXPECT_EQ(m.coverage, 0.0);
  EXPECT_EQ(m.outlier_ratio, 0.0);
  EXPECT_THROW(ComputeMetrics({}, surface, {}, MetricsOptions{-1.0}), std::invalid_argument);
  EXPECT_THROW(MeshSurface(TriangleMesh{}), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
