#include "geometry/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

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

// Hand-computed: two samples near the first pair's points, one more near the second pair's
// (and one already covered again), one never: 2, then 1 new, then nothing new.
TEST(CoverageTrackerTest, CountsOnlySamplesNoEarlierPairCovered) {
  CoverageTracker tracker({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {5, 5, 5}}, 0.05);
  EXPECT_EQ(tracker.Cover({{0, 0, 0.04}, {1.03, 0, 0.03}}), 2u);  // 4 cm and sqrt(18) < 5 cm
  EXPECT_EQ(tracker.Cover({{0, 0.01, 0}, {2, 0, -0.049}, {3, 0, 0}}), 1u);
  EXPECT_EQ(tracker.Cover({{2, 0, 0}, {5, 5, 5.06}, {NAN, 0, 0}}), 0u);  // 6 cm: not within d_i
  EXPECT_EQ(tracker.covered(), 3u);
  EXPECT_EQ(tracker.samples(), 4u);
  EXPECT_THROW(CoverageTracker({}, 0.0), std::invalid_argument);
  EXPECT_THROW(CoverageTracker({}, NAN), std::invalid_argument);
}

// Oracle: the union of what the tracker covered equals ComputeMetrics's coverage of all the
// points together (the same rule), on random points around a plane, with negative coordinates.
TEST(CoverageTrackerTest, CumulativeCoverageEqualsComputeMetrics) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> xy(-3, 3), z(-0.08, 0.08);
  TriangleMesh mesh;
  mesh.vertices = {{-3, -3, 0}, {3, -3, 0}, {3, 3, 0}, {-3, 3, 0}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  const MeshSurface surface(mesh);
  std::vector<Eigen::Vector3d> truth, all;
  for (int i = 0; i < 3000; ++i) truth.push_back({xy(rng), xy(rng), 0});
  CoverageTracker tracker(truth, 0.05);
  std::size_t fresh = 0;
  for (int pair = 0; pair < 5; ++pair) {
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 400; ++i) points.push_back({xy(rng), xy(rng), z(rng)});
    all.insert(all.end(), points.begin(), points.end());
    fresh += tracker.Cover(points);
    EXPECT_DOUBLE_EQ(double(tracker.covered()) / truth.size(), ComputeMetrics(all, surface, truth).coverage);
  }
  EXPECT_EQ(fresh, tracker.covered());
  EXPECT_GT(tracker.covered(), 100u);  // the case is not trivial
}

}  // namespace
}  // namespace scenic
