// The matching half of the pair reconstruction (internal to recon/: it holds OpenCV types):
// DIS's pre-warp hypotheses, the rectified path's disparities, and the per-pixel rules that turn
// them into correspondences (forward-backward, disparity, photometric check, agreement of both).
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "recon/pair_reconstruction.h"
#include "recon/plane_sweep.h"
#include "recon/rectified_stereo.h"

namespace scenic::pair_matching {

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

// The rectified path: its rectification and disparities.
struct RectifiedMatcher {
  StereoRectification rectification;
  DisparityImage disparity;
  std::vector<std::uint8_t> near_edge;  // NearDisparityEdges of the disparities (empty: rule off)
  double sampled_share = 0;  // the share of the sampled textured left pixels given a disparity (SampledShareWithDisparity)
};

// The rectified views in which every match's uniqueness along its epipolar line is checked
// (UniqueAlongRow), over the disparities the rectified path searched (or, where it did not search,
// those of the camera's [near, far] inside the image).
struct EpipolarCheck {
  StereoRectification rectification;
  GrayImage left, right;
  double min_disparity = 0, max_disparity = 0;
};

// The matchers that ran for a pair (any may be absent), and the uniqueness check where the
// pair can be rectified.
struct PairMatchers {
  std::vector<Hypothesis> dis;
  std::optional<RectifiedMatcher> sgbm;
  std::optional<PlaneSweep> sweep;  // on the sampling grid of SelectMatches
  PinholeCamera camera;             // the sweep's depths to right pixels
  Pose left_pose, right_pose;
  std::optional<EpipolarCheck> epipolar;
  std::vector<float> left_gradient;  // GradientMagnitude(left): SelectMatches' texture test and the rectified share
};

// The matchers the options (or, for kAuto, the pair's geometry) ask for, run on the pair (a, b
// wrap left and right). A rectified path that cannot run falls back to DIS; the report says so.
PairMatchers RunMatchers(const GrayImage& left, const GrayImage& right, const cv::Mat& a, const cv::Mat& b,
                         const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                         const ReconstructionOptions& options, ReconstructionReport* report);

// The matches that pass the texture, image-bounds and matcher rules, on a pixel grid subsampled
// to about twice the point budget (some are rejected later). The uniqueness along the epipolar
// line is not checked here: it is the dearest rule (~3 us a match), so the point budget runs it
// only on the matches it would keep (UniqueMatch, TriangulateMatches' late check).
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> SelectMatches(const GrayImage& left,
                                                                       const PairMatchers& matchers,
                                                                       const PinholeCamera& camera,
                                                                       const ReconstructionOptions& options,
                                                                       ReconstructionReport* report);

// Whether the match p -> q is the only place on its epipolar line where the patches correlate
// (UniqueAlongRow in the check's rectified views); true where the pair has no check (it cannot be
// rectified, the plane sweep ran, or require_unique_match is off). Thread safe.
bool UniqueMatch(const PairMatchers& matchers, const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                 const ReconstructionOptions& options);

}  // namespace scenic::pair_matching
