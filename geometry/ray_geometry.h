// The closest points of two lines c1 + s d1 and c2 + t d2: the one computation behind
// triangulation (recon/triangulation.h), the stereo cost's intersection I (planning/stereo_cost.h)
// and the fixation depth of a pair (recon/pair_reconstruction.h).
#pragma once

#include <optional>

#include <Eigen/Core>

namespace scenic {

struct ClosestLinePoints {
  double s = 0, t = 0;  // the parameters of the closest points: c1 + s d1, c2 + t d2
  Eigen::Vector3d on_first = Eigen::Vector3d::Zero(), on_second = Eigen::Vector3d::Zero();
  Eigen::Vector3d Midpoint() const { return 0.5 * (on_first + on_second); }
  // Both closest points lie ahead of their origins (s, t >= 0): the rays converge.
  bool InFrontOfBoth() const { return s >= 0 && t >= 0; }
};

// sin^2 of the angle between the directions below which two lines count as parallel (about
// 1e-6 rad): the closest points then run off to infinity and are not unique.
constexpr double kParallelSinSquared = 1e-12;

// Minimises |c1 + s d1 - c2 - t d2|^2 by its 2 x 2 normal equations. The directions need not be
// unit. nullopt for parallel (or zero) directions, as kParallelSinSquared defines them.
// Inline: triangulation calls it five times per pixel (the point and its covariance's Jacobian).
inline std::optional<ClosestLinePoints> ClosestPointsOfLines(const Eigen::Vector3d& c1, const Eigen::Vector3d& d1,
                                                             const Eigen::Vector3d& c2, const Eigen::Vector3d& d2) {
  const Eigen::Vector3d w = c1 - c2;
  const double a = d1.dot(d1), b = d1.dot(d2), c = d2.dot(d2), d = d1.dot(w), e = d2.dot(w);
  const double denominator = a * c - b * b;  // = a c sin^2 of the angle between d1 and d2
  if (!(denominator > kParallelSinSquared * a * c)) return std::nullopt;
  ClosestLinePoints closest;
  closest.s = (b * e - c * d) / denominator;
  closest.t = (a * e - b * d) / denominator;
  closest.on_first = c1 + closest.s * d1;
  closest.on_second = c2 + closest.t * d2;
  return closest;
}

}  // namespace scenic
