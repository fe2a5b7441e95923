#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <optional>
#include <string>
#include <tuple>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "geometry/option_check.h"
#include "recon/opencv_image.h"
#include "recon/pair_reconstruction.h"
#include "recon/rectified_stereo.h"

namespace scenic {
namespace {

constexpr double kFlatVariance = 1e-6;  // gray levels^2, as PatchZncc
constexpr int kBandGridRows = 32;       // grid rows matched by one task (the window's margin is re-warped per band)

// ZNCC from window sums (n samples): NaN when either window is flat.
double ZnccFromSums(double n, double sa, double saa, double sb, double sbb, double sab) {
  const double var_a = saa - sa * sa / n, var_b = sbb - sb * sb / n;
  if (!(var_a > kFlatVariance * n && var_b > kFlatVariance * n)) return NAN;
  return (sab - sa * sb / n) / std::sqrt(var_a * var_b);
}

// The x interval [lo, hi] of left row y whose pixels the homography takes inside the right image
// and in front of its camera: each condition is linear in x for a fixed row (the image of a row
// is a line, the image a convex set), so the interval is the intersection of five half-lines.
struct Interval {
  double lo, hi;
};
Interval InsideInterval(const Eigen::Matrix3d& h, double y, int width, int height) {
  Interval in{0, double(width - 1)};
  const auto require = [&](double a, double b) {  // a x + b >= 0
    if (a > 0) in.lo = std::max(in.lo, -b / a);
    else if (a < 0) in.hi = std::min(in.hi, -b / a);
    else if (b < 0) in = {1, 0};
  };
  const double x0 = h(0, 1) * y + h(0, 2), y0 = h(1, 1) * y + h(1, 2), w0 = h(2, 1) * y + h(2, 2);
  require(h(2, 0), w0 - 1e-12);  // in front of the right camera
  require(h(0, 0), x0);          // X / w >= 0
  require((width - 1) * h(2, 0) - h(0, 0), (width - 1) * w0 - x0);
  require(h(1, 0), y0);
  require((height - 1) * h(2, 0) - h(1, 0), (height - 1) * w0 - y0);
  return in;
}

// Sum of a window [x0, x1] x [y0, y1] (inclusive) from an integral image (CV_64F).
double WindowSum(const cv::Mat& integral, int x0, int y0, int x1, int y1) {
  const double* top = integral.ptr<double>(y0);
  const double* bottom = integral.ptr<double>(y1 + 1);
  return bottom[x1 + 1] - bottom[x0] - top[x1 + 1] + top[x0];
}

struct Grid {
  int stride, columns, rows, radius;
  int U(int i) const { return stride / 2 + i * stride; }
  int V(int j) const { return stride / 2 + j * stride; }
};

// The left window's sums per grid pixel (NaN where the window leaves the left image).
struct LeftWindows {
  std::vector<double> sum, sum_sq;
};
LeftWindows LeftWindowSums(const cv::Mat& left, const Grid& g) {
  cv::Mat sum, sq;
  cv::integral(left, sum, sq, CV_64F, CV_64F);
  LeftWindows w{std::vector<double>(std::size_t(g.columns) * std::size_t(g.rows), NAN), {}};
  w.sum_sq = w.sum;
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.columns; ++i) {
      const int u = g.U(i), v = g.V(j), r = g.radius;
      if (u - r < 0 || v - r < 0 || u + r >= left.cols || v + r >= left.rows) continue;
      const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
      w.sum[k] = WindowSum(sum, u - r, v - r, u + r, v + r);
      w.sum_sq[k] = WindowSum(sq, u - r, v - r, u + r, v + r);
    }
  return w;
}

// One band of grid rows [j0, j1) through every plane, in plane order.
void SweepBand(const cv::Mat& left, const cv::Mat& right, const std::vector<Eigen::Matrix3d>& homographies, const Grid& g,
               const LeftWindows& lw, int j0, int j1, double min_zncc, std::vector<SweepCurve>* curves) {
  const int r = g.radius, y_top = std::max(0, g.V(j0) - r), y_bottom = std::min(left.rows - 1, g.V(j1 - 1) + r);
  const int band_rows = y_bottom - y_top + 1;
  const cv::Mat left_band = left.rowRange(y_top, y_bottom + 1);
  cv::Mat warped, product, sum, sq, cross;
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(1, 2) = y_top;  // band pixel (x, y) is left pixel (x, y + y_top)
  const double n = double((2 * r + 1) * (2 * r + 1));
  std::vector<Interval> inside(static_cast<std::size_t>(band_rows));
  for (const Eigen::Matrix3d& h : homographies) {
    const Eigen::Matrix3d hb = h * shift;
    cv::Mat m(3, 3, CV_64F);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m.at<double>(a, b) = hb(a, b);
    cv::warpPerspective(right, warped, m, cv::Size(left.cols, band_rows), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                        cv::BORDER_CONSTANT, 0);
    cv::multiply(left_band, warped, product);
    cv::integral(warped, sum, sq, CV_64F, CV_64F);
    cv::integral(product, cross, CV_64F);
    for (int y = 0; y < band_rows; ++y) inside[std::size_t(y)] = InsideInterval(h, y + y_top, right.cols, right.rows);
    for (int j = j0; j < j1; ++j)
      for (int i = 0; i < g.columns; ++i) {
        const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
        SweepCurve& curve = (*curves)[k];
        const int u = g.U(i), v = g.V(j) - y_top;
        if (std::isnan(lw.sum[k])) {
          curve.Add(NAN, false, min_zncc);
          continue;
        }
        const Interval& top = inside[std::size_t(v - r)];
        const Interval& bottom = inside[std::size_t(v + r)];
        if (!(u - r >= top.lo && u + r <= top.hi && u - r >= bottom.lo && u + r <= bottom.hi)) {
          curve.Add(NAN, false, min_zncc);
          continue;
        }
        const double sb = WindowSum(sum, u - r, v - r, u + r, v + r), sbb = WindowSum(sq, u - r, v - r, u + r, v + r);
        const double sab = WindowSum(cross, u - r, v - r, u + r, v + r);
        curve.Add(float(ZnccFromSums(n, lw.sum[k], lw.sum_sq[k], sb, sbb, sab)), true, min_zncc);
      }
  }
}

// Linear interpolation of the plane list at a fractional index.
double InverseDepthAt(const std::vector<double>& planes, double index) {
  const int i = std::clamp(int(std::floor(index)), 0, int(planes.size()) - 2);
  const double f = index - i;
  return planes[std::size_t(i)] * (1 - f) + planes[std::size_t(i) + 1] * f;
}

// The matched grid pixels next to a step of the sweep's depths (in planes) or to a pixel without
// one become kOcclusionEdge (NearDisparityEdges on the grid, its step and radius scaled to it).
void RefuseOcclusionEdges(const std::vector<double>& plane_index, const SweepRules& rules, PlaneSweep* sweep) {
  if (rules.occlusion_edge_radius <= 0) return;
  DisparityImage grid;
  grid.width = sweep->columns;
  grid.height = sweep->rows;
  grid.disparity.assign(plane_index.begin(), plane_index.end());
  const double step_planes = rules.occlusion_edge_step * sweep->stride / std::max(sweep->largest_step, 1e-9);
  const int radius_cells = (rules.occlusion_edge_radius + sweep->stride - 1) / sweep->stride;
  const std::vector<std::uint8_t> near = NearDisparityEdges(grid, step_planes, radius_cells, rules.occlusion_edge_at_invalid);
  for (std::size_t k = 0; k < near.size(); ++k)
    if (near[k] && sweep->status[k] == SweepStatus::kMatched) {
      sweep->status[k] = SweepStatus::kOcclusionEdge;
      sweep->depth[k] = NAN;
    }
}

}  // namespace

