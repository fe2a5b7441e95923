// Plane-sweep stereo (plane_sweep.h): the planes, the tiled sweep with its coarse pass, one
// direction of it (SweepOneWay). The window ZNCC, the checks and the families are in
// plane_sweep_window.cpp, plane_sweep_checks.cpp and plane_sweep_families.cpp.
#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <optional>
#include <string>
#include <tuple>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "geometry/option_check.h"
#include "recon/opencv_image.h"
#include "recon/pair_reconstruction.h"
#include "recon/perspective_warp.h"
#include "recon/plane_sweep_internal.h"
#include "recon/rectified_stereo.h"

namespace scenic {

using namespace plane_sweep_detail;

namespace {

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

// The left window's sum and variance term (sum of squares - sum^2 / n, ZnccFromLeftVariance's) per
// grid pixel (NaN where the window leaves the left image).
struct LeftWindows {
  std::vector<double> sum, variance;
};
LeftWindows LeftWindowSums(const cv::Mat& left, const Grid& g) {
  cv::Mat sum, sq;
  cv::integral(left, sum, sq, CV_64F, CV_64F);
  LeftWindows w{std::vector<double>(std::size_t(g.columns) * std::size_t(g.rows), NAN), {}};
  w.variance = w.sum;
  const double n = double((2 * g.radius + 1) * (2 * g.radius + 1));
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.columns; ++i) {
      const int u = g.U(i), v = g.V(j), r = g.radius;
      if (u - r < 0 || v - r < 0 || u + r >= left.cols || v + r >= left.rows) continue;
      const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
      w.sum[k] = WindowSum(sum, u - r, v - r, u + r, v + r);
      w.variance[k] = WindowSum(sq, u - r, v - r, u + r, v + r) - w.sum[k] * w.sum[k] / n;
    }
  return w;
}

// A part of the grid and the planes swept on it: grid columns [i0, i1), rows [j0, j1), planes
// [p0, p1) of the sweep's list.
struct Tile {
  int i0, i1, j0, j1, p0, p1;
};

// One tile through its planes, in plane order: the right image warped into the tile's part of the
// left view (with the windows' margin), and each grid pixel's window scored (WarpedWindowSums:
// the window sums of the warped tile in one pass).
void SweepTile(const cv::Mat& left, const cv::Mat& right, const std::vector<Eigen::Matrix3d>& homographies, const Grid& g,
               const LeftWindows& lw, const Tile& t, double min_zncc, std::vector<SweepCurve>* curves) {
  const int r = g.radius;
  const int x0 = std::max(0, g.U(t.i0) - r), x1 = std::min(left.cols - 1, g.U(t.i1 - 1) + r);
  const int y0 = std::max(0, g.V(t.j0) - r), y1 = std::min(left.rows - 1, g.V(t.j1 - 1) + r);
  const WindowGrid windows{cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1), g.U(t.i0), g.V(t.j0), g.stride, t.i1 - t.i0, t.j1 - t.j0, r};
  std::vector<WindowPairSums3> sums(std::size_t(windows.columns) * std::size_t(windows.rows));
  std::vector<float> scores(std::size_t(windows.columns));  // one grid row's, on one plane
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = x0;  // tile pixel (x, y) is left pixel (x + x0, y + y0)
  shift(1, 2) = y0;
  const double n = double((2 * r + 1) * (2 * r + 1));
  std::vector<Interval> inside(static_cast<std::size_t>(y1 - y0 + 1));
  for (int plane = t.p0; plane < t.p1; ++plane) {
    const Eigen::Matrix3d& h = homographies[std::size_t(plane)];
    for (int y = y0; y <= y1; ++y) inside[std::size_t(y - y0)] = InsideInterval(h, y, right.cols, right.rows);
    const auto window_inside = [&](int u, int v) {
      const Interval& top = inside[std::size_t(v - r - y0)];
      const Interval& bottom = inside[std::size_t(v + r - y0)];
      return u - r >= top.lo && u + r <= top.hi && u - r >= bottom.lo && u + r <= bottom.hi;
    };
    bool any_inside = false;  // no window of the tile inside the right image: no warp (the same NaNs)
    for (int j = t.j0; j < t.j1 && !any_inside; ++j)
      for (int i = t.i0; i < t.i1 && !any_inside; ++i) {
        const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
        any_inside = !std::isnan(lw.sum[k]) && window_inside(g.U(i), g.V(j));
      }
    if (!any_inside) {
      for (int j = t.j0; j < t.j1; ++j)
        for (int i = t.i0; i < t.i1; ++i) (*curves)[std::size_t(j) * std::size_t(g.columns) + std::size_t(i)].Add(NAN, false, min_zncc);
      continue;
    }
    const Eigen::Matrix3d ht = h * shift;
    double m[9];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m[3 * a + b] = ht(a, b);
    WarpedWindowSums(left, PerspectiveWarp(right, m, windows.rect.size()), windows, sums.data());
    for (int j = t.j0; j < t.j1; ++j) {
      const std::size_t row = std::size_t(j) * std::size_t(g.columns) + std::size_t(t.i0);
      ZnccRow(n, kFlatVariance, lw.sum.data() + row, lw.variance.data() + row,
              sums.data() + std::size_t(j - t.j0) * std::size_t(windows.columns), windows.columns, scores.data());
      for (int i = t.i0; i < t.i1; ++i) {
        const std::size_t k = row + std::size_t(i - t.i0);
        const bool scored = !std::isnan(lw.sum[k]) && window_inside(g.U(i), g.V(j));
        (*curves)[k].Add(scored ? scores[std::size_t(i - t.i0)] : NAN, scored, min_zncc);
      }
    }
  }
}

