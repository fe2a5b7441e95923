#include "recon/triangulation.h"

#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

namespace scenic {
namespace {

TEST(TriangulationTest, MidpointOfIntersectingAndSkewRays) {
  // Rays from (0,0,0) along x and from (1,-1,0) along y meet at (1,0,0).
  const auto meet = TriangulateMidpoint({0, 0, 0}, {2, 0, 0}, {1, -1, 0}, {0, 3, 0});
  ASSERT_TRUE(meet.has_value());
  EXPECT_TRUE(meet->isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
  // Skew rays: x axis and the line x = 1, z = 2 along y: closest points (1,0,0) and (1,0,2).
  const auto skew = TriangulateMidpoint({0, 0, 0}, {1, 0, 0}, {1, 5, 2}, {0, -1, 0});
  ASSERT_TRUE(skew.has_value());
  EXPECT_TRUE(skew->isApprox(Eigen::Vector3d(1, 0, 1), 1e-12));
  EXPECT_FALSE(TriangulateMidpoint({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}).has_value());
  EXPECT_NEAR(TriangulationAngle({0, 0, 1}, {-1, 0, 0}, {1, 0, 0}), M_PI / 2, 1e-12);
}

TEST(TriangulationTest, PixelsOfAKnownPointTriangulateBackToIt) {
  const PinholeCamera camera;
  const Pose a = Pose::FromPositionYawPitch({0, 0, 1}, 0.1, 0.05);
  const Pose b = Pose::FromPositionYawPitch({0.2, 0.4, 1.1}, -0.2, 0.0);
  const Eigen::Vector3d x(3.0, 0.2, 1.3);
  const auto back = TriangulatePixels(camera, a, b, camera.Project(a.WorldToCamera(x)), camera.Project(b.WorldToCamera(x)));
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(back->isApprox(x, 1e-10));
}

// First-order covariance against Monte Carlo: perturb the four pixel coordinates with sigma,
// triangulate, and the squared Mahalanobis distances under the propagated covariance must
// average 3 (chi-square, 3 dof). Tolerance 0.15: the standard error of the mean of 4000 draws is
// sqrt(6 / 4000) = 0.04, and the second-order terms of the triangulation add a little.
TEST(TriangulationTest, PropagatedCovarianceIsCalibrated) {
  const PinholeCamera camera;
  const Pose a = Pose::FromPositionYawPitch({0, 0, 1}, 0.0);
  const Pose b = Pose::FromPositionYawPitch({0, -0.3, 1}, 0.05);
  const Eigen::Vector3d x(2.0, -0.1, 1.1);
  const Eigen::Vector2d pa = camera.Project(a.WorldToCamera(x)), pb = camera.Project(b.WorldToCamera(x));
  const double sigma = 0.5;
  const auto covariance = TriangulationCovariance(camera, a, b, pa, pb, sigma);
  ASSERT_TRUE(covariance.has_value());
  const Eigen::Matrix3d information = covariance->inverse();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, sigma);
  double sum = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d na(noise(rng), noise(rng)), nb(noise(rng), noise(rng));
    const auto y = TriangulatePixels(camera, a, b, pa + na, pb + nb);
    ASSERT_TRUE(y.has_value());
    sum += (*y - x).dot(information * (*y - x));
  }
  RecordProperty("monte_carlo_mean_mahalanobis_squared", std::to_string(sum / n));
  EXPECT_NEAR(sum / n, 3.0, 0.15);
}

// Far points and narrow baselines: long thin ellipsoids along the viewing ray.
TEST(TriangulationTest, EllipsoidIsLongAndThinAlongTheViewingRay) {
  const PinholeCamera camera;
  double previous_elongation = 0;
  for (double distance : {1.0, 3.0, 8.0}) {
    const Pose a = Pose::FromPositionYawPitch({0, 0.1, 0}, 0.0), b = Pose::FromPositionYawPitch({0, -0.1, 0}, 0.0);
    const Eigen::Vector3d x(distance, 0.0, 0.0);
    const auto covariance = TriangulationCovariance(camera, a, b, camera.Project(a.WorldToCamera(x)),
                                                    camera.Project(b.WorldToCamera(x)), 0.5);
    ASSERT_TRUE(covariance.has_value());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(*covariance);
    const Eigen::Vector3d major = solver.eigenvectors().col(2);
    const double elongation = std::sqrt(solver.eigenvalues()(2) / solver.eigenvalues()(1));
    // The viewing ray from the baseline's midpoint is +x here.
    EXPECT_LT(std::acos(std::abs(major.x())), 1.0 * M_PI / 180) << distance;
    EXPECT_GT(elongation, previous_elongation) << distance;
    previous_elongation = elongation;
  }
  EXPECT_GT(previous_elongation, 50.0);  // at 8 m with a 0.2 m baseline
}

}  // namespace
}  // namespace scenic
