// Two-view triangulation with first-order covariance propagation (section 3.1).
#pragma once

#include <optional>

#include <Eigen/Core>

#include "geometry/types.h"

namespace scenic {

// Midpoint of the closest points of two rays c1 + s d1 and c2 + t d2 (directions need not be
// unit). nullopt when the rays are parallel (no unique closest pair).
std::optional<Eigen::Vector3d> TriangulateMidpoint(const Eigen::Vector3d& c1, const Eigen::Vector3d& d1,
                                                   const Eigen::Vector3d& c2, const Eigen::Vector3d& d2);

// The point seen at pixel `a` by camera `pose_a` and at pixel `b` by camera `pose_b` (same
// intrinsics), by the midpoint method.
std::optional<Eigen::Vector3d> TriangulatePixels(const PinholeCamera& camera, const Pose& pose_a,
                                                 const Pose& pose_b, const Eigen::Vector2d& a,
                                                 const Eigen::Vector2d& b);

// Angle (radians) at `point` between the rays to the two camera centres.
double TriangulationAngle(const Eigen::Vector3d& point, const Eigen::Vector3d& centre_a,
                          const Eigen::Vector3d& centre_b);

// Covariance of the triangulated point under independent isotropic pixel noise of standard
// deviation `sigma_px` on each of the four pixel coordinates, to first order:
//   Sigma = sigma^2 J J^T, J = d point / d (u_a, v_a, u_b, v_b) (3 x 4),
// with J by central differences of TriangulatePixels. Far points and narrow baselines give long,
// thin ellipsoids along the viewing ray. nullopt when the rays are (nearly) parallel.
std::optional<Eigen::Matrix3d> TriangulationCovariance(const PinholeCamera& camera, const Pose& pose_a,
                                                       const Pose& pose_b, const Eigen::Vector2d& a,
                                                       const Eigen::Vector2d& b, double sigma_px);

}  // namespace scenic
