#include "geometry/point_fusion.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/Eigenvalues>

namespace scenic {

bool IsSymmetricPositiveDefinite(const Eigen::Matrix3d& covariance) {
  if (!covariance.allFinite()) return false;
  const double scale = covariance.cwiseAbs().maxCoeff();
  if (!(scale > 0)) return false;
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  // Closed-form 3 x 3 eigenvalues (computeDirect): an order of magnitude faster than the
  // iterative solver, and this runs for every integrated point.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance, Eigen::EigenvaluesOnly);
  if (solver.info() != Eigen::Success) return false;
  // Positive definite with a sane condition number: a covariance whose smallest axis is below
  // 1e-12 of its largest cannot be inverted reliably for fusion.
  return solver.eigenvalues()(0) > 1e-12 * solver.eigenvalues()(2);
}

Eigen::Vector3d LargestAxis(const Eigen::Matrix3d& covariance) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance);  // closed form for 3 x 3
  // Eigen sorts eigenvalues in increasing order.
  return solver.eigenvalues()(2) * solver.eigenvectors().col(2).normalized();
}

MapPoint MakeMapPoint(const Eigen::Vector3d& mean, const Eigen::Matrix3d& covariance,
                      std::uint32_t observations) {
  MapPoint point;
  point.mean = mean;
  point.covariance = 0.5 * (covariance + covariance.transpose());
  point.observations = observations;
  point.lambda_e = LargestAxis(point.covariance).cast<float>();
  return point;
}

double MahalanobisSquared(const Eigen::Vector3d& a, const Eigen::Matrix3d& covariance_a,
                          const Eigen::Vector3d& b, const Eigen::Matrix3d& covariance_b) {
  const Eigen::Vector3d difference = a - b;
  const Eigen::LLT<Eigen::Matrix3d> combined(covariance_a + covariance_b);
  return difference.dot(combined.solve(difference));
}

MapPoint FusePoints(const MapPoint& a, const MapPoint& b) {
  const Eigen::Matrix3d information_a = a.covariance.inverse();
  const Eigen::Matrix3d information_b = b.covariance.inverse();
  const Eigen::Matrix3d covariance = (information_a + information_b).inverse();
  const Eigen::Vector3d mean = covariance * (information_a * a.mean + information_b * b.mean);
  return MakeMapPoint(mean, covariance, a.observations + b.observations);
}

}  // namespace scenic