// The grid cut into tiles of kTileGridPixels x kTileGridPixels, each given `planes(tile)`.
constexpr int kTileGridPixels = 48;
template <typename Planes>
std::vector<Tile> CutIntoTiles(const Grid& g, Planes planes) {
  std::vector<Tile> tiles;
  for (int j0 = 0; j0 < g.rows; j0 += kTileGridPixels)
    for (int i0 = 0; i0 < g.columns; i0 += kTileGridPixels) {
      Tile t{i0, std::min(g.columns, i0 + kTileGridPixels), j0, std::min(g.rows, j0 + kTileGridPixels), 0, 0};
      std::tie(t.p0, t.p1) = planes(t);
      tiles.push_back(t);
    }
  return tiles;
}

// Linear interpolation of the plane list at a fractional index.
double InverseDepthAt(const std::vector<double>& planes, double index) {
  const int i = std::clamp(int(std::floor(index)), 0, int(planes.size()) - 2);
  const double f = index - i;
  return planes[std::size_t(i)] * (1 - f) + planes[std::size_t(i) + 1] * f;
}

}  // namespace

void PlaneSweepOptions::Check() const {
  const OptionCheckFailure fail("PlaneSweepOptions");
  if (!(max_plane_step > 0)) fail("max_plane_step", max_plane_step, "must be positive");
  if (max_planes < 3 || max_planes > kMaxPlanes) fail("max_planes", max_planes, "must be in [3, 4096]");
  if (min_planes_for_coarse_pass < 3) fail("min_planes_for_coarse_pass", min_planes_for_coarse_pass, "must be >= 3");
  if (!(left_right_max_diff >= 0)) fail("left_right_max_diff", left_right_max_diff, "must be >= 0 (0: no check)");
  if (occlusion_edge_radius < 0) fail("occlusion_edge_radius", occlusion_edge_radius, "must be >= 0");
  if (slant_radius < 0) fail("slant_radius", slant_radius, "must be >= 0 (0: no slanted windows)");
  if (occlusion_gap_walk < 1) fail("occlusion_gap_walk", occlusion_gap_walk, "must be >= 1");
  for (const Eigen::Vector3d& n : world_normals)
    if (!n.allFinite() || !(std::abs(n.norm() - 1) < 1e-9)) fail("world_normals", n.norm(), "must be unit vectors");
  if (!(family_agreement > 0)) fail("family_agreement", family_agreement, "must be positive");
  if (estimated_families < 0) fail("estimated_families", estimated_families, "must be >= 0 (0: none)");
  if (min_family_support < 1) fail("min_family_support", min_family_support, "must be >= 1");
  if (feature_families < 0) fail("feature_families", feature_families, "must be >= 0 (0: none)");
  if (min_feature_plane_points < 3) fail("min_feature_plane_points", min_feature_plane_points, "must be >= 3");
  if (!(feature_plane_tolerance > 0)) fail("feature_plane_tolerance", feature_plane_tolerance, "must be positive");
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

SweepStatus SweepCurve::Classify(int planes, double min_candidate, double* plane_index) const {
  if (!any_inside_) return SweepStatus::kOutOfImage;
  if (!(best_ >= min_candidate)) return SweepStatus::kNoMatch;
  if (runs_ > 1) return SweepStatus::kAmbiguous;
  if (best_plane_ == 0 || best_plane_ == planes - 1) return SweepStatus::kAtRangeEnd;
  *plane_index = BestIndex();
  return SweepStatus::kMatched;
}

double SweepCurve::BestIndex() const {
  if (best_plane_ < 0) return NAN;
  double offset = 0;
  const double curvature = double(before_best_) - 2.0 * best_ + after_best_;
  if (std::isfinite(curvature) && curvature < 0) offset = std::clamp(0.5 * (before_best_ - after_best_) / curvature, -0.5, 0.5);
  return best_plane_ + offset;
}

long PlaneSweep::Index(const Eigen::Vector2d& p) const {
  const double i = (p.x() - stride / 2) / stride, j = (p.y() - stride / 2) / stride;
  if (i != std::floor(i) || j != std::floor(j) || i < 0 || j < 0 || i >= columns || j >= rows) return -1;
  return long(j) * columns + long(i);
}

std::pair<std::vector<double>, double> SweepPlanes(const Pose& left, const Pose& right, const PinholeCamera& camera,
                                                   double min_depth, double max_depth, const PlaneSweepOptions& options,
                                                   const Eigen::Vector3d& normal) {
  options.Check();
  if (!(min_depth > 0 && max_depth > min_depth)) throw std::invalid_argument("SweepPlanes: need 0 < min_depth < max_depth");
  if (!(std::abs(normal.norm() - 1) < 1e-9)) throw std::invalid_argument("SweepPlanes: the normal must be a unit vector");
  const Eigen::Matrix3d rotation = (right.rotation.conjugate() * left.rotation).toRotationMatrix();
  const Eigen::Vector3d translation = right.rotation.conjugate() * (left.position - right.position);
  // Left pixel p's ray (z = 1) meets plane n^T X = 1 / rho at inverse depth rho c, c = n^T ray
  // (fronto-parallel: c = 1). In the right camera that point is (R ray + rho c t) / (rho c): its
  // projection is that of a + rho c t.
  struct Sample {
    Eigen::Vector3d ray;
    double c;
  };
  std::vector<Sample> samples;  // the sampled pixels that face the planes
  double c_lo = INFINITY, c_hi = 0;
  for (int sy = 0; sy < 12; ++sy)
    for (int sx = 0; sx < 16; ++sx) {
      const Eigen::Vector3d ray = camera.PixelToRay((sx + 0.5) * camera.width / 16, (sy + 0.5) * camera.height / 12);
      const double c = normal.dot(ray);
      if (c < kMinFacing) continue;
      samples.push_back({ray, c});
      c_lo = std::min(c_lo, c);
      c_hi = std::max(c_hi, c);
    }
  if (!(c_hi > 0)) c_lo = c_hi = 1;  // no pixel faces the planes: a range that the sweep will not use
  constexpr int kBins = 2048;
  const double zeta_far = 1 / max_depth, zeta_near = 1 / min_depth;  // inverse depths
  const double rho_far = zeta_far / c_hi, rho_near = zeta_near / c_lo, bin = (rho_near - rho_far) / kBins;
  std::vector<double> worst(kBins, 0.0);
  const auto project = [&](const Eigen::Vector3d& x, Eigen::Vector2d* q) {
    if (!(x.z() > 1e-9)) return false;
    *q = camera.Project(x);
    return q->x() >= 0 && q->x() <= camera.width - 1 && q->y() >= 0 && q->y() <= camera.height - 1;
  };
  // A pixel's point at an inverse depth outside the searched range does not count (a relative
  // tolerance, so that the ends of the fronto-parallel range, where c = 1, always do).
  const auto searched = [&](double zeta) { return zeta >= zeta_far * (1 - 1e-9) && zeta <= zeta_near * (1 + 1e-9); };
  for (const auto& [ray, c] : samples) {
    const Eigen::Vector3d a = rotation * ray;
    Eigen::Vector2d previous = Eigen::Vector2d::Zero();
    bool previous_ok = searched(rho_far * c) && project(a + (rho_far * c) * translation, &previous);
    for (int k = 0; k < kBins; ++k) {
      Eigen::Vector2d q = Eigen::Vector2d::Zero();
      const double zeta = (rho_far + (k + 1) * bin) * c;
      const bool ok = searched(zeta) && project(a + zeta * translation, &q);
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

// The sweep over the given planes (inverse depths, increasing), each tile over its own range of
// them (its curves' ends are its range's ends: a best plane at either is refused); slanted windows
// and the occlusion rule across gaps as `options` say.
PlaneSweep SweepOnPlanes(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                         const PinholeCamera& camera, const Eigen::Vector3d& normal, std::vector<double> planes, double step,
                         const Grid& g, const SweepRules& rules, const std::vector<Tile>& tiles,
                         const PlaneSweepOptions& options) {
  PlaneSweep sweep;
  sweep.plane_normal = normal;
  sweep.inverse_distances = std::move(planes);
  sweep.largest_step = step;
  sweep.stride = g.stride;
  sweep.columns = g.columns;
  sweep.rows = g.rows;
  const cv::Mat left8 = opencv::AsMat(left), right8 = opencv::AsMat(right);
  cv::Mat a;
  left8.convertTo(a, CV_32F);
  std::vector<Eigen::Matrix3d> homographies;
  const PlaneHomographies homography(left_pose, right_pose, camera);
  for (const double rho : sweep.inverse_distances) homographies.push_back(homography.Of(normal, 1 / rho));
  LeftWindows lw = LeftWindowSums(a, g);
  const std::size_t pixels = std::size_t(g.columns) * std::size_t(g.rows);
  std::vector<double> facing(pixels);  // normal^T ray per grid pixel (fronto-parallel: 1)
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
      facing[k] = normal.dot(camera.PixelToRay(g.U(i), g.V(j)));
      if (facing[k] < kMinFacing) lw.sum[k] = NAN;  // its ray does not meet the planes: not swept
    }
  std::vector<SweepCurve> curves(pixels);
  tbb::parallel_for(0, int(tiles.size()), [&](int t) { SweepTile(left8, right8, homographies, g, lw, tiles[std::size_t(t)], rules.min_zncc, &curves); });
  sweep.status.assign(pixels, SweepStatus::kNoMatch);
  sweep.depth.assign(pixels, NAN);
  sweep.score.assign(pixels, NAN);
  sweep.plane_score.assign(pixels, NAN);
  sweep.best_depth.assign(pixels, NAN);
  std::vector<double> plane_index(pixels, NAN);
  for (const Tile& t : tiles)
    for (int j = t.j0; j < t.j1; ++j)
      for (int i = t.i0; i < t.i1; ++i) {
        const std::size_t k = std::size_t(j) * std::size_t(g.columns) + std::size_t(i);
        double index = 0;
        sweep.status[k] = t.p1 > t.p0 ? curves[k].Classify(t.p1 - t.p0, rules.min_zncc - rules.candidate_margin, &index)
                                      : SweepStatus::kOutOfImage;
        if (curves[k].best() > -2) {
          sweep.plane_score[k] = curves[k].best();
          sweep.best_depth[k] = float(1 / (InverseDepthAt(sweep.inverse_distances, t.p0 + curves[k].BestIndex()) * facing[k]));
        }
        if (sweep.status[k] != SweepStatus::kMatched) continue;
        plane_index[k] = t.p0 + index;
        sweep.depth[k] = float(1 / (InverseDepthAt(sweep.inverse_distances, plane_index[k]) * facing[k]));
      }
  CheckAtSubPlaneDepth(left, right, left_pose, right_pose, camera, rules, options.slant_radius, &sweep, &plane_index);
  RefuseOcclusionEdges(plane_index, rules, options, &sweep);
  return sweep;
}

// The coarse pass: both images reduced 4 times (pyramid), every 4th plane of the full list swept
// on every coarse pixel with 7 x 7 windows. Per coarse pixel, the full list's plane of its match
// (-1: none); nullopt when under kMinCoarseShare of the coarse pixels matched (the scene's depths
// unknown).
constexpr int kCoarseLevels = 2, kCoarseFactor = 1 << kCoarseLevels, kCoarseRadius = 3;
constexpr double kMinCoarseShare = 0.01;  // as the rectified path's coarse pass
struct CoarsePlanes {
  int columns = 0, rows = 0;
  std::vector<int> plane;
};
std::optional<CoarsePlanes> CoarsePass(const GrayImage& left, const GrayImage& right, const Pose& left_pose,
                                       const Pose& right_pose, const PinholeCamera& camera, const Eigen::Vector3d& normal,
                                       const std::vector<double>& planes, double min_zncc, const PlaneSweepOptions& options) {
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
  const Grid g{1, coarse.width, coarse.height, kCoarseRadius};
  const PlaneSweep sweep = SweepOnPlanes(opencv::ToGray(ca), opencv::ToGray(cb), left_pose, right_pose, coarse, normal,
                                         coarse_planes, 1.0, g, rules, CutIntoTiles(g, [&](const Tile&) { return std::pair{0, int(coarse_planes.size())}; }),
                                         options);
  CoarsePlanes out{g.columns, g.rows, std::vector<int>(sweep.status.size(), -1)};
  int found = 0;
  for (std::size_t k = 0; k < sweep.status.size(); ++k) {
    if (sweep.status[k] != SweepStatus::kMatched) continue;
    const int x = int(k % std::size_t(g.columns)), y = int(k / std::size_t(g.columns));
    const double rho = 1 / (double(sweep.depth[k]) * normal.dot(coarse.PixelToRay(x, y)));
    const auto it = std::lower_bound(planes.begin(), planes.end(), rho);
    out.plane[k] = std::clamp(int(it - planes.begin()), 0, int(planes.size()) - 1);
    ++found;
  }
  if (found < kMinCoarseShare * double(sweep.status.size())) return std::nullopt;
  return out;
}

// A tile's planes from the coarse matches over its part of the image (and one coarse pixel
// around): their span widened by two coarse planes each side, at most `max_planes` (then the
// densest window of them); the `fallback` window where no coarse pixel there matched.
std::pair<int, int> TilePlanes(const Grid& g, const Tile& t, const CoarsePlanes& coarse, int planes, int max_planes,
                               std::pair<int, int> fallback) {
  const int cx0 = std::max(0, (g.U(t.i0) - g.radius) / kCoarseFactor - 1);
  const int cx1 = std::min(coarse.columns - 1, (g.U(t.i1 - 1) + g.radius) / kCoarseFactor + 1);
  const int cy0 = std::max(0, (g.V(t.j0) - g.radius) / kCoarseFactor - 1);
  const int cy1 = std::min(coarse.rows - 1, (g.V(t.j1 - 1) + g.radius) / kCoarseFactor + 1);
  std::vector<int> histogram(std::size_t(planes), 0);
  int lo = planes, hi = -1;
  for (int y = cy0; y <= cy1; ++y)
    for (int x = cx0; x <= cx1; ++x) {
      const int p = coarse.plane[std::size_t(y) * std::size_t(coarse.columns) + std::size_t(x)];
      if (p < 0) continue;
      ++histogram[std::size_t(p)];
      lo = std::min(lo, p);
      hi = std::max(hi, p);
    }
  if (hi < 0) return fallback;
  const int margin = 2 * kCoarseFactor;
  if (hi - lo + 1 + 2 * margin > max_planes) {
    lo = DensestWindow(histogram, max_planes - 2 * margin);
    hi = lo + max_planes - 2 * margin - 1;
  }
  return {std::max(0, lo - margin), std::min(planes, hi + margin + 1)};
}

// The window of max_planes planes holding the most coarse matches of the whole image.
std::pair<int, int> ImageWindow(const CoarsePlanes& coarse, int planes, int max_planes) {
  std::vector<int> histogram(std::size_t(planes), 0);
  for (const int p : coarse.plane)
    if (p >= 0) ++histogram[std::size_t(p)];
  const int start = DensestWindow(histogram, max_planes);
  return {start, std::min(planes, start + max_planes)};
}

}  // namespace

namespace plane_sweep_detail {

// One direction of the sweep: the planes, the coarse pass and its tiles, the sweep.
PlaneSweep SweepOneWay(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                       const PinholeCamera& camera, const Eigen::Vector3d& normal, double min_depth, double max_depth,
                       int stride, const SweepRules& rules, const PlaneSweepOptions& options) {
  PlaneSweepOptions all = options;
  all.max_planes = kMaxPlanes;
  auto [planes, step] = SweepPlanes(left_pose, right_pose, camera, min_depth, max_depth, all, normal);
  const Grid g{stride, (left.width - stride / 2 + stride - 1) / stride, (left.height - stride / 2 + stride - 1) / stride, rules.radius};
  const int count = int(planes.size());
  std::optional<CoarsePlanes> coarse;
  if (count > options.min_planes_for_coarse_pass) coarse = CoarsePass(left, right, left_pose, right_pose, camera, normal, planes, rules.min_zncc, options);
  std::vector<Tile> tiles;
  std::string coarse_reason;
  if (coarse) {
    const std::pair<int, int> fallback = ImageWindow(*coarse, count, options.max_planes);
    tiles = CutIntoTiles(g, [&](const Tile& t) { return TilePlanes(g, t, *coarse, count, options.max_planes, fallback); });
  } else if (count <= options.max_planes) {
    tiles = CutIntoTiles(g, [&](const Tile&) { return std::pair{0, count}; });
  } else {  // the whole range, spaced wider
    std::tie(planes, step) = SweepPlanes(left_pose, right_pose, camera, min_depth, max_depth, options, normal);
    tiles = CutIntoTiles(g, [&](const Tile&) { return std::pair{0, int(planes.size())}; });
    coarse_reason = "the coarse pass found no reliable depths: the whole range, planes spaced wider";
  }
  PlaneSweep sweep =
      SweepOnPlanes(left, right, left_pose, right_pose, camera, normal, std::move(planes), step, g, rules, tiles, options);
  sweep.coarse_reason = coarse_reason;
  for (const Tile& t : tiles) sweep.planes_swept += std::size_t(t.p1 - t.p0) * std::size_t(t.i1 - t.i0) * std::size_t(t.j1 - t.j0);
  return sweep;
}

}  // namespace plane_sweep_detail
}  // namespace scenic