void PlaneSweepOptions::Check() const {
  const OptionCheckFailure fail("PlaneSweepOptions");
  if (!(max_plane_step > 0)) fail("max_plane_step", max_plane_step, "must be positive");
  if (max_planes < 3 || max_planes > kMaxPlanes) fail("max_planes", max_planes, "must be in [3, 4096]");
}

void SweepCurve::Add(float score, bool inside, double min_zncc) {
  const int plane = planes_seen_++;
  any_inside_ = any_inside_ || inside;
  const bool above = score >= min_zncc;  // NaN: below
  if (above && !last_above_) ++runs_;
  if (score > best_) {
    best_ = score;
    best_plane_ = plane;
    before_best_ = last_;
    after_best_ = NAN;
  } else if (plane == best_plane_ + 1) {
    after_best_ = score;
  }
  last_ = score;
  last_above_ = above;
}

SweepStatus SweepCurve::Classify(int planes, double* plane_index) const {
  if (!any_inside_) return SweepStatus::kOutOfImage;
  if (runs_ == 0) return SweepStatus::kNoMatch;
  if (runs_ > 1) return SweepStatus::kAmbiguous;
  if (best_plane_ == 0 || best_plane_ == planes - 1) return SweepStatus::kAtRangeEnd;
  double offset = 0;
  const double curvature = double(before_best_) - 2.0 * best_ + after_best_;
  if (std::isfinite(curvature) && curvature < 0) offset = std::clamp(0.5 * (before_best_ - after_best_) / curvature, -0.5, 0.5);
  *plane_index = best_plane_ + offset;
  return SweepStatus::kMatched;
}

