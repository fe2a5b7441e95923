#include "recon/pair_matching.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <tbb/parallel_for.h>

#include "recon/opencv_image.h"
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
    hypothesis.matched = opencv::ToGray(b_matched);
    dis->calc(a, b_matched, hypothesis.forward);
    dis->calc(b_matched, a, hypothesis.backward);
  }
  return hypotheses;
}

enum class MatchStatus { kMatched, kOutOfImage, kRejected, kPhotometric, kOcclusionEdge, kNotSearched };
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
  if (!q) {
    // Searched and refused (no consistent disparity), or never searched: outside the rectified
    // view, or a pair whose coarse pass found no disparities.
    const Eigen::Vector3d r = sgbm.rectification.left_to_rectified * Eigen::Vector3d(p.x(), p.y(), 1.0);
    const double x = r.x() / r.z(), y = r.y() / r.z();
    const bool searched = sgbm.disparity.unreliable_reason.empty() && r.z() > 0 && x >= 0 && y >= 0 &&
                          x <= sgbm.disparity.width - 1 && y <= sgbm.disparity.height - 1;
    return {searched ? MatchStatus::kRejected : MatchStatus::kNotSearched, p};
  }
  if (!InsideImage(q->right, left)) return {MatchStatus::kOutOfImage, q->right};
  if (!sgbm.near_edge.empty()) {
    const int x = int(std::lround(q->left_rectified.x())), y = int(std::lround(q->left_rectified.y()));
    if (sgbm.near_edge[std::size_t(y) * std::size_t(sgbm.disparity.width) + std::size_t(x)]) return {MatchStatus::kOcclusionEdge, q->right};
  }
  if (!Correlates(sgbm.disparity.rectified_left, q->left_rectified, sgbm.disparity.rectified_right, q->right_rectified, options))
    return {MatchStatus::kPhotometric, q->right};
  return {MatchStatus::kMatched, q->right};
}


// The plane sweep's match of grid pixel p (its depth projected into the right image), or nullopt
// with the reason counted.
std::optional<Eigen::Vector2d> SweepPixel(const PairMatchers& matchers, const Eigen::Vector2d& p, const GrayImage& left,
                                          ReconstructionReport* report) {
  const PlaneSweep& sweep = *matchers.sweep;
  const long k = sweep.Index(p);
  if (k < 0) throw std::logic_error("SweepPixel: pixel off the sweep's grid");
  switch (sweep.status[std::size_t(k)]) {
    case SweepStatus::kMatched: break;
    case SweepStatus::kOutOfImage: ++report->rejected_out_of_image; return std::nullopt;
    case SweepStatus::kNoMatch: ++report->rejected_photometric; return std::nullopt;
    case SweepStatus::kOcclusionEdge: ++report->rejected_occlusion_edge; return std::nullopt;
    case SweepStatus::kAmbiguous: ++report->rejected_ambiguous; return std::nullopt;
    case SweepStatus::kAtRangeEnd: ++report->rejected_no_disparity; return std::nullopt;
    case SweepStatus::kInconsistent: ++report->rejected_forward_backward; return std::nullopt;
    case SweepStatus::kFamiliesDisagree: ++report->rejected_disagreement; return std::nullopt;
  }
  const Eigen::Vector3d world =
      matchers.left_pose.CameraToWorld(double(sweep.depth[std::size_t(k)]) * matchers.camera.PixelToRay(p.x(), p.y()));
  const Eigen::Vector3d in_right = matchers.right_pose.WorldToCamera(world);
  const Eigen::Vector2d q = in_right.z() > 0 ? matchers.camera.Project(in_right) : Eigen::Vector2d(-1, -1);
  if (!InsideImage(q, left)) {
    ++report->rejected_out_of_image;
    return std::nullopt;
  }
  return q;
}

// The match p -> q (original pixels) in the check's rectified views, through UniqueAlongRow.
bool UniqueOnEpipolarLine(const EpipolarCheck& check, const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                          const ReconstructionOptions& options) {
  if (options.min_zncc <= -1) return true;  // the photometric check is off, and with it this one
  const Eigen::Vector3d l = check.rectification.left_to_rectified * Eigen::Vector3d(p.x(), p.y(), 1.0);
  const Eigen::Vector3d r = check.rectification.right_to_rectified * Eigen::Vector3d(q.x(), q.y(), 1.0);
  if (!(l.z() > 0 && r.z() > 0)) return false;
  const Eigen::Vector2d pl = l.head<2>() / l.z();
  const double disparity = pl.x() - r.x() / r.z();
  // A DIS match outside the searched range is compared with that range as well.
  return UniqueAlongRow(check.left, check.right, pl, disparity, std::min(check.min_disparity, disparity - 1),
                        std::max(check.max_disparity, disparity + 1), options.zncc_radius, options.min_zncc);
}

