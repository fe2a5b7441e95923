#include "recon/pair_reconstruction.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "geometry/option_check.h"
#include "geometry/ray_geometry.h"
#include "recon/opencv_image.h"
#include "recon/pair_matching.h"
#include "recon/triangulation.h"

namespace scenic {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}



}  // namespace

double FixationDepth(const Pose& left, const Pose& right, const PinholeCamera& camera) {
  // The closest points of the principal rays (as the stereo cost's intersection I).
  const std::optional<ClosestLinePoints> closest =
      ClosestPointsOfLines(left.position, left.OpticalAxis(), right.position, right.OpticalAxis());
  if (!closest) return 0.0;  // parallel principal rays: no fixation point
  if (!(closest->s > 0 && closest->t > 0)) return 0.0;  // they meet behind a camera: diverging views
  const Eigen::Vector3d fixation = closest->Midpoint();
  const double depth_left = left.WorldToCamera(fixation).z(), depth_right = right.WorldToCamera(fixation).z();
  if (!(depth_left >= camera.near && depth_left <= camera.far && depth_right >= camera.near && depth_right <= camera.far))
    return 0.0;
  return depth_left;
}

PlaneHomographies::PlaneHomographies(const Pose& left, const Pose& right, const PinholeCamera& camera)
    // Left camera coordinates to right camera coordinates: X_R = R X_L + t.
    : rotation_((right.rotation.conjugate() * left.rotation).toRotationMatrix()),
      translation_(right.rotation.conjugate() * (left.position - right.position)) {
  k_ << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1;
  k_inverse_ = k_.inverse();
}

Eigen::Matrix3d PlaneHomographies::Of(const Eigen::Vector3d& normal, double distance) const {
  if (!(distance > 0) || !normal.allFinite()) throw std::invalid_argument("PlaneHomography: need a finite normal and distance > 0");
  return k_ * (rotation_ + translation_ * normal.transpose() / distance) * k_inverse_;
}

Eigen::Matrix3d PlaneHomographies::AtDepth(double plane_depth) const {
  if (!(plane_depth > 0)) return k_ * rotation_ * k_inverse_;  // the plane at infinity
  return Of(Eigen::Vector3d::UnitZ(), plane_depth);  // n = +z, n^T X = d
}

Eigen::Matrix3d PrewarpHomography(const Pose& left, const Pose& right, const PinholeCamera& camera, double plane_depth) {
  return PlaneHomographies(left, right, camera).AtDepth(plane_depth);
}

Eigen::Matrix3d PlaneHomography(const Pose& left, const Pose& right, const PinholeCamera& camera, const Eigen::Vector3d& normal,
                                double distance) {
  return PlaneHomographies(left, right, camera).Of(normal, distance);
}

void ReconstructionOptions::Check() const {
  const OptionCheckFailure fail("ReconstructionOptions");
  if (dis_preset < 0 || dis_preset > 2) fail("dis_preset", dis_preset, "must be 0, 1 or 2");
  if (dis_patch_size < 4 || dis_patch_size > 32) fail("dis_patch_size", dis_patch_size, "must be in [4, 32]");
  if (dis_finest_scale < 0 || dis_finest_scale > 6) fail("dis_finest_scale", dis_finest_scale, "must be in [0, 6]");
  if (dis_variational_iterations < 0) fail("dis_variational_iterations", dis_variational_iterations, "must be >= 0");
  if (!(max_forward_backward_error > 0)) fail("max_forward_backward_error", max_forward_backward_error, "must be positive");
  if (!(min_gradient >= 0)) fail("min_gradient", min_gradient, "must be >= 0");
  if (!(max_reprojection_error > 0)) fail("max_reprojection_error", max_reprojection_error, "must be positive");
  if (!(min_triangulation_angle >= 0 && min_triangulation_angle < M_PI)) fail("min_triangulation_angle", min_triangulation_angle, "must be in [0, pi)");
  if (!(max_range >= 0) || !std::isfinite(max_range)) fail("max_range", max_range, "must be finite and >= 0");
  if (!(pixel_sigma > 0) || !std::isfinite(pixel_sigma)) fail("pixel_sigma", pixel_sigma, "must be finite and positive");
  if (point_budget < 1) fail("point_budget", point_budget, "must be >= 1");
  if (!(min_baseline >= 0)) fail("min_baseline", min_baseline, "must be >= 0");
  if (!(min_zncc >= -1 && min_zncc <= 1)) fail("min_zncc", min_zncc, "must be in [-1, 1]");
  if (zncc_radius < 1 || zncc_radius > 15) fail("zncc_radius", zncc_radius, "must be in [1, 15]");
  if (!(max_matcher_disagreement > 0)) fail("max_matcher_disagreement", max_matcher_disagreement, "must be positive");
  if (!(min_rectified_share >= 0 && min_rectified_share <= 1)) fail("min_rectified_share", min_rectified_share, "must be in [0, 1]");
  const bool depths_unknown = known_min_depth == 0 && known_max_depth == 0;
  if (!depths_unknown && !(known_min_depth > 0 && known_max_depth > known_min_depth && std::isfinite(known_max_depth)))
    fail("known_min_depth", known_min_depth, "and known_max_depth must be 0, 0 (unknown) or 0 < min < max, finite");
  if (!(known_depth_margin >= 1) || !std::isfinite(known_depth_margin)) fail("known_depth_margin", known_depth_margin, "must be finite and >= 1");
  if (occlusion_edge_radius < 0 || occlusion_edge_radius > 64) fail("occlusion_edge_radius", occlusion_edge_radius, "must be in [0, 64]");
  if (!(occlusion_edge_step > 0) || !std::isfinite(occlusion_edge_step)) fail("occlusion_edge_step", occlusion_edge_step, "must be finite and positive");
  sgbm.Check();
  sweep.Check();
  if (!(auto_retry_share >= 0 && auto_retry_share <= 1)) fail("auto_retry_share", auto_retry_share, "must be in [0, 1]");
}

