#include "recon/triangulation.h"

#include <cmath>

#include "geometry/ray_geometry.h"


namespace scenic {

std::optional<Eigen::Vector3d> TriangulateMidpoint(const Eigen::Vector3d& c1, const Eigen::Vector3d& d1,
                                                   const Eigen::Vector3d& c2, const Eigen::Vector3d& d2) {
  const std::optional<ClosestLinePoints> closest = ClosestPointsOfLines(c1, d1, c2, d2);
  if (!closest) return std::nullopt;  // parallel (or degenerate) rays
  return closest->Midpoint();
}

std::optional<Eigen::Vector3d> TriangulatePixels(const PinholeCamera& camera, const Pose& pose_a,
                                                 const Pose& pose_b, const Eigen::Vector2d& a,
                                                 const Eigen::Vector2d& b) {
  return TriangulateMidpoint(pose_a.position, pose_a.rotation * camera.PixelToRay(a.x(), a.y()),
                             pose_b.position, pose_b.rotation * camera.PixelToRay(b.x(), b.y()));
}

double TriangulationAngle(const Eigen::Vector3d& point, const Eigen::Vector3d& centre_a,
                          const Eigen::Vector3d& centre_b) {
  const Eigen::Vector3d ra = (centre_a - point).normalized(), rb = (centre_b - point).normalized();
  return std::atan2(ra.cross(rb).norm(), ra.dot(rb));
}

std::optional<Eigen::Matrix3d> TriangulationCovariance(const PinholeCamera& camera, const Pose& pose_a,
                                                       const Pose& pose_b, const Eigen::Vector2d& a,
                                                       const Eigen::Vector2d& b, double sigma_px) {
  constexpr double kStep = 1e-3;  // pixels: small against the noise, large against rounding
  Eigen::Matrix<double, 3, 4> jacobian;
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector4d plus(a.x(), a.y(), b.x(), b.y()), minus = plus;
    plus(i) += kStep;
    minus(i) -= kStep;
    const auto p = TriangulatePixels(camera, pose_a, pose_b, plus.head<2>(), plus.tail<2>());
    const auto m = TriangulatePixels(camera, pose_a, pose_b, minus.head<2>(), minus.tail<2>());
    if (!p || !m) return std::nullopt;
    jacobian.col(i) = (*p - *m) / (2 * kStep);
  }
  return sigma_px * sigma_px * jacobian * jacobian.transpose();
}

}  // namespace scenic
