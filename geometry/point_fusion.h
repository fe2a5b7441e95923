// Reconstructed points with covariances and their data association (section 3.1).
#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Core>

namespace scenic {

// A reconstructed 3D point as the map stores it.
struct MapPoint {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // m^2, symmetric positive definite
  std::uint32_t observations = 1;                              // how many observations were fused
  // Cache for eq. 2: the largest eigenvalue of `covariance` (m^2) times its unit eigenvector.
  // The sign of the eigenvector is arbitrary; eq. 2 only uses |lambda e x r|.
  Eigen::Vector3f lambda_e = Eigen::Vector3f::Zero();
};

// True if `covariance` is finite, symmetric (to a relative 1e-9) and positive definite.
bool IsSymmetricPositiveDefinite(const Eigen::Matrix3d& covariance);

// Largest eigenvalue times its unit eigenvector (lambda_p e_p of eq. 2).
Eigen::Vector3d LargestAxis(const Eigen::Matrix3d& covariance);

// A MapPoint with its lambda_e cache filled.
MapPoint MakeMapPoint(const Eigen::Vector3d& mean, const Eigen::Matrix3d& covariance,
                      std::uint32_t observations = 1);

// Squared Mahalanobis distance between two uncertain points, using their combined covariance:
// (a - b)^T (Sigma_a + Sigma_b)^-1 (a - b). This is the data-association gate of section 3.1.
double MahalanobisSquared(const Eigen::Vector3d& a, const Eigen::Matrix3d& covariance_a,
                          const Eigen::Vector3d& b, const Eigen::Matrix3d& covariance_b);

// Information-form fusion of two independent estimates of one point:
//   Sigma = (Sigma_a^-1 + Sigma_b^-1)^-1,   mu = Sigma (Sigma_a^-1 mu_a + Sigma_b^-1 mu_b).
// The observation counts add up.
MapPoint FusePoints(const MapPoint& a, const MapPoint& b);

}  // namespace scenic