std::string ReconstructionReport::ToString() const {
  std::ostringstream out;
  if (!degenerate_reason.empty()) out << "degenerate pair: " << degenerate_reason << "\n";
  out << "pixels sampled " << pixels_sampled << ", low texture " << rejected_low_texture
      << ", forward-backward " << rejected_forward_backward << ", out of image " << rejected_out_of_image
      << ", no disparity " << rejected_no_disparity << ", matchers disagree " << rejected_disagreement
      << ", photometric " << rejected_photometric << ", occlusion edge " << rejected_occlusion_edge << ", ambiguous " << rejected_ambiguous
      << ", matched " << matched << "\n"
      << "matcher " << matcher << " (" << matcher_reason << ")";
  if (max_disparity > min_disparity)
    out << "; rectified path: disparities " << min_disparity << " to " << max_disparity << ", "
        << 100 * rectified_share << " % of the sampled textured pixels given one";
  if (sweep_planes > 0)
    out << "; plane sweep: " << sweep_planes << " planes, " << sweep_plane_step << " px apart, " << sweep_families
        << (sweep_families == 1 ? " family" : " families");
  out << "\n"
      << "rejected: parallel " << rejected_parallel << ", behind camera " << rejected_behind_camera
      << ", reprojection " << rejected_reprojection << ", small angle " << rejected_small_angle
      << ", beyond range " << rejected_beyond_range << ", over budget " << dropped_by_budget << "\n"
      << "kept " << kept << " points; matching " << seconds_matching * 1000 << " ms, triangulation "
      << seconds_triangulation * 1000 << " ms";
  return out.str();
}

int SamplingStride(const PinholeCamera& camera, int point_budget) {
  return std::max(1, int(std::floor(std::sqrt(double(camera.width) * camera.height / (2.0 * point_budget)))));
}

std::string DegenerateGeometryReason(const Pose& left, const Pose& right, const ReconstructionOptions& options) {
  if ((left.position - right.position).norm() < options.min_baseline)
    return "zero baseline (same camera centre: pure rotation or no motion); depth is unobservable";
  return "";
}

