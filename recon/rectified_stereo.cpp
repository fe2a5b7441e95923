#include "recon/rectified_stereo.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/option_check.h"
#include "recon/opencv_image.h"
#include "recon/pair_reconstruction.h"
#include "recon/photometric.h"

namespace scenic {
namespace {

// A rectified view may not look more than this far away from any corner of its original image:
// beyond, the image stretches without bound (and at 90 degrees part of it is behind the view).
constexpr double kMaxCornerAngle = 75.0 * M_PI / 180.0;

Eigen::Matrix3d Intrinsics(double fx, double fy, double cx, double cy) {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

// The centre of the bounding box of an image's corners turned into the rectified orientation
// (projected with focal `f` and a zero principal point), or nullopt when a corner is too oblique.
std::optional<Eigen::Vector2d> RotatedImageCentre(const Eigen::Matrix3d& camera_to_rectified, const PinholeCamera& camera,
                                                  double f) {
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  for (const double u : {0.0, double(camera.width - 1)})
    for (const double v : {0.0, double(camera.height - 1)}) {
      const Eigen::Vector3d ray = (camera_to_rectified * camera.PixelToRay(u, v)).normalized();
      if (!(ray.z() > std::cos(kMaxCornerAngle))) return std::nullopt;
      const Eigen::Vector2d x = f * ray.head<2>() / ray.z();
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
  return 0.5 * (lo + hi);
}

void Remap(const GrayImage& image, const Eigen::Matrix3d& camera_to_rectified, const PinholeCamera& camera,
           const Eigen::Matrix3d& rectified_k, const StereoRectification& r, cv::Mat* out) {
  const cv::Mat source = opencv::AsMat(image);
  cv::Mat map_x, map_y;
  cv::initUndistortRectifyMap(ToCv(Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy)), cv::noArray(),
                              ToCv(camera_to_rectified), ToCv(rectified_k), cv::Size(r.width, r.height), CV_32FC1,
                              map_x, map_y);
  cv::remap(source, *out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
}

}  // namespace

void SgbmOptions::Check() const {
  const OptionCheckFailure fail("SgbmOptions");
  if (block_size < 1 || block_size > 21 || block_size % 2 == 0) fail("block_size", block_size, "must be odd, in [1, 21]");
  if (max_disparities < 16 || max_disparities % 16 != 0) fail("max_disparities", max_disparities, "must be a positive multiple of 16");
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) fail("uniqueness_ratio", uniqueness_ratio, "must be in [0, 100]");
  if (left_right_max_diff < 0) fail("left_right_max_diff", left_right_max_diff, "must be >= 0");
  if (speckle_window < 0) fail("speckle_window", speckle_window, "must be >= 0");
  if (speckle_range < 0) fail("speckle_range", speckle_range, "must be >= 0");
  if (!(max_disparity_spread > 0)) fail("max_disparity_spread", max_disparity_spread, "must be positive");
}

std::optional<StereoRectification> RectifyPair(const Pose& left, const Pose& right, const PinholeCamera& camera,
                                               std::string* reason) {
  const Eigen::Vector3d baseline = right.position - left.position;
  if (!(baseline.norm() > 0)) {
    *reason = "zero baseline";
    return std::nullopt;
  }
  const Eigen::Vector3d x = baseline.normalized();
  const Eigen::Vector3d mean_axis = left.OpticalAxis() + right.OpticalAxis();
  const Eigen::Vector3d z_raw = mean_axis - mean_axis.dot(x) * x;
  if (!(z_raw.norm() > 1e-6)) {
    *reason = "the views look along the baseline";
    return std::nullopt;
  }
  const Eigen::Vector3d z = z_raw.normalized();
  StereoRectification r;
  r.rectified_rotation.col(0) = x;
  r.rectified_rotation.col(1) = z.cross(x);
  r.rectified_rotation.col(2) = z;
  r.focal = camera.fx;
  r.baseline = baseline.norm();
  r.width = camera.width;
  r.height = camera.height;
  const Eigen::Matrix3d to_left = r.rectified_rotation.transpose() * left.rotation.toRotationMatrix();
  const Eigen::Matrix3d to_right = r.rectified_rotation.transpose() * right.rotation.toRotationMatrix();
  const auto centre_left = RotatedImageCentre(to_left, camera, r.focal);
  const auto centre_right = RotatedImageCentre(to_right, camera, r.focal);
  if (!centre_left || !centre_right) {
    *reason = "an image corner is more than 75 degrees off the rectified view (epipole in or near the image)";
    return std::nullopt;
  }
  const double mid_x = 0.5 * (r.width - 1), mid_y = 0.5 * (r.height - 1);
  r.cx_left = mid_x - centre_left->x();
  r.cx_right = mid_x - centre_right->x();
  r.cy = mid_y - 0.5 * (centre_left->y() + centre_right->y());
  const Eigen::Matrix3d k_inverse = Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy).inverse();
  r.left_rotation = to_left;
  r.right_rotation = to_right;
  r.left_to_rectified = Intrinsics(r.focal, r.focal, r.cx_left, r.cy) * to_left * k_inverse;
  r.right_to_rectified = Intrinsics(r.focal, r.focal, r.cx_right, r.cy) * to_right * k_inverse;
  r.rectified_to_right = r.right_to_rectified.inverse();
  return r;
}

std::optional<double> DisparityImage::At(double x, double y, double max_spread) const {
  if (!(x >= 0 && y >= 0 && x <= width - 1 && y <= height - 1)) return std::nullopt;
  const int x0 = std::min(int(x), width - 2), y0 = std::min(int(y), height - 2);
  const double fx = x - x0, fy = y - y0;
  double lo = INFINITY, hi = -INFINITY, value = 0;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const float d = disparity[std::size_t(y0 + dy) * std::size_t(width) + std::size_t(x0 + dx)];
      if (!std::isfinite(d)) return std::nullopt;
      lo = std::min(lo, double(d));
      hi = std::max(hi, double(d));
      value += (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * d;
    }
  if (hi - lo > max_spread) return std::nullopt;
  return value;
}

namespace {

// SGBM over [min_disparity, min_disparity + span) (span a multiple of 16) for every left pixel;
// invalid pixels NaN. OpenCV only matches left columns whose whole search range lies inside the
// right image (none when the range is wider than the image, as for a verged pair before its range
// is known), so both images are placed on one wider black canvas: the left at column offset oL,
// the right at oR, with oR >= min + span - 1 (every left column then has its whole range) and
// oL >= oR - min (a non-negative canvas disparity d + oL - oR).
cv::Mat RunSgbm(const cv::Mat& a, const cv::Mat& b, int min_disparity, int span, const SgbmOptions& options) {
  const int right_offset = std::max(0, min_disparity + span - 1);
  const int left_offset = std::max(0, right_offset - min_disparity);
  const int canvas_width = std::max(left_offset, right_offset) + a.cols;
  cv::Mat left_canvas(a.rows, canvas_width, CV_8U, cv::Scalar(0)), right_canvas(a.rows, canvas_width, CV_8U, cv::Scalar(0));
  a.copyTo(left_canvas(cv::Rect(left_offset, 0, a.cols, a.rows)));
  b.copyTo(right_canvas(cv::Rect(right_offset, 0, b.cols, b.rows)));
  const int canvas_min = min_disparity + left_offset - right_offset;
  const int block = options.block_size;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(canvas_min, span, block, 8 * block * block,
                                                        32 * block * block, options.left_right_max_diff, 0,
                                                        options.uniqueness_ratio, options.speckle_window,
                                                        options.speckle_range, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat fixed_point, disparity(a.size(), CV_32F);
  sgbm->compute(left_canvas, right_canvas, fixed_point);
  const float shift = float(right_offset - left_offset);
  for (int y = 0; y < a.rows; ++y) {
    const short* in = fixed_point.ptr<short>(y) + left_offset;
    float* out = disparity.ptr<float>(y);
    // A disparity at either end of the range is a saturation (the true one may lie beyond): none.
    for (int x = 0; x < a.cols; ++x)
      // (OpenCV's invalid value, 16 (min - 1), is below the lower end and goes with it.)
      out[x] = in[x] > 16 * canvas_min + 16 && in[x] < 16 * (canvas_min + span - 2)
                   ? float(in[x]) / 16.0f + shift
                   : NAN;
  }
  return disparity;
}

constexpr double kCoarseMinZncc = 0.9;

int RoundUpTo16(double span) { return std::max(16, 16 * int(std::ceil(span / 16.0))); }

// The disparities of the scene when [lo, hi] is wider than the matcher may search: SGBM on the
// images reduced 4 times (pyramid), over all of [lo, hi], and the window of max_disparities (less
// a margin of two coarse pixels each side) that holds the most of what it found, at full scale.
// Percentiles of the coarse disparities (1st to 99th) were tried first: on the room's stereo grid
// (seed 1, 79 pairs searched) the median true disparity fell outside the searched window on 17,
// with this window rule and the reliability rule below on 5 of 70; wrong coarse matches had
// spread the percentiles. Returns nullopt when under
// kMinCoarseShare of the coarse pixels gave a correlating disparity: then the scene's range is
// unknown, and a full-scale pass over a guessed window gave only wrong points on the grid (pairs
// whose overlap is a strip at the image border, 100 % gross errors).
constexpr double kMinCoarseShare = 0.01;
std::optional<std::pair<double, double>> CoarseDisparityRange(const cv::Mat& a, const cv::Mat& b, double lo, double hi,
                                               const SgbmOptions& options) {
  constexpr int kLevels = 2;
  constexpr double kScale = 1 << kLevels;
  cv::Mat ca = a, cb = b;
  for (int level = 0; level < kLevels; ++level) {
    cv::pyrDown(ca, ca);
    cv::pyrDown(cb, cb);
  }
  const int coarse_min = int(std::floor(lo / kScale));
  const int coarse_span = RoundUpTo16(hi / kScale - coarse_min + 1);
  const cv::Mat coarse = RunSgbm(ca, cb, coarse_min, coarse_span, options);
  std::vector<int> histogram(std::size_t(coarse_span) + 1, 0);
  int found = 0;
  const GrayImage ga = opencv::ToGray(ca), gb = opencv::ToGray(cb);
  for (int y = 0; y < coarse.rows; ++y)
    for (int x = 0; x < coarse.cols; ++x) {
      const float d = coarse.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      // Only disparities whose patches correlate: SGBM also fills the part of the left view the
      // right one does not show, and there its disparities are noise that can outvote the scene.
      if (!(PatchZncc(ga, {double(x), double(y)}, gb, {x - double(d), double(y)}, 2) >= kCoarseMinZncc)) continue;
      ++histogram[std::size_t(std::clamp(int(std::lround(d)) - coarse_min, 0, coarse_span))];
      ++found;
    }
  if (found < kMinCoarseShare * coarse.rows * coarse.cols) return std::nullopt;
  const int window = std::max(1, int(options.max_disparities / kScale) - 4);
  const int best_start = DensestWindow(histogram, window);
  const double start = (coarse_min + best_start - 2) * kScale, end = (coarse_min + best_start + window + 1) * kScale;
  return std::pair{std::max(lo, start), std::min(hi, end)};
}

}  // namespace

int DensestWindow(const std::vector<int>& histogram, int window) {
  int best_start = 0, best_count = -1, count = 0;
  for (int i = 0; i < int(histogram.size()); ++i) {  // sliding window sum, ending at i
    count += histogram[std::size_t(i)];
    if (i >= window) count -= histogram[std::size_t(i - window)];
    if (count > best_count) {
      best_count = count;
      best_start = std::max(0, i - window + 1);
    }
  }
  return best_start;
}

DisparityImage ComputeRectifiedDisparity(const GrayImage& left, const GrayImage& right,
                                         const StereoRectification& r, const PinholeCamera& camera,
                                         double min_depth, double max_depth, const SgbmOptions& options) {
  options.Check();
  if (!(min_depth > 0 && max_depth > min_depth)) throw std::invalid_argument("ComputeRectifiedDisparity: need 0 < min_depth < max_depth");
  DisparityImage out;
  std::tie(out.rectified_left, out.rectified_right) = RectifyImages(left, right, r, camera);
  const cv::Mat a = opencv::AsMat(out.rectified_left), b = opencv::AsMat(out.rectified_right);
  auto [lo, hi] = r.DisparityRange(min_depth, max_depth);
  out.width = r.width;
  out.height = r.height;
  if (hi - lo > options.max_disparities) {
    const auto range = CoarseDisparityRange(a, b, lo, hi, options);
    if (!range) {
      out.disparity.assign(std::size_t(r.width) * std::size_t(r.height), NAN);
      out.unreliable_reason = "the coarse pass found no reliable disparities (overlap too small or too oblique)";
      return out;
    }
    std::tie(lo, hi) = *range;
  }
  const int min_disparity = int(std::floor(lo));
  const int span = std::min(options.max_disparities, RoundUpTo16(hi - min_disparity + 1));
  const cv::Mat disparity = RunSgbm(a, b, min_disparity, span, options);
  out.min_disparity = min_disparity;
  out.max_disparity = min_disparity + span - 1;
  out.disparity.assign(disparity.begin<float>(), disparity.end<float>());
  return out;
}

std::vector<std::uint8_t> NearDisparityEdges(const DisparityImage& image, double max_step, int radius,
                                             bool invalid_is_edge) {
  const int w = image.width, h = image.height;
  cv::Mat edge(h, w, CV_8U, cv::Scalar(0));
  const auto at = [&](int x, int y) { return image.disparity[std::size_t(y) * std::size_t(w) + std::size_t(x)]; };
  const auto step = [&](float a, float b) {
    const bool va = std::isfinite(a), vb = std::isfinite(b);
    if (va && vb) return std::abs(a - b) > max_step;
    return invalid_is_edge && va != vb;
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = at(x, y);
      if ((x + 1 < w && step(d, at(x + 1, y))) || (y + 1 < h && step(d, at(x, y + 1)))) {
        edge.at<std::uint8_t>(y, x) = 1;
        if (x + 1 < w) edge.at<std::uint8_t>(y, x + 1) = 1;
        if (y + 1 < h) edge.at<std::uint8_t>(y + 1, x) = 1;
      }
    }
  cv::Mat near;
  cv::dilate(edge, near, cv::Mat::ones(2 * radius + 1, 2 * radius + 1, CV_8U));
  return std::vector<std::uint8_t>(near.datastart, near.dataend);
}

std::pair<GrayImage, GrayImage> RectifyImages(const GrayImage& left, const GrayImage& right,
                                              const StereoRectification& r, const PinholeCamera& camera) {
  cv::Mat a, b;
  Remap(left, r.left_rotation, camera, Intrinsics(r.focal, r.focal, r.cx_left, r.cy), r, &a);
  Remap(right, r.right_rotation, camera, Intrinsics(r.focal, r.focal, r.cx_right, r.cy), r, &b);
  return {opencv::ToGray(a), opencv::ToGray(b)};
}

std::optional<RectifiedMatch> MatchThroughDisparity(const StereoRectification& r, const DisparityImage& disparity,
                                                    const Eigen::Vector2d& p, double max_spread) {
  const Eigen::Vector3d rl = r.left_to_rectified * Eigen::Vector3d(p.x(), p.y(), 1.0);
  if (!(rl.z() > 0)) return std::nullopt;
  RectifiedMatch match;
  match.left_rectified = rl.head<2>() / rl.z();
  const std::optional<double> d = disparity.At(match.left_rectified.x(), match.left_rectified.y(), max_spread);
  if (!d) return std::nullopt;
  match.right_rectified = match.left_rectified - Eigen::Vector2d(*d, 0.0);
  const Eigen::Vector3d original = r.rectified_to_right * Eigen::Vector3d(match.right_rectified.x(), match.right_rectified.y(), 1.0);
  if (!(original.z() > 0)) return std::nullopt;
  match.right = original.head<2>() / original.z();
  return match;
}

}  // namespace scenic