// One sampled pixel through the matchers: the match kept, or nullopt with the report counted.
std::optional<Eigen::Vector2d> MatchPixel(const PairMatchers& matchers, const Eigen::Vector2d& p, const GrayImage& left,
                                          const ReconstructionOptions& options, ReconstructionReport* report) {
  if (matchers.sweep) return SweepPixel(matchers, p, left, report);
  const bool use_dis = !matchers.dis.empty(), use_sgbm = matchers.sgbm.has_value();
  const PixelMatch dis = use_dis ? DisMatch(matchers.dis, p, left, options) : PixelMatch{};
  const PixelMatch sgbm = use_sgbm ? SgbmMatch(*matchers.sgbm, p, left, options) : PixelMatch{};
  // An occlusion boundary is the scene's, not the matcher's: DIS is no more right there.
  if (use_sgbm && sgbm.status == MatchStatus::kOcclusionEdge) {
    ++report->rejected_occlusion_edge;
    return std::nullopt;
  }
  const bool dis_ok = use_dis && dis.status == MatchStatus::kMatched;
  const bool sgbm_ok = use_sgbm && sgbm.status == MatchStatus::kMatched;
  // Where the rectified path searched and found no consistent disparity, DIS is not asked, unless
  // the rectified path failed on the pair as a whole (min_rectified_share): DIS's matches there
  // were most of kBoth's confident gross errors on Aloe (0.30 % of the points against 0.08 %;
  // the rectified path gave 85 % of its textured pixels a disparity). Refusing them on every pair
  // cost the room's stereo grid (seed 2, one pair per cell) 14.1 k -> 11.9 k median points and
  // 10 of 90 cells where DIS alone keeps over 10 % more; per pair as here: 14.1 k, 3 of 90 cells,
  // still 0.00 % beyond 4 sigma; with the share over the sampled pixels (SampledShareWithDisparity)
  // 2 of 90 (the room's 0.05 and 0.6 m at 45 deg and 1.2 m, where auto runs the sweep).
  if (use_sgbm && sgbm.status == MatchStatus::kRejected && matchers.sgbm->sampled_share >= options.min_rectified_share) {
    ++report->rejected_no_disparity;
    return std::nullopt;
  }
  if (dis_ok && sgbm_ok && (dis.right - sgbm.right).norm() > options.max_matcher_disagreement) {
    ++report->rejected_disagreement;
    return std::nullopt;
  }
  if (dis_ok || sgbm_ok) return sgbm_ok ? sgbm.right : dis.right;  // uniqueness: later (UniqueMatch)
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

// The share of the textured pixels the image path samples (SelectMatches' grid on the left image,
// `left_gradient` its GradientMagnitude) that the rectified path gives a disparity
// (MatchThroughDisparity); a pixel outside the rectified view counts as given none. Taken over the
// rectified view's own textured pixels instead, the share weighs the view's regions by the
// rectification's scale, not by the pixels asked (the case: RoomPairTest in
// pair_reconstruction_test).
double SampledShareWithDisparity(const std::vector<float>& left_gradient, int width, int height,
                                 const RectifiedMatcher& matcher, int stride, const ReconstructionOptions& options) {
  std::size_t textured = 0, given = 0;
  for (int v = stride / 2; v < height; v += stride)
    for (int u = stride / 2; u < width; u += stride) {
      if (left_gradient[std::size_t(v) * std::size_t(width) + std::size_t(u)] < options.min_gradient) continue;
      ++textured;
      given += MatchThroughDisparity(matcher.rectification, matcher.disparity, Eigen::Vector2d(u, v),
                                     options.sgbm.max_disparity_spread)
                   .has_value();
    }
  return textured ? double(given) / double(textured) : 0;
}

// The depths the rectified path searches: the camera's [near, far], far cut to max_range, and
// cut to the map's known depths (widened by their margin) when the caller gave them.
std::pair<double, double> SearchedDepths(const PinholeCamera& camera, const ReconstructionOptions& options) {
  double near = std::max(camera.near, 1e-3), far = options.max_range > 0 ? std::min(options.max_range, camera.far) : camera.far;
  if (options.known_max_depth > 0) {
    near = std::max(near, options.known_min_depth / options.known_depth_margin);
    far = std::min(far, options.known_max_depth * options.known_depth_margin);
  }
  return {near, far};
}

// The rectified path's disparities over the camera's [near, far], or nullopt with the reason.
std::optional<RectifiedMatcher> RunRectifiedMatcher(const GrayImage& left, const GrayImage& right,
                                                    const std::vector<float>& left_gradient, const Pose& left_pose,
                                                    const Pose& right_pose, const PinholeCamera& camera,
                                                    const ReconstructionOptions& options, std::string* reason) {
  auto rectification = RectifyPair(left_pose, right_pose, camera, reason);
  if (!rectification) return std::nullopt;
  const auto [min_depth, max_depth] = SearchedDepths(camera, options);
  if (!(max_depth > min_depth)) {
    *reason = "no depths to search (max_range, or the map's known depths, outside the camera's [near, far])";
    return std::nullopt;
  }
  RectifiedMatcher matcher{*rectification, ComputeRectifiedDisparity(left, right, *rectification, camera, min_depth,
                                                                     max_depth, options.sgbm), {}};
  matcher.sampled_share = SampledShareWithDisparity(left_gradient, left.width, left.height, matcher,
                                                    SamplingStride(camera, options.point_budget), options);
  if (options.occlusion_edge_radius > 0)
    matcher.near_edge = NearDisparityEdges(matcher.disparity, options.occlusion_edge_step, options.occlusion_edge_radius,
                                           options.occlusion_edge_at_invalid);
  return matcher;
}

// The plane sweep over the searched depths on SelectMatches' grid, or nullopt (and the report
// says why) when there are no depths to search.
std::optional<PlaneSweep> RunPlaneSweep(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                        const Pose& right_pose, const PinholeCamera& camera,
                                        const ReconstructionOptions& options, ReconstructionReport* report) {
  const auto [min_depth, max_depth] = SearchedDepths(camera, options);
  if (!(max_depth > min_depth)) {
    report->matcher_reason += "; plane sweep impossible (no depths to search): DIS";
    return std::nullopt;
  }
  SweepRules rules;
  rules.radius = options.zncc_radius;
  rules.min_zncc = options.min_zncc;
  rules.occlusion_edge_radius = options.occlusion_edge_radius > 0 ? options.sweep.occlusion_edge_radius : 0;
  rules.invalid_edge_radius = options.occlusion_edge_radius;
  rules.occlusion_edge_step = options.occlusion_edge_step;
  rules.occlusion_edge_at_invalid = options.occlusion_edge_at_invalid;
  PlaneSweepOptions sweep_options = options.sweep;
  if (sweep_options.enough_matches == 0) sweep_options.enough_matches = options.point_budget;
  PlaneSweep sweep = SweepPair(left, right, left_pose, right_pose, camera, min_depth, max_depth,
                               SamplingStride(camera, options.point_budget), rules, sweep_options);
  report->sweep_planes = int(sweep.inverse_distances.size());
  report->sweep_plane_step = sweep.largest_step;
  report->sweep_families = sweep.families;
  if (!sweep.coarse_reason.empty()) report->matcher_reason += "; plane sweep: " + sweep.coarse_reason;
  report->searched_known_depths = options.known_max_depth > 0;
  return sweep;
}

// The rectified views of the uniqueness check: the rectified path's, or made for DIS alone when
// the pair can be rectified (nullopt when it cannot: an epipole in or near the image).
std::optional<EpipolarCheck> MakeEpipolarCheck(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                               const Pose& right_pose, const PinholeCamera& camera,
                                               const ReconstructionOptions& options, const PairMatchers& matchers) {
  EpipolarCheck check;
  if (matchers.sgbm) {
    check.rectification = matchers.sgbm->rectification;
    check.left = matchers.sgbm->disparity.rectified_left;
    check.right = matchers.sgbm->disparity.rectified_right;
  } else {
    std::string why;
    auto rectification = RectifyPair(left_pose, right_pose, camera, &why);
    if (!rectification) return std::nullopt;
    check.rectification = *rectification;
    std::tie(check.left, check.right) = RectifyImages(left, right, *rectification, camera);
  }
  if (matchers.sgbm && matchers.sgbm->disparity.max_disparity > matchers.sgbm->disparity.min_disparity) {
    check.min_disparity = matchers.sgbm->disparity.min_disparity;
    check.max_disparity = matchers.sgbm->disparity.max_disparity;
  } else {
    const auto [min_depth, max_depth] = SearchedDepths(camera, options);
    std::tie(check.min_disparity, check.max_disparity) = check.rectification.DisparityRange(min_depth, max_depth);
  }
  return check;
}

// The counters of the matching rules, summed over rows matched apart.
void AddMatchingCounts(const ReconstructionReport& row, ReconstructionReport* report) {
  report->pixels_sampled += row.pixels_sampled;
  report->rejected_low_texture += row.rejected_low_texture;
  report->rejected_forward_backward += row.rejected_forward_backward;
  report->rejected_out_of_image += row.rejected_out_of_image;
  report->rejected_no_disparity += row.rejected_no_disparity;
  report->rejected_disagreement += row.rejected_disagreement;
  report->rejected_photometric += row.rejected_photometric;
  report->rejected_occlusion_edge += row.rejected_occlusion_edge;
  report->rejected_ambiguous += row.rejected_ambiguous;
}

}  // namespace

