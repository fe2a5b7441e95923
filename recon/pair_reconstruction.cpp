#include "recon/pair_reconstruction.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "geometry/option_check.h"
#include "geometry/ray_geometry.h"
#include "recon/photometric.h"
#include "recon/triangulation.h"

namespace scenic {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

cv::Mat ToMat(const GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
}

// Bilinear sample of a 2-channel float flow field; false outside the image.
bool SampleFlow(const cv::Mat& flow, double u, double v, Eigen::Vector2d* out) {
  if (!(u >= 0 && v >= 0 && u <= flow.cols - 1 && v <= flow.rows - 1)) return false;
  const int u0 = std::min(int(u), flow.cols - 2), v0 = std::min(int(v), flow.rows - 2);
  const double fu = u - u0, fv = v - v0;
  Eigen::Vector2d result = Eigen::Vector2d::Zero();
  for (int dv = 0; dv < 2; ++dv)
    for (int du = 0; du < 2; ++du) {
      const cv::Vec2f f = flow.at<cv::Vec2f>(v0 + dv, u0 + du);
      const double w = (du ? fu : 1 - fu) * (dv ? fv : 1 - fv);
      result += w * Eigen::Vector2d(f[0], f[1]);
    }
  *out = result;
  return true;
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

Eigen::Matrix3d PrewarpHomography(const Pose& left, const Pose& right, const PinholeCamera& camera, double plane_depth) {
  // Left camera coordinates to right camera coordinates: X_R = R X_L + t.
  const Eigen::Matrix3d rotation = (right.rotation.conjugate() * left.rotation).toRotationMatrix();
  const Eigen::Vector3d translation = right.rotation.conjugate() * (left.position - right.position);
  Eigen::Matrix3d k;
  k << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1;
  Eigen::Matrix3d m = rotation;
  if (plane_depth > 0) m += translation * Eigen::Vector3d::UnitZ().transpose() / plane_depth;  // n = +z, n^T X = d
  return k * m * k.inverse();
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
  sgbm.Check();
}

std::string ReconstructionReport::ToString() const {
  std::ostringstream out;
  if (!degenerate_reason.empty()) out << "degenerate pair: " << degenerate_reason << "\n";
  out << "pixels sampled " << pixels_sampled << ", low texture " << rejected_low_texture
      << ", forward-backward " << rejected_forward_backward << ", out of image " << rejected_out_of_image
      << ", no disparity " << rejected_no_disparity << ", matchers disagree " << rejected_disagreement
      << ", photometric " << rejected_photometric
      << ", matched " << matched << "\n"
      << "matcher " << matcher << " (" << matcher_reason << ")\n"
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

void TriangulateMatches(const PinholeCamera& camera, const Pose& left, const Pose& right,
                        const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& matches,
                        const ReconstructionOptions& options, ReconstructionResult* result) {
  const auto start = std::chrono::steady_clock::now();
  ReconstructionReport& report = result->report;
  const double max_range = options.max_range > 0 ? options.max_range : camera.far;
  // Budget: keep every k-th triangulated point when there are more than the budget.
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (const auto& [a, b] : matches) {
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
  }
  const std::size_t budget = std::size_t(options.point_budget);
  if (points.size() > budget) {
    // Evenly spaced subset, deterministic.
    std::vector<Eigen::Vector3d> kept_points;
    std::vector<Eigen::Matrix3d> kept_covariances;
    for (std::size_t i = 0; i < budget; ++i) {
      const std::size_t j = i * points.size() / budget;
      kept_points.push_back(points[j]);
      kept_covariances.push_back(covariances[j]);
    }
    report.dropped_by_budget = points.size() - budget;
    points.swap(kept_points);
    covariances.swap(kept_covariances);
  }
  result->points.insert(result->points.end(), points.begin(), points.end());
  result->covariances.insert(result->covariances.end(), covariances.begin(), covariances.end());
  report.kept = result->points.size();
  report.seconds_triangulation += SecondsSince(start);
}

namespace {

// A pre-warp hypothesis and the flow both ways under it: the plane at infinity (rotation only),
// and with kFixationPlane also the plane through the principal rays' meeting point. Each pixel
// keeps the match of the hypothesis with the smallest forward-backward error: a fixation plane far
// from the surface seen adds displacement instead of removing it, so it is a second opinion, not
// a replacement.
struct Hypothesis {
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  bool warp = false;
  cv::Mat forward, backward;
  GrayImage matched;  // the right image as matched (pre-warped), for the photometric check
};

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

std::vector<Hypothesis> FlowHypotheses(const cv::Mat& a, const cv::Mat& b, const Pose& left_pose, const Pose& right_pose,
                                       const PinholeCamera& camera, const ReconstructionOptions& options,
                                       ReconstructionReport* report) {
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(options.dis_preset);
  dis->setPatchSize(options.dis_patch_size);
  dis->setPatchStride(std::max(1, options.dis_patch_size / 3));
  dis->setFinestScale(options.dis_finest_scale);
  dis->setVariationalRefinementIterations(options.dis_variational_iterations);
  std::vector<Hypothesis> hypotheses;
  if (options.prewarp == ReconstructionOptions::Prewarp::kNone) {
    hypotheses.push_back({});
  } else {
    hypotheses.push_back({PrewarpHomography(left_pose, right_pose, camera, 0.0), true, {}, {}});
    if (options.prewarp == ReconstructionOptions::Prewarp::kFixationPlane) {
      const double fixation_depth = FixationDepth(left_pose, right_pose, camera);
      report->prewarp_depth = fixation_depth;
      if (fixation_depth > 0) hypotheses.push_back({PrewarpHomography(left_pose, right_pose, camera, fixation_depth), true, {}, {}});
    }
  }
  for (Hypothesis& hypothesis : hypotheses) {
    hypothesis.warp = hypothesis.warp && !hypothesis.h.isIdentity(1e-12);
    cv::Mat b_matched;  // the right image as matched: pre-warped into (about) the left view
    if (!hypothesis.warp) {
      b_matched = b;
    } else {  // into a new buffer: b wraps the caller's pixels
      cv::Mat hm(3, 3, CV_64F);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) hm.at<double>(r, c) = hypothesis.h(r, c);
      // Reflected, not black, borders: a black border is a strong edge that pulls DIS's coarse
      // levels off (12 % instead of 74 % through the forward-backward check); matches that land in
      // the reflected border map outside the right image and are rejected below.
      cv::warpPerspective(b, b_matched, hm, b.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
    }
    hypothesis.matched = {b_matched.cols, b_matched.rows, std::vector<std::uint8_t>(b_matched.datastart, b_matched.dataend)};
    dis->calc(a, b_matched, hypothesis.forward);
    dis->calc(b_matched, a, hypothesis.backward);
  }
  return hypotheses;
}

enum class MatchStatus { kMatched, kOutOfImage, kRejected, kPhotometric };
struct PixelMatch {
  MatchStatus status = MatchStatus::kRejected;
  Eigen::Vector2d right = Eigen::Vector2d::Zero();
};

bool InsideImage(const Eigen::Vector2d& q, const GrayImage& image) {
  return q.x() >= 0 && q.y() >= 0 && q.x() <= image.width - 1 && q.y() <= image.height - 1;
}

bool Correlates(const GrayImage& a, const Eigen::Vector2d& pa, const GrayImage& b, const Eigen::Vector2d& pb,
                const ReconstructionOptions& options) {
  if (options.min_zncc <= -1) return true;
  const double zncc = PatchZncc(a, pa, b, pb, options.zncc_radius);
  return zncc >= options.min_zncc;  // NaN (flat or at the border) fails
}

// DIS: the hypothesis with the smallest forward-backward error, if under the threshold.
PixelMatch DisMatch(const std::vector<Hypothesis>& hypotheses, const Eigen::Vector2d& p, const GrayImage& left,
                    const ReconstructionOptions& options) {
  double best_error = INFINITY;
  PixelMatch best{MatchStatus::kOutOfImage, p};
  const Hypothesis* best_hypothesis = nullptr;
  Eigen::Vector2d best_q = p;
  for (const Hypothesis& hypothesis : hypotheses) {
    const cv::Vec2f f = hypothesis.forward.at<cv::Vec2f>(int(p.y()), int(p.x()));
    const Eigen::Vector2d q = p + Eigen::Vector2d(f[0], f[1]);
    Eigen::Vector2d back;
    if (!SampleFlow(hypothesis.backward, q.x(), q.y(), &back)) continue;
    Eigen::Vector2d r = q;
    if (hypothesis.warp) {  // back to the right image's own pixels
      const Eigen::Vector3d mapped = hypothesis.h * Eigen::Vector3d(q.x(), q.y(), 1.0);
      r = mapped.head<2>() / mapped.z();
      if (!(mapped.z() > 0) || !InsideImage(r, left)) continue;
    }
    const double error = (q + back - p).norm();
    if (error < best_error) {
      best_error = error;
      best = {MatchStatus::kMatched, r};
      best_hypothesis = &hypothesis;
      best_q = q;
    }
  }
  if (best.status == MatchStatus::kMatched && best_error > options.max_forward_backward_error)
    best.status = MatchStatus::kRejected;
  if (best.status == MatchStatus::kMatched && !Correlates(left, p, best_hypothesis->matched, best_q, options))
    best.status = MatchStatus::kPhotometric;
  return best;
}

// The rectified path: the disparity at p mapped back to the right image.
struct RectifiedMatcher {
  StereoRectification rectification;
  DisparityImage disparity;
};

PixelMatch SgbmMatch(const RectifiedMatcher& sgbm, const Eigen::Vector2d& p, const GrayImage& left,
                     const ReconstructionOptions& options) {
  const auto q = MatchThroughDisparity(sgbm.rectification, sgbm.disparity, p, options.sgbm.max_disparity_spread);
  if (!q) return {MatchStatus::kRejected, p};
  if (!InsideImage(q->right, left)) return {MatchStatus::kOutOfImage, q->right};
  if (!Correlates(sgbm.disparity.rectified_left, q->left_rectified, sgbm.disparity.rectified_right, q->right_rectified, options))
    return {MatchStatus::kPhotometric, q->right};
  return {MatchStatus::kMatched, q->right};
}

// The matchers that ran for a pair (either may be absent).
struct PairMatchers {
  std::vector<Hypothesis> dis;
  std::optional<RectifiedMatcher> sgbm;
};

// One sampled pixel through the matchers: the match kept, or nullopt with the report counted.
std::optional<Eigen::Vector2d> MatchPixel(const PairMatchers& matchers, const Eigen::Vector2d& p, const GrayImage& left,
                                          const ReconstructionOptions& options, ReconstructionReport* report) {
  const bool use_dis = !matchers.dis.empty(), use_sgbm = matchers.sgbm.has_value();
  const PixelMatch dis = use_dis ? DisMatch(matchers.dis, p, left, options) : PixelMatch{};
  const PixelMatch sgbm = use_sgbm ? SgbmMatch(*matchers.sgbm, p, left, options) : PixelMatch{};
  const bool dis_ok = use_dis && dis.status == MatchStatus::kMatched;
  const bool sgbm_ok = use_sgbm && sgbm.status == MatchStatus::kMatched;
  if (dis_ok && sgbm_ok) {
    if ((dis.right - sgbm.right).norm() > options.max_matcher_disagreement) {
      ++report->rejected_disagreement;
      return std::nullopt;
    }
    return sgbm.right;
  }
  if (sgbm_ok) return sgbm.right;
  if (dis_ok) return dis.right;
  const bool out_of_image = (!use_dis || dis.status == MatchStatus::kOutOfImage) &&
                            (!use_sgbm || sgbm.status == MatchStatus::kOutOfImage);
  const bool photometric = (use_dis && dis.status == MatchStatus::kPhotometric) ||
                           (use_sgbm && sgbm.status == MatchStatus::kPhotometric);
  if (out_of_image) ++report->rejected_out_of_image;
  else if (photometric) ++report->rejected_photometric;
  else if (use_dis && dis.status == MatchStatus::kRejected) ++report->rejected_forward_backward;
  else ++report->rejected_no_disparity;
  return std::nullopt;
}

// The matches that pass the texture, image-bounds and matcher rules, on a pixel grid subsampled
// to about twice the point budget (some are rejected later).
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> SelectMatches(const cv::Mat& a, const GrayImage& left,
                                                                       const PairMatchers& matchers,
                                                                       const PinholeCamera& camera,
                                                                       const ReconstructionOptions& options,
                                                                       ReconstructionReport* report) {
  cv::Mat gx, gy;
  cv::Sobel(a, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(a, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  const int stride = SamplingStride(camera, options.point_budget);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> matches;
  for (int v = stride / 2; v < left.height; v += stride) {
    for (int u = stride / 2; u < left.width; u += stride) {
      ++report->pixels_sampled;
      if (std::hypot(gx.at<float>(v, u), gy.at<float>(v, u)) < options.min_gradient) {
        ++report->rejected_low_texture;
        continue;
      }
      const Eigen::Vector2d p(u, v);
      if (const auto q = MatchPixel(matchers, p, left, options, report)) matches.emplace_back(p, *q);
    }
  }
  return matches;
}

// The rectified path's disparities over the camera's [near, far], or nullopt with the reason.
std::optional<RectifiedMatcher> RunRectifiedMatcher(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                                    const Pose& right_pose, const PinholeCamera& camera,
                                                    const ReconstructionOptions& options, std::string* reason) {
  auto rectification = RectifyPair(left_pose, right_pose, camera, reason);
  if (!rectification) return std::nullopt;
  const double max_depth = options.max_range > 0 ? std::min(options.max_range, camera.far) : camera.far;
  const double min_depth = std::max(camera.near, 1e-3);
  if (!(max_depth > min_depth)) {
    *reason = "max_range below the camera's near";
    return std::nullopt;
  }
  RectifiedMatcher matcher{*rectification, ComputeRectifiedDisparity(left, right, *rectification, camera, min_depth,
                                                                     max_depth, options.sgbm)};
  return matcher;
}

// The matchers the options (or, for kAuto, the pair's geometry) ask for. A rectified path that
// cannot run falls back to DIS, and the report says so.
PairMatchers RunMatchers(const GrayImage& left, const GrayImage& right, const cv::Mat& a, const cv::Mat& b,
                         const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                         const ReconstructionOptions& options, ReconstructionReport* report) {
  using Matcher = ReconstructionOptions::Matcher;
  Matcher matcher = options.matcher;
  report->matcher_reason = "requested";
  if (matcher == Matcher::kAuto) {
    const MatcherChoice choice = ChooseMatcher(left_pose, right_pose, camera);
    matcher = choice.matcher;
    report->matcher_reason = choice.reason;
  }
  PairMatchers matchers;
  if (matcher == Matcher::kSgbm || matcher == Matcher::kBoth) {
    std::string why;
    matchers.sgbm = RunRectifiedMatcher(left, right, left_pose, right_pose, camera, options, &why);
    if (!matchers.sgbm) {
      matcher = Matcher::kDis;
      report->matcher_reason += "; rectified path impossible (" + why + "): DIS";
    } else {
      if (!matchers.sgbm->disparity.unreliable_reason.empty())
        report->matcher_reason += "; rectified path: " + matchers.sgbm->disparity.unreliable_reason;
      report->min_disparity = matchers.sgbm->disparity.min_disparity;
      report->max_disparity = matchers.sgbm->disparity.max_disparity;
    }
  }
  if (matcher == Matcher::kDis || matcher == Matcher::kBoth)
    matchers.dis = FlowHypotheses(a, b, left_pose, right_pose, camera, options, report);
  report->matcher = matcher == Matcher::kDis ? "dis" : matcher == Matcher::kSgbm ? "sgbm" : "dis+sgbm";
  return matchers;
}

}  // namespace

std::string ToString(ReconstructionOptions::Matcher matcher) {
  using Matcher = ReconstructionOptions::Matcher;
  switch (matcher) {
    case Matcher::kAuto: return "auto";
    case Matcher::kDis: return "dis";
    case Matcher::kSgbm: return "sgbm";
    case Matcher::kBoth: return "both";
  }
  return "?";
}

ReconstructionOptions::Matcher ParseMatcher(const std::string& name) {
  using Matcher = ReconstructionOptions::Matcher;
  for (const Matcher m : {Matcher::kAuto, Matcher::kDis, Matcher::kSgbm, Matcher::kBoth})
    if (ToString(m) == name) return m;
  throw std::invalid_argument("unknown matcher \"" + name + "\" (auto, dis, sgbm or both)");
}

MatcherChoice ChooseMatcher(const Pose& left, const Pose& right, const PinholeCamera& camera) {
  using Matcher = ReconstructionOptions::Matcher;
  std::string why;
  if (!RectifyPair(left, right, camera, &why)) return {Matcher::kDis, "cannot rectify (" + why + "): DIS"};
  return {Matcher::kBoth, "rectifiable: both"};
}

ReconstructionResult ReconstructPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                     const Pose& right_pose, const PinholeCamera& camera,
                                     const ReconstructionOptions& options) {
  CheckPairInputs(left, right, left_pose, right_pose, camera, options);
  ReconstructionResult result;
  result.report.degenerate_reason = DegenerateGeometryReason(left_pose, right_pose, options);
  if (!result.report.degenerate_reason.empty()) return result;
  const cv::Mat a = ToMat(left), b = ToMat(right);
  for (const auto& [image, name] : {std::pair{a, "left"}, std::pair{b, "right"}}) {
    cv::Scalar mean, stddev;
    cv::meanStdDev(image, mean, stddev);
    if (stddev[0] < 1.0) {
      result.report.degenerate_reason = std::string(name) + " image has no texture (blank)";
      return result;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  const PairMatchers matchers = RunMatchers(left, right, a, b, left_pose, right_pose, camera, options, &result.report);
  const auto matches = SelectMatches(a, left, matchers, camera, options, &result.report);
  result.report.matched = matches.size();
  result.report.seconds_matching = SecondsSince(start);
  TriangulateMatches(camera, left_pose, right_pose, matches, options, &result);
  return result;
}

IntegrationReport IntegrateReconstruction(VoxelMap* map, const ReconstructionResult& result,
                                          const Pose& left_pose, const Pose& right_pose) {
  const Eigen::Vector3d origins[2] = {left_pose.position, right_pose.position};
  return map->Integrate(result.points, result.covariances, origins);
}

}  // namespace scenic