long PlaneSweep::Index(const Eigen::Vector2d& p) const {
  const double i = (p.x() - stride / 2) / stride, j = (p.y() - stride / 2) / stride;
  if (i != std::floor(i) || j != std::floor(j) || i < 0 || j < 0 || i >= columns || j >= rows) return -1;
  return long(j) * columns + long(i);
}

std::pair<std::vector<double>, double> SweepPlanes(const Pose& left, const Pose& right, const PinholeCamera& camera,
                                                   double min_depth, double max_depth, const PlaneSweepOptions& options) {
  options.Check();
  if (!(min_depth > 0 && max_depth > min_depth)) throw std::invalid_argument("SweepPlanes: need 0 < min_depth < max_depth");
  const Eigen::Matrix3d rotation = (right.rotation.conjugate() * left.rotation).toRotationMatrix();
  const Eigen::Vector3d translation = right.rotation.conjugate() * (left.position - right.position);
  // The point of left pixel p at inverse depth rho is, in the right camera, (R ray + rho t) / rho:
  // its projection is that of a + rho b.
  constexpr int kBins = 2048;
  const double rho_far = 1 / max_depth, rho_near = 1 / min_depth, bin = (rho_near - rho_far) / kBins;
  std::vector<double> worst(kBins, 0.0);
  const auto project = [&](const Eigen::Vector3d& x, Eigen::Vector2d* q) {
    if (!(x.z() > 1e-9)) return false;
    *q = camera.Project(x);
    return q->x() >= 0 && q->x() <= camera.width - 1 && q->y() >= 0 && q->y() <= camera.height - 1;
  };
  for (int sy = 0; sy < 12; ++sy)
    for (int sx = 0; sx < 16; ++sx) {
      const Eigen::Vector3d a = rotation * camera.PixelToRay((sx + 0.5) * camera.width / 16, (sy + 0.5) * camera.height / 12);
      Eigen::Vector2d previous = Eigen::Vector2d::Zero();
      bool previous_ok = project(a + rho_far * translation, &previous);
      for (int k = 0; k < kBins; ++k) {
        Eigen::Vector2d q = Eigen::Vector2d::Zero();
        const bool ok = project(a + (rho_far + (k + 1) * bin) * translation, &q);
        if (ok && previous_ok) worst[std::size_t(k)] = std::max(worst[std::size_t(k)], (q - previous).norm());
        previous = q;
        previous_ok = ok;
      }
    }
  std::vector<double> cumulative(kBins + 1, 0.0);
  for (int k = 0; k < kBins; ++k) cumulative[std::size_t(k) + 1] = cumulative[std::size_t(k)] + worst[std::size_t(k)];
  const double total = cumulative.back();
  const int planes = std::clamp(int(std::ceil(total / options.max_plane_step)) + 1, 3, options.max_planes);
  std::vector<double> rho(static_cast<std::size_t>(planes));
  for (int i = 0; i < planes; ++i) {
    if (total <= 0) {  // nothing of the left image reaches the right one: uniform, for a sweep that finds nothing
      rho[std::size_t(i)] = rho_far + (rho_near - rho_far) * i / (planes - 1);
      continue;
    }
    const double s = total * i / (planes - 1);
    const auto it = std::lower_bound(cumulative.begin(), cumulative.end(), s);
    const int k = std::clamp(int(it - cumulative.begin()) - 1, 0, kBins - 1);
    const double span = cumulative[std::size_t(k) + 1] - cumulative[std::size_t(k)];
    const double f = span > 0 ? std::clamp((s - cumulative[std::size_t(k)]) / span, 0.0, 1.0) : 0.0;
    rho[std::size_t(i)] = rho_far + (k + f) * bin;
  }
  rho.front() = rho_far;
  rho.back() = rho_near;
  return {rho, total / (planes - 1)};
}