std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> SelectMatches(const GrayImage& left,
                                                                       const PairMatchers& matchers,
                                                                       const PinholeCamera& camera,
                                                                       const ReconstructionOptions& options,
                                                                       ReconstructionReport* report) {
  const std::vector<float>& gradient = matchers.left_gradient;
  const int stride = SamplingStride(camera, options.point_budget);
  using Matches = std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>;
  // Rows are matched in parallel (the photometric check is most of the time) and
  // joined in row order: the matches and counts are those of one pass over the rows.
  const int rows = (left.height - stride / 2 + stride - 1) / stride;
  std::vector<Matches> row_matches(std::size_t(std::max(rows, 0)));
  std::vector<ReconstructionReport> row_reports(row_matches.size());
  tbb::parallel_for(0, int(row_matches.size()), [&](int row) {
    const int v = stride / 2 + row * stride;
    ReconstructionReport& counts = row_reports[std::size_t(row)];
    for (int u = stride / 2; u < left.width; u += stride) {
      ++counts.pixels_sampled;
      if (gradient[std::size_t(v) * std::size_t(left.width) + std::size_t(u)] < options.min_gradient) {
        ++counts.rejected_low_texture;
        continue;
      }
      const Eigen::Vector2d p(u, v);
      if (const auto q = MatchPixel(matchers, p, left, options, &counts)) row_matches[std::size_t(row)].emplace_back(p, *q);
    }
  });
  Matches matches;
  for (std::size_t row = 0; row < row_matches.size(); ++row) {
    AddMatchingCounts(row_reports[row], report);
    matches.insert(matches.end(), row_matches[row].begin(), row_matches[row].end());
  }
  return matches;
}

