// The rectified stereo path of the pair reconstruction: both views turned into one orientation
// whose x axis is the baseline (epipolar lines become image rows), OpenCV's semi-global matcher on
// the rectified pair with OpenCV's left-right check, and each disparity mapped back to a pixel
// pair of the original images. The interface is free of OpenCV types, as the rest of recon/.
//
// Why our own rectifying rotation and not cv::stereoRectify: stereoRectify aligns the rectified
// rows with the dominant axis of the baseline in the first camera, so a pair one above the other
// comes out rectified in columns and a right camera to the left of the left one gives negative
// disparities; the rotation below (Fusiello, Trucco & Verri 2000) always puts the right camera at
// +x, so one matcher call serves every pair. The resampling is OpenCV's
// (initUndistortRectifyMap with no distortion, remap). Each rectified view keeps its own principal
// point, chosen so that the part of its original image in front of it is centred: for a verged
// pair this keeps the overlap in the frame where a shared principal point would push it out.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "recon/gray_image.h"

namespace scenic {

struct SgbmOptions {
  int block_size = 5;             // odd, matched block side in pixels
  int max_disparities = 256;      // disparities searched (multiple of 16): the near end of [near, far] is cut
  int uniqueness_ratio = 10;      // percent margin of the best cost over the second best
  int left_right_max_diff = 1;    // pixels: OpenCV's left-right consistency check (disp12MaxDiff)
  int speckle_window = 100;       // pixels: blobs of disparities smaller than this are removed
  int speckle_range = 2;          // disparity difference (pixels) inside one blob
  double max_disparity_spread = 1.0;  // pixels: the four disparities around a sampled point must agree
  void Check() const;             // throws std::invalid_argument naming the field
};

// Two pinhole views turned to one orientation (x along the baseline, z the mean of the two optical
// axes made orthogonal to it) with the same focal length and row of principal point.
struct StereoRectification {
  Eigen::Matrix3d left_to_rectified = Eigen::Matrix3d::Identity();   // original pixel -> rectified pixel
  Eigen::Matrix3d right_to_rectified = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d rectified_to_right = Eigen::Matrix3d::Identity();  // its inverse (once per pair, not per pixel)
  Eigen::Matrix3d rectified_rotation = Eigen::Matrix3d::Identity();  // rectified camera axes in the world (columns)
  Eigen::Matrix3d left_rotation = Eigen::Matrix3d::Identity();   // left camera frame -> rectified frame
  Eigen::Matrix3d right_rotation = Eigen::Matrix3d::Identity();
  double focal = 0;     // rectified pixels
  double baseline = 0;  // metres, > 0
  double cx_left = 0, cx_right = 0, cy = 0;
  int width = 0, height = 0;
  // Disparity x_left - x_right of a point at depth z (along the rectified optical axis).
  double DisparityAtDepth(double z) const { return focal * baseline / z + (cx_left - cx_right); }
  double DepthAtDisparity(double d) const { return focal * baseline / (d - (cx_left - cx_right)); }
  // The disparities of depths [min_depth, max_depth] whose right pixel can lie in the right view
  // (a disparity beyond the image width cannot): {low, high}.
  std::pair<double, double> DisparityRange(double min_depth, double max_depth) const {
    return {std::max(DisparityAtDepth(max_depth), -double(width - 1)), std::min(DisparityAtDepth(min_depth), double(width - 1))};
  }
};

// The rectification of a pair, or nullopt with `reason` set when a view cannot be turned into the
// common orientation (part of its image would be behind the rectified camera: an epipole in or
// near the image, e.g. motion along the optical axis) or the baseline is zero.
std::optional<StereoRectification> RectifyPair(const Pose& left, const Pose& right, const PinholeCamera& camera,
                                               std::string* reason);

// A dense disparity image on the rectified left view (NaN where the matcher gave none).
struct DisparityImage {
  int width = 0, height = 0;
  std::vector<float> disparity;
  double min_disparity = 0, max_disparity = 0;  // the range searched
  GrayImage rectified_left, rectified_right;     // the images matched (for the photometric check)
  std::string unreliable_reason;                 // non-empty: no disparities, and why
  // Bilinear disparity at a rectified left pixel when the four neighbours are valid and within
  // `max_spread` of each other (a sample across a depth edge is no sample).
  std::optional<double> At(double x, double y, double max_spread) const;
};

// Both images resampled into the rectified views (OpenCV remap, bilinear, black outside).
std::pair<GrayImage, GrayImage> RectifyImages(const GrayImage& left, const GrayImage& right,
                                              const StereoRectification& rectification, const PinholeCamera& camera);

// The first bin of the `window` consecutive bins of a histogram holding the most (the first such
// window on ties): the coarse passes' choice of the range to search at full scale.
int DensestWindow(const std::vector<int>& histogram, int window);

// Rectifies both images and runs cv::StereoSGBM (3-way mode) over the disparities of depths
// [min_depth, max_depth]. When that range is wider than options.max_disparities, a coarse pass
// (images reduced 4 times) finds the window of the scene's disparities first; when it finds none
// reliably, every disparity is NaN and `unreliable_reason` says why. Disparities at either end of
// the searched range are dropped (saturated: the true one may lie beyond).
DisparityImage ComputeRectifiedDisparity(const GrayImage& left, const GrayImage& right,
                                         const StereoRectification& rectification, const PinholeCamera& camera,
                                         double min_depth, double max_depth, const SgbmOptions& options);

// The occlusion-boundary mask of a disparity image (1 = near an edge): pixels within `radius`
// (a square) of two neighbours whose disparities differ by more than `max_step` pixels, or, with
// `invalid_is_edge`, of a valid pixel next to one without a disparity. Semi-global matching
// carries the nearer surface's disparity a few pixels into the farther one beside it ("fattening"),
// and the patches there correlate (they mostly hold the nearer surface): on Middlebury's Aloe (the
// real-pairs test) 205 of the rectified path's 224 gross errors lay within 7 pixels of a true
// depth edge, at the disparity of the surface across it.
std::vector<std::uint8_t> NearDisparityEdges(const DisparityImage& disparity, double max_step, int radius,
                                             bool invalid_is_edge);

// A match through the disparity image: the left and right pixels in the rectified views and in
// the original right image.
struct RectifiedMatch {
  Eigen::Vector2d left_rectified, right_rectified, right;
};

// The match of left original pixel `p` through the disparity image, or nullopt when p falls
// outside the rectified view or has no valid disparity there.
std::optional<RectifiedMatch> MatchThroughDisparity(const StereoRectification& rectification,
                                                     const DisparityImage& disparity, const Eigen::Vector2d& p,
                                                     double max_spread);

}  // namespace scenic