namespace {

// The sweep over the given planes (inverse depths, increasing), with no choice of planes.
PlaneSweep SweepOnPlanes(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                         const PinholeCamera& camera, std::vector<double> planes, double step, int stride,
                         const SweepRules& rules) {
  PlaneSweep sweep;
  sweep.inverse_depths = std::move(planes);
  sweep.largest_step = step;
  const Grid g{stride, (left.width - stride / 2 + stride - 1) / stride, (left.height - stride / 2 + stride - 1) / stride, rules.radius};
  sweep.stride = stride;
  sweep.columns = g.columns;
  sweep.rows = g.rows;
  cv::Mat a, b;
  opencv::AsMat(left).convertTo(a, CV_32F);
  opencv::AsMat(right).convertTo(b, CV_32F);
  std::vector<Eigen::Matrix3d> homographies;
  for (const double rho : sweep.inverse_depths) homographies.push_back(PrewarpHomography(left_pose, right_pose, camera, 1 / rho));
  const LeftWindows lw = LeftWindowSums(a, g);
  std::vector<SweepCurve> curves(std::size_t(g.columns) * std::size_t(g.rows));
  const int bands = (g.rows + kBandGridRows - 1) / kBandGridRows;
  tbb::parallel_for(0, bands, [&](int band) {
    SweepBand(a, b, homographies, g, lw, band * kBandGridRows, std::min(g.rows, (band + 1) * kBandGridRows), rules.min_zncc, &curves);
  });
  const int count = int(sweep.inverse_depths.size());
  sweep.status.resize(curves.size());
  sweep.depth.assign(curves.size(), NAN);
  sweep.score.resize(curves.size());
  std::vector<double> plane_index(curves.size(), NAN);
  for (std::size_t k = 0; k < curves.size(); ++k) {
    double index = 0;
    sweep.status[k] = curves[k].Classify(count, &index);
    sweep.score[k] = curves[k].best() > -2 ? curves[k].best() : NAN;
    if (sweep.status[k] != SweepStatus::kMatched) continue;
    plane_index[k] = index;
    sweep.depth[k] = float(1 / InverseDepthAt(sweep.inverse_depths, index));
  }
  RefuseOcclusionEdges(plane_index, rules, &sweep);
  return sweep;
}

// The coarse pass: both images reduced 4 times (pyramid), every 4th plane of the full list swept
// on every coarse pixel with 7 x 7 windows; the window of `max_planes` consecutive planes of the
// full list holding the most coarse matches (less a margin of two coarse planes each side), or
// nullopt when under kMinCoarseShare of the coarse pixels matched (the scene's depths unknown).
constexpr int kCoarseLevels = 2, kCoarseFactor = 1 << kCoarseLevels, kCoarseRadius = 3;
constexpr double kMinCoarseShare = 0.01;  // as the rectified path's coarse pass
std::optional<std::pair<int, int>> CoarsePlaneWindow(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                                     const Pose& right_pose, const PinholeCamera& camera,
                                                     const std::vector<double>& planes, double min_zncc, int max_planes) {
  cv::Mat ca = opencv::AsMat(left), cb = opencv::AsMat(right);
  for (int level = 0; level < kCoarseLevels; ++level) {
    cv::pyrDown(ca, ca);
    cv::pyrDown(cb, cb);
  }
  PinholeCamera coarse = camera;  // pyrDown keeps pixel 0's centre: x_full = 4 x_coarse
  coarse.fx /= kCoarseFactor;
  coarse.fy /= kCoarseFactor;
  coarse.cx /= kCoarseFactor;
  coarse.cy /= kCoarseFactor;
  coarse.width = ca.cols;
  coarse.height = ca.rows;
  std::vector<double> coarse_planes;
  for (std::size_t i = 0; i < planes.size(); i += kCoarseFactor) coarse_planes.push_back(planes[i]);
  if (coarse_planes.back() != planes.back()) coarse_planes.push_back(planes.back());
  SweepRules rules;
  rules.radius = kCoarseRadius;
  rules.min_zncc = min_zncc;
  rules.occlusion_edge_radius = 0;
  const PlaneSweep sweep = SweepOnPlanes(opencv::ToGray(ca), opencv::ToGray(cb), left_pose, right_pose, coarse,
                                         coarse_planes, 1.0, 1, rules);
  std::vector<int> histogram(planes.size(), 0);
  int found = 0;
  for (std::size_t k = 0; k < sweep.status.size(); ++k) {
    if (sweep.status[k] != SweepStatus::kMatched) continue;
    const double rho = 1 / double(sweep.depth[k]);
    const auto it = std::lower_bound(planes.begin(), planes.end(), rho);
    ++histogram[std::size_t(std::clamp(int(it - planes.begin()), 0, int(planes.size()) - 1))];
    ++found;
  }
  if (found < kMinCoarseShare * double(sweep.status.size())) return std::nullopt;
  const int margin = 2 * kCoarseFactor, window = std::max(1, max_planes - 2 * margin);
  int best_start = 0, best_count = -1, count = 0;
  for (int i = 0; i < int(histogram.size()); ++i) {  // sliding window sum, ending at i
    count += histogram[std::size_t(i)];
    if (i >= window) count -= histogram[std::size_t(i - window)];
    if (count > best_count) {
      best_count = count;
      best_start = std::max(0, i - window + 1);
    }
  }
  const int first = std::max(0, best_start - margin);
  return std::pair{first, std::min(int(planes.size()), first + max_planes)};
}

}  // namespace