bool UniqueMatch(const PairMatchers& matchers, const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                 const ReconstructionOptions& options) {
  return !matchers.epipolar || UniqueOnEpipolarLine(*matchers.epipolar, p, q, options);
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
  matchers.camera = camera;
  matchers.left_pose = left_pose;
  matchers.right_pose = right_pose;
  matchers.left_gradient = GradientMagnitude(left);
  if (matcher == Matcher::kSgbm || matcher == Matcher::kBoth) {
    std::string why;
    matchers.sgbm = RunRectifiedMatcher(left, right, matchers.left_gradient, left_pose, right_pose, camera, options, &why);
    if (!matchers.sgbm) {
      matcher = Matcher::kDis;
      report->matcher_reason += "; rectified path impossible (" + why + "): DIS";
    } else {
      if (!matchers.sgbm->disparity.unreliable_reason.empty())
        report->matcher_reason += "; rectified path: " + matchers.sgbm->disparity.unreliable_reason;
      report->min_disparity = matchers.sgbm->disparity.min_disparity;
      report->max_disparity = matchers.sgbm->disparity.max_disparity;
      report->rectified_share = matchers.sgbm->sampled_share;
      report->searched_known_depths = options.known_max_depth > 0;
      if (report->searched_known_depths) {
        const auto [near, far] = SearchedDepths(camera, options);
        std::ostringstream known;
        known << "; depths from the map: " << near << " to " << far << " m";
        report->matcher_reason += known.str();
      }
    }
  }
  if (matcher == Matcher::kSweep) {
    matchers.sweep = RunPlaneSweep(left, right, left_pose, right_pose, camera, options, report);
    if (!matchers.sweep) matcher = Matcher::kDis;
  }
  if (matcher == Matcher::kDis || matcher == Matcher::kBoth)
    matchers.dis = FlowHypotheses(a, b, left_pose, right_pose, camera, options, report);
  if (options.require_unique_match && !matchers.sweep) matchers.epipolar = MakeEpipolarCheck(left, right, left_pose, right_pose, camera, options, matchers);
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
    case Matcher::kSweep: return "sweep";
  }
  return "?";
}

ReconstructionOptions::Matcher ParseMatcher(const std::string& name) {
  using Matcher = ReconstructionOptions::Matcher;
  for (const Matcher m : {Matcher::kAuto, Matcher::kDis, Matcher::kSgbm, Matcher::kBoth, Matcher::kSweep})
    if (ToString(m) == name) return m;
  throw std::invalid_argument("unknown matcher \"" + name + "\" (auto, dis, sgbm, both or sweep)");
}

MatcherChoice ChooseMatcher(const Pose& left, const Pose& right, const PinholeCamera& camera) {
  using Matcher = ReconstructionOptions::Matcher;
  std::string why;
  if (!RectifyPair(left, right, camera, &why)) return {Matcher::kSweep, "cannot rectify (" + why + "): plane sweep"};
  return {Matcher::kBoth, "rectifiable: both"};
}

}  // namespace scenic
