#include "planning/stereo_cost.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "geometry/option_check.h"
#include "geometry/ray_geometry.h"

namespace scenic {
namespace {

// Angle between two directions, ignoring their sense, as the acos(|a.b| / (|a||b|)) of eqs. 7-8;
// computed with atan2 for accuracy near 0. Zero-length vectors give 0.
double UnsignedAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double cross = a.cross(b).norm(), dot = std::abs(a.dot(b));
  if (cross == 0 && dot == 0) return 0;
  return std::atan2(cross, dot);
}

}  // namespace

void StereoCostOptions::Check() const {
  const OptionCheckFailure fail("StereoCostOptions");
  if (!(alpha > 0.5) || !std::isfinite(alpha)) fail("alpha", alpha, "must be finite and > 0.5 (a triangle needs 2 alpha > 1)");
  if (!(sigma_baseline >= 0) || !std::isfinite(sigma_baseline)) fail("sigma_baseline", sigma_baseline, "must be finite and >= 0");
  if (!(sigma_vergence >= 0) || !std::isfinite(sigma_vergence)) fail("sigma_vergence", sigma_vergence, "must be finite and >= 0");
  if (!(sigma_intersection >= 0) || !std::isfinite(sigma_intersection)) fail("sigma_intersection", sigma_intersection, "must be finite and >= 0");
  if (!(degenerate_cost > 0) || !std::isfinite(degenerate_cost)) fail("degenerate_cost", degenerate_cost, "must be finite and positive");
}

std::optional<Eigen::Vector3d> PrincipalRayIntersection(const Pose& left, const Pose& right) {
  const std::optional<ClosestLinePoints> closest =
      ClosestPointsOfLines(left.position, left.OpticalAxis(), right.position, right.OpticalAxis());
  // Parallel, or the rays diverge: the closest points lie behind a camera.
  if (!closest || !closest->InFrontOfBoth()) return std::nullopt;
  return closest->Midpoint();
}

double BaselineCost(double d_li, double d_ri, double d_b, double alpha) {
  const double ideal = alpha * d_b;
  return std::abs(d_li - ideal) / ideal + std::abs(d_ri - ideal) / ideal + std::abs(d_li - d_ri) / d_b;
}

double IdealVergence(double alpha) { return std::acos(1.0 - 1.0 / (2.0 * alpha * alpha)); }

double VergenceCost(const Eigen::Vector3d& c_left, const Eigen::Vector3d& c_right, const Eigen::Vector3d& i,
                    double alpha) {
  const Eigen::Vector3d a = c_left - i, b = c_right - i;
  const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
  const double beta = IdealVergence(alpha);
  return std::abs(angle - beta) / beta;
}

double IntersectionCost(const Eigen::Vector3d& r_left, const Eigen::Vector3d& r_li, const Eigen::Vector3d& r_right,
                        const Eigen::Vector3d& r_ri) {
  return UnsignedAngle(r_left, r_li) + UnsignedAngle(r_right, r_ri);
}

double GeometryCost(const Eigen::Vector3d& r_li, const Eigen::Vector3d& r_lg, const Eigen::Vector3d& r_ri,
                    const Eigen::Vector3d& r_rg) {
  return UnsignedAngle(r_li, r_lg) + UnsignedAngle(r_ri, r_rg);
}

StereoCostTerms StereoPairCost(const Pose& left, const Pose& right, const VoxelMap& map,
                               const StereoCostOptions& options) {
  StereoCostTerms terms;
  const double d_b = (left.position - right.position).norm();
  const std::optional<Eigen::Vector3d> i = PrincipalRayIntersection(left, right);
  if (!(d_b > 1e-9) || !i || !left.IsFinite() || !right.IsFinite()) {
    terms.degenerate = true;
    terms.total = options.degenerate_cost;
    return terms;
  }
  terms.intersection = *i;
  const Eigen::Vector3d r_li = *i - left.position, r_ri = *i - right.position;
  terms.baseline = BaselineCost(r_li.norm(), r_ri.norm(), d_b, options.alpha);
  terms.vergence = VergenceCost(left.position, right.position, *i, options.alpha);
  terms.intersection_angles = IntersectionCost(left.OpticalAxis(), r_li, right.OpticalAxis(), r_ri);
  if (const auto g = map.occupied_index().FindNearest(*i)) {
    terms.has_geometry = true;
    terms.geometry = GeometryCost(r_li, g->entry.centre - left.position, r_ri, g->entry.centre - right.position);
  }
  terms.total = options.sigma_baseline * terms.baseline + options.sigma_vergence * terms.vergence +
                options.sigma_intersection * terms.intersection_angles + terms.geometry;
  return terms;
}

}  // namespace scenic