std::vector<std::size_t> BudgetPicks(std::size_t candidates, std::size_t budget,
                                     const std::function<bool(std::size_t)>& accept, std::size_t* refused) {
  *refused = 0;
  std::vector<std::size_t> picks, pool(candidates);
  for (std::size_t i = 0; i < candidates; ++i) pool[i] = i;
  std::size_t open = std::min(budget, candidates);  // slots to fill
  // Rounds: `open` evenly spaced picks among the candidates not yet checked, checked in parallel
  // (accept is thread safe); the refused ones' slots are drawn again, evenly, in the next round.
  // A refused pick is not replaced by its neighbour: after a long refused run (a repetitive
  // texture) its slots would pile up on the few points right after it.
  for (bool first = true; open > 0 && !pool.empty(); first = false) {
    const std::size_t draws = std::min(open, pool.size());
    std::vector<std::uint8_t> passed(draws), drawn(pool.size(), 0);
    // The first round from the first candidate on (the subset the budget took before the check
    // moved into it); later ones at the middles of their intervals, so that a lone redraw does
    // not always fall on the first candidate left.
    const auto position = [&](std::size_t k) {
      return first ? k * pool.size() / draws : (2 * k + 1) * pool.size() / (2 * draws);
    };  // distinct, == k when all are drawn
    tbb::parallel_for(std::size_t(0), draws, [&](std::size_t k) { passed[k] = accept(pool[position(k)]) ? 1 : 0; });
    for (std::size_t k = 0; k < draws; ++k) {
      drawn[position(k)] = 1;
      if (passed[k]) picks.push_back(pool[position(k)]);
      else ++*refused;
    }
    open -= std::size_t(std::count(passed.begin(), passed.end(), std::uint8_t(1)));
    std::vector<std::size_t> rest;
    rest.reserve(pool.size() - draws);
    for (std::size_t i = 0; i < pool.size(); ++i)
      if (!drawn[i]) rest.push_back(pool[i]);
    pool.swap(rest);
  }
  std::sort(picks.begin(), picks.end());
  return picks;
}

void TriangulateMatches(const PinholeCamera& camera, const Pose& left, const Pose& right,
                        const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matches,
                        const ReconstructionOptions& options, ReconstructionResult* result, const LateCheck& late_check) {
  const auto start = std::chrono::steady_clock::now();
  ReconstructionReport& report = result->report;
  const double max_range = options.max_range > 0 ? options.max_range : camera.far;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  std::vector<std::size_t> match_of;  // the match each point came from
  for (std::size_t m = 0; m < matches.size(); ++m) {
    const auto& [a, b] = matches[m];
    const auto point = TriangulatePixels(camera, left, right, a, b);
    if (!point) {
      ++report.rejected_parallel;
      continue;
    }
    const Eigen::Vector3d in_left = left.WorldToCamera(*point), in_right = right.WorldToCamera(*point);
    if (in_left.z() <= 0 || in_right.z() <= 0) {
      ++report.rejected_behind_camera;
      continue;
    }
    if ((camera.Project(in_left) - a).norm() > options.max_reprojection_error ||
        (camera.Project(in_right) - b).norm() > options.max_reprojection_error) {
      ++report.rejected_reprojection;
      continue;
    }
    if (TriangulationAngle(*point, left.position, right.position) < options.min_triangulation_angle) {
      ++report.rejected_small_angle;
      continue;
    }
    if ((*point - left.position).norm() > max_range) {
      ++report.rejected_beyond_range;
      continue;
    }
    const auto covariance = TriangulationCovariance(camera, left, right, a, b, options.pixel_sigma);
    if (!covariance) {
      ++report.rejected_parallel;
      continue;
    }
    points.push_back(*point);
    covariances.push_back(*covariance);
    match_of.push_back(m);
  }
  // The budget: an evenly spaced subset (deterministic), each pick also passing the late check.
  const std::size_t budget = std::size_t(options.point_budget);
  if (points.size() > budget || late_check) {
    std::size_t refused = 0;
    const std::vector<std::size_t> picks = BudgetPicks(
        points.size(), budget,
        [&](std::size_t i) { return !late_check || late_check(matches[match_of[i]].first, matches[match_of[i]].second); },
        &refused);
    std::vector<Eigen::Vector3d> kept_points;
    std::vector<Eigen::Matrix3d> kept_covariances;
    kept_points.reserve(picks.size());
    kept_covariances.reserve(picks.size());
    for (const std::size_t j : picks) {
      kept_points.push_back(points[j]);
      kept_covariances.push_back(covariances[j]);
    }
    report.rejected_ambiguous += refused;
    report.dropped_by_budget = points.size() - picks.size() - refused;
    points.swap(kept_points);
    covariances.swap(kept_covariances);
  }
  result->points.insert(result->points.end(), points.begin(), points.end());
  result->covariances.insert(result->covariances.end(), covariances.begin(), covariances.end());
  report.kept = result->points.size();
  report.seconds_triangulation += SecondsSince(start);
}

