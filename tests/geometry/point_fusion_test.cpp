#include "geometry/point_fusion.h"

#include <limits>

#include <Eigen/LU>

#include <gtest/gtest.h>

namespace scenic {
namespace {

TEST(PointFusionTest, InformationFormFusionMatchesHandComputedDiagonalCase) {
  // Two diagonal covariances: per axis, sigma^2 = 1 / (1/a + 1/b), mu = sigma^2 (ma/a + mb/b).
  const MapPoint a = MakeMapPoint({0, 0, 0}, Eigen::Vector3d(1.0, 4.0, 2.0).asDiagonal());
  const MapPoint b = MakeMapPoint({3, 1, -2}, Eigen::Vector3d(2.0, 4.0, 2.0).asDiagonal());
  const MapPoint fused = FusePoints(a, b);
  EXPECT_NEAR(fused.covariance(0, 0), 2.0 / 3.0, 1e-12);  // 1 / (1 + 1/2)
  EXPECT_NEAR(fused.covariance(1, 1), 2.0, 1e-12);        // 1 / (1/4 + 1/4)
  EXPECT_NEAR(fused.covariance(2, 2), 1.0, 1e-12);
  EXPECT_NEAR(fused.covariance(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(fused.mean.x(), 2.0 / 3.0 * (0.0 + 3.0 / 2.0), 1e-12);  // = 1
  EXPECT_NEAR(fused.mean.y(), 2.0 * (0.0 + 1.0 / 4.0), 1e-12);        // = 0.5
  EXPECT_NEAR(fused.mean.z(), 1.0 * (0.0 - 2.0 / 2.0), 1e-12);        // = -1
  EXPECT_EQ(fused.observations, 2u);
}

TEST(PointFusionTest, FusionWithCorrelatedCovariancesMatchesDirectFormula) {
  Eigen::Matrix3d ca, cb;
  ca << 2.0, 0.5, 0.1, 0.5, 1.0, 0.2, 0.1, 0.2, 0.5;
  cb << 1.0, -0.3, 0.0, -0.3, 3.0, 0.4, 0.0, 0.4, 0.8;
  const Eigen::Vector3d ma(1, 2, 3), mb(1.5, 1.0, 2.5);
  const MapPoint fused = FusePoints(MakeMapPoint(ma, ca), MakeMapPoint(mb, cb));
  // Equivalent Kalman-gain form: K = Ca (Ca + Cb)^-1, mu = ma + K (mb - ma), C = (I - K) Ca.
  const Eigen::Matrix3d gain = ca * (ca + cb).inverse();
  EXPECT_TRUE(fused.mean.isApprox(ma + gain * (mb - ma), 1e-10));
  EXPECT_TRUE(fused.covariance.isApprox((Eigen::Matrix3d::Identity() - gain) * ca, 1e-10));
}

TEST(PointFusionTest, LargestAxisIsLargestEigenvalueTimesItsEigenvector) {
  Eigen::Matrix3d covariance = Eigen::Vector3d(0.1, 0.2, 0.1).asDiagonal();
  covariance(0, 0) = covariance(1, 1) = 0.5;
  covariance(0, 1) = covariance(1, 0) = 0.3;  // eigenvalues 0.8 along (1,1,0)/sqrt2, 0.2, 0.1
  const Eigen::Vector3d axis = LargestAxis(covariance);
  EXPECT_NEAR(axis.norm(), 0.8, 1e-12);
  EXPECT_NEAR(std::abs(axis.normalized().dot(Eigen::Vector3d(1, 1, 0).normalized())), 1.0, 1e-12);
  EXPECT_TRUE(MakeMapPoint({0, 0, 0}, covariance).lambda_e.cast<double>().isApprox(axis, 1e-6));
}

TEST(PointFusionTest, MahalanobisUsesCombinedCovariance) {
  const Eigen::Matrix3d c = Eigen::Matrix3d::Identity() * 0.5;
  // Combined covariance is identity; distance (3, 4, 0) -> 25.
  EXPECT_NEAR(MahalanobisSquared({3, 4, 0}, c, {0, 0, 0}, c), 25.0, 1e-12);
}

TEST(PointFusionTest, SymmetricPositiveDefiniteCheck) {
  EXPECT_TRUE(IsSymmetricPositiveDefinite(Eigen::Matrix3d::Identity()));
  Eigen::Matrix3d asymmetric = Eigen::Matrix3d::Identity();
  asymmetric(0, 1) = 0.1;
  EXPECT_FALSE(IsSymmetricPositiveDefinite(asymmetric));
  EXPECT_FALSE(IsSymmetricPositiveDefinite(Eigen::Vector3d(1, 1, 0).asDiagonal().toDenseMatrix()));
  EXPECT_FALSE(IsSymmetricPositiveDefinite(Eigen::Vector3d(1, -1, 1).asDiagonal().toDenseMatrix()));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(IsSymmetricPositiveDefinite(nan));
  EXPECT_FALSE(IsSymmetricPositiveDefinite(Eigen::Matrix3d::Zero()));
}

}  // namespace
}  // namespace scenic
