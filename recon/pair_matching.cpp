#include "recon/pair_matching.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "recon/photometric.h"

namespace scenic {
namespace pair_matching {
namespace {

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
    hypotheses.push_back({PrewarpHomography(left_pose, right_pose, camera, 0.0), true, {}, {}, {}});
    if (options.prewarp == ReconstructionOptions::Prewarp::kFixationPlane) {
      const double fixation_depth = FixationDepth(left_pose, right_pose, camera);
      report->prewarp_depth = fixation_depth;
      if (fixation_depth > 0) hypotheses.push_back({PrewarpHomography(left_pose, right_pose, camera, fixation_depth), true, {}, {}, {}});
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


PixelMatch SgbmMatch(const RectifiedMatcher& sgbm, const Eigen::Vector2d& p, const GrayImage& left,
                     const ReconstructionOptions& options) {
  const auto q = MatchThroughDisparity(sgbm.rectification, sgbm.disparity, p, options.sgbm.max_disparity_spread);
  if (!q) return {MatchStatus::kRejected, p};
  if (!InsideImage(q->right, left)) return {MatchStatus::kOutOfImage, q->right};
  if (!Correlates(sgbm.disparity.rectified_left, q->left_rectified, sgbm.disparity.rectified_right, q->right_rectified, options))
    return {MatchStatus::kPhotometric, q->right};
  return {MatchStatus::kMatched, q->right};
}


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

}  // namespace

std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> SelectMatches(const GrayImage& left,
                                                                       const PairMatchers& matchers,
                                                                       const PinholeCamera& camera,
                                                                       const ReconstructionOptions& options,
                                                                       ReconstructionReport* report) {
  const std::vector<float> gradient = GradientMagnitude(left);
  const int stride = SamplingStride(camera, options.point_budget);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> matches;
  for (int v = stride / 2; v < left.height; v += stride) {
    for (int u = stride / 2; u < left.width; u += stride) {
      ++report->pixels_sampled;
      if (gradient[std::size_t(v) * std::size_t(left.width) + std::size_t(u)] < options.min_gradient) {
        ++report->rejected_low_texture;
        continue;
      }
      const Eigen::Vector2d p(u, v);
      if (const auto q = MatchPixel(matchers, p, left, options, report)) matches.emplace_back(p, *q);
    }
  }
  return matches;
}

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
  report->matcher = ToString(matcher);
  return matchers;
}

}  // namespace pair_matching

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

}  // namespace scenic