PlaneSweep SweepPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                     const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                     const PlaneSweepOptions& options) {
  if (left.width != right.width || left.height != right.height || left.width != camera.width || left.height != camera.height)
    throw std::invalid_argument("SweepPair: both images must have the camera's size");
  if (stride < 1 || rules.radius < 1) throw std::invalid_argument("SweepPair: stride and radius must be >= 1");
  options.Check();
  PlaneSweepOptions all = options;
  all.max_planes = kMaxPlanes;
  auto [planes, step] = SweepPlanes(left_pose, right_pose, camera, min_depth, max_depth, all);
  std::string coarse_reason;
  if (int(planes.size()) > options.max_planes) {
    const auto window = CoarsePlaneWindow(left, right, left_pose, right_pose, camera, planes, rules.min_zncc, options.max_planes);
    if (window) {
      planes = std::vector<double>(planes.begin() + window->first, planes.begin() + window->second);
    } else {  // the whole range, spaced wider
      std::tie(planes, step) = SweepPlanes(left_pose, right_pose, camera, min_depth, max_depth, options);
      coarse_reason = "the coarse pass found no reliable depths: the whole range, planes spaced wider";
    }
  }
  PlaneSweep sweep = SweepOnPlanes(left, right, left_pose, right_pose, camera, std::move(planes), step, stride, rules);
  sweep.coarse_reason = coarse_reason;
  return sweep;
}

double WarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                        int radius) {
  double sa = 0, saa = 0, sb = 0, sbb = 0, sab = 0;
  for (int dv = -radius; dv <= radius; ++dv)
    for (int du = -radius; du <= radius; ++du) {
      const int u = p.x() + du, v = p.y() + dv;
      if (u < 0 || v < 0 || u >= left.width || v >= left.height) return NAN;
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return NAN;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= right.width - 1 && qy <= right.height - 1)) return NAN;
      const int x0 = std::min(int(qx), right.width - 2), y0 = std::min(int(qy), right.height - 2);
      const double fx = qx - x0, fy = qy - y0;
      const double value = (1 - fy) * ((1 - fx) * right.At(x0, y0) + fx * right.At(x0 + 1, y0)) +
                           fy * ((1 - fx) * right.At(x0, y0 + 1) + fx * right.At(x0 + 1, y0 + 1));
      const double l = left.At(u, v);
      sa += l;
      saa += l * l;
      sb += value;
      sbb += value * value;
      sab += l * value;
    }
  const int n = (2 * radius + 1) * (2 * radius + 1);
  return ZnccFromSums(n, sa, saa, sb, sbb, sab);
}

}  // namespace scenic