namespace {

void CheckPairInputs(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                     const PinholeCamera& camera, const ReconstructionOptions& options) {
  options.Check();
  camera.Check();
  if (left.width <= 0 || left.height <= 0 || left.pixels.size() != std::size_t(left.width) * std::size_t(left.height))
    throw std::invalid_argument("ReconstructPair: left image is empty or its size does not match its pixels");
  if (right.width != left.width || right.height != left.height || right.pixels.size() != left.pixels.size())
    throw std::invalid_argument("ReconstructPair: the two images differ in size");
  if (left.width != camera.width || left.height != camera.height)
    throw std::invalid_argument("ReconstructPair: image size differs from the camera's width and height");
  if (left.width < 16 || left.height < 16) throw std::invalid_argument("ReconstructPair: images smaller than 16 x 16");
  if (!left_pose.IsFinite() || !right_pose.IsFinite()) throw std::invalid_argument("ReconstructPair: pose is not finite");

}

}  // namespace

bool AutoTriesTheSweep(const ReconstructionOptions& options, std::size_t points_kept) {
  return double(points_kept) < options.auto_retry_share * options.point_budget;
}

namespace {

// Matching and triangulation under one choice of matcher (the pair already checked).
ReconstructionResult MatchAndTriangulate(const GrayImage& left, const GrayImage& right, const cv::Mat& a, const cv::Mat& b,
                                         const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                                         const ReconstructionOptions& options) {
  ReconstructionResult result;
  const auto start = std::chrono::steady_clock::now();
  const pair_matching::PairMatchers matchers = pair_matching::RunMatchers(left, right, a, b, left_pose, right_pose, camera, options, &result.report);
  const auto matches = pair_matching::SelectMatches(left, matchers, camera, options, &result.report);
  result.report.matched = matches.size();
  result.report.seconds_matching = SecondsSince(start);
  // The uniqueness check where the pair has one (not for the sweep or an unrectifiable pair).
  const LateCheck unique = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
    return pair_matching::UniqueMatch(matchers, p, q, options);
  };
  TriangulateMatches(camera, left_pose, right_pose, matches, options, &result, matchers.epipolar ? unique : LateCheck{});
  return result;
}

}  // namespace

ReconstructionResult ReconstructPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                     const Pose& right_pose, const PinholeCamera& camera,
                                     const ReconstructionOptions& options) {
  CheckPairInputs(left, right, left_pose, right_pose, camera, options);
  ReconstructionResult result;
  result.report.degenerate_reason = DegenerateGeometryReason(left_pose, right_pose, options);
  if (!result.report.degenerate_reason.empty()) return result;
  const cv::Mat a = opencv::AsMat(left), b = opencv::AsMat(right);
  for (const auto& [image, name] : {std::pair{a, "left"}, std::pair{b, "right"}}) {
    cv::Scalar mean, stddev;
    cv::meanStdDev(image, mean, stddev);
    if (stddev[0] < 1.0) {
      result.report.degenerate_reason = std::string(name) + " image has no texture (blank)";
      return result;
    }
  }
  result = MatchAndTriangulate(left, right, a, b, left_pose, right_pose, camera, options);
  // The automatic choice's second try: "both" keeping under auto_retry_share of the budget runs
  // the plane sweep as well, and the pair keeps whichever kept more points.
  using Matcher = ReconstructionOptions::Matcher;
  if (options.matcher != Matcher::kAuto || result.report.matcher != ToString(Matcher::kBoth) ||
      !AutoTriesTheSweep(options, result.points.size()))
    return result;
  ReconstructionOptions sweep = options;
  sweep.matcher = Matcher::kSweep;
  ReconstructionResult second = MatchAndTriangulate(left, right, a, b, left_pose, right_pose, camera, sweep);
  std::ostringstream why;
  why << "; both kept " << result.points.size() << " points (under " << options.auto_retry_share * options.point_budget
      << "), the plane sweep "
      << second.points.size() << ": " << (second.points.size() > result.points.size() ? "sweep" : "both");
  const double seconds = result.report.seconds_matching + second.report.seconds_matching;
  ReconstructionResult& kept = second.points.size() > result.points.size() ? second : result;
  kept.report.matcher_reason = result.report.matcher_reason + why.str();
  kept.report.seconds_matching = seconds;
  return std::move(kept);
}

IntegrationReport IntegrateReconstruction(VoxelMap* map, const ReconstructionResult& result,
                                          const Pose& left_pose, const Pose& right_pose) {
  const Eigen::Vector3d origins[2] = {left_pose.position, right_pose.position};
  return map->Integrate(result.points, result.covariances, origins);
}

}  // namespace scenic
