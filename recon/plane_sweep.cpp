#include "recon/plane_sweep.h"
#include "recon/sweep_directions.h"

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
#include "recon/rectified_stereo.h"

namespace scenic {
namespace {

constexpr double kFlatVariance = 1e-6;  // gray levels^2, as PatchZncc

// ZNCC from window sums (n samples): NaN when either window is flat.
double ZnccFromSums(double n, double sa, double saa, double sb, double sbb, double sab) {
  return ZnccFromLeftVariance(n, kFlatVariance, sa, saa - sa * sa / n, sb, sbb, sab);
}

// The sums of a window pair sample by sample (a left value a, its right value b), for ZnccFromSums.
struct WindowPairSums {
  double sa = 0, saa = 0, sb = 0, sbb = 0, sab = 0;
  void Add(double a, double b) {
    sa += a;
    saa += a * a;
    sb += b;
    sbb += b * b;
    sab += a * b;
  }
  double Zncc(int radius) const { return ZnccFromSums((2 * radius + 1) * (2 * radius + 1), sa, saa, sb, sbb, sab); }
};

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

// The matched grid pixels next to a step of the sweep's depths (in planes) or to a pixel without
// one become kOcclusionEdge (NearDisparityEdges on the grid, its step and radius scaled to it);
// with options.occlusion_across_gaps, beside a pixel without one only where that region is an
// occlusion (GapIsOcclusion).
void RefuseOcclusionEdges(const std::vector<double>& plane_index, const SweepRules& rules, const PlaneSweepOptions& options,
                          PlaneSweep* sweep) {
  if (rules.occlusion_edge_radius <= 0) return;
  DisparityImage grid;
  grid.width = sweep->columns;
  grid.height = sweep->rows;
  grid.disparity.assign(plane_index.begin(), plane_index.end());
  const double step_planes = rules.occlusion_edge_step * sweep->stride / std::max(sweep->largest_step, 1e-9);
  const auto cells = [&](int radius) { return (radius + sweep->stride - 1) / sweep->stride; };
  const std::vector<std::uint8_t> near_step = NearDisparityEdges(grid, step_planes, cells(rules.occlusion_edge_radius), false);
  std::vector<std::uint8_t> near_invalid(near_step.size(), 0);
  if (rules.occlusion_edge_at_invalid && rules.invalid_edge_radius > 0)
    near_invalid = NearDisparityEdges(grid, INFINITY, cells(rules.invalid_edge_radius), true);
  const int max_cells = cells(options.occlusion_gap_walk);
  for (int j = 0; j < sweep->rows; ++j)
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const bool occluded_gap = near_invalid[k] && (!options.occlusion_across_gaps ||
                                                    GapIsOcclusion(plane_index, sweep->columns, sweep->rows, i, j,
                                                                   cells(rules.invalid_edge_radius), max_cells));
      if (!near_step[k] && !occluded_gap) continue;
      sweep->status[k] = SweepStatus::kOcclusionEdge;
      sweep->depth[k] = NAN;
    }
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

// The slanted window's plane at grid pixel (i, j), from the candidates' depths `depth` (NaN: no
// candidate): the grid pixels within `radius` cells whose depth lies within 10 % of the pixel's
// (at least 6 of them, the pixel included) give 3D points in the left camera; the normal is their
// scatter's direction of least extent (when the points span a plane: the middle extent at least 10
// times the least), oriented away from the camera (n^T X > 0 on the plane). nullopt when the points
// are too few or do not span a plane, or the plane is seen at a grazing angle (normal over 80
// degrees off the pixel's ray).
std::optional<Eigen::Vector3d> FittedNormal(const PlaneSweep& sweep, const std::vector<float>& depth,
                                            const PinholeCamera& camera, int i, int j, int radius) {
  const float centre = depth[std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i)];
  std::vector<Eigen::Vector3d> points;
  points.reserve(std::size_t(2 * radius + 1) * std::size_t(2 * radius + 1));
  for (int dj = -radius; dj <= radius; ++dj)
    for (int di = -radius; di <= radius; ++di) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= sweep.columns || b >= sweep.rows) continue;
      const float z = depth[std::size_t(b) * std::size_t(sweep.columns) + std::size_t(a)];
      if (!(std::abs(z - centre) <= 0.1f * centre)) continue;  // NaN: no candidate
      const Eigen::Vector2i p = sweep.Pixel(a, b);
      points.push_back(double(z) * camera.PixelToRay(p.x(), p.y()));
    }
  if (points.size() < 6) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : points) mean += x;
  mean /= double(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& x : points) scatter += (x - mean) * (x - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);  // eigenvalues increasing
  if (solver.info() != Eigen::Success || !(solver.eigenvalues()(1) >= 10 * solver.eigenvalues()(0))) return std::nullopt;
  Eigen::Vector3d normal = solver.eigenvectors().col(0).normalized();
  const Eigen::Vector2i p = sweep.Pixel(i, j);
  const Eigen::Vector3d ray = camera.PixelToRay(p.x(), p.y()).normalized();
  if (normal.dot(ray) < 0) normal = -normal;
  if (!(normal.dot(ray) >= std::cos(80 * M_PI / 180))) return std::nullopt;
  return normal;
}

// FastWarpedWindowZncc's test of the window's four corners (see plane_sweep.h).
bool WarpedCornersInside(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                         int radius) {
  const int u0 = p.x() - radius, v0 = p.y() - radius, u1 = p.x() + radius, v1 = p.y() + radius;
  if (u0 < 0 || v0 < 0 || u1 >= left.width || v1 >= left.height) return false;
  for (const int u : {u0, u1})
    for (const int v : {v0, v1}) {
      const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
      if (!(x.z() > 0)) return false;
      const double qx = x.x() / x.z(), qy = x.y() / x.z();
      if (!(qx >= 0 && qy >= 0 && qx <= right.width - 1 && qy <= right.height - 1)) return false;
    }
  return true;
}

// The right image bilinearly at the homogeneous point x (inside it: WarpedCornersInside said so).
inline double RightSample(const GrayImage& right, const Eigen::Vector3d& x) {
  const double w = 1 / x.z(), qx = x.x() * w, qy = x.y() * w;
  // Rounding may put a sample a hair outside the image: the indices stay clamped as the oracle's.
  const int width = right.width;
  const int ix = std::clamp(int(qx), 0, width - 2), iy = std::clamp(int(qy), 0, right.height - 2);
  const double fx = qx - ix, fy = qy - iy;
  const std::uint8_t* top = right.pixels.data() + std::size_t(iy) * std::size_t(width) + std::size_t(ix);
  const std::uint8_t* bottom = top + width;
  return (1 - fy) * ((1 - fx) * top[0] + fx * top[1]) + fy * ((1 - fx) * bottom[0] + fx * bottom[1]);
}

// A window row's samples of the right image: the homogeneous points x0 + k step (k < count <= 16,
// accumulated one add at a time, as the one-sample loop did) sampled as RightSample does, four at a
// time in GCC's vector types: the same expression per lane, so the same rounding and the same fused
// multiply-adds as the scalar code (the oracle test compares them bit for bit); the reads scalar.
using Double4 = double __attribute__((vector_size(32)));
using Int4 = std::int32_t __attribute__((vector_size(16)));
// out holds 16 values (those past count are written and meaningless).
void RightSamplesRow(const GrayImage& right, Eigen::Vector3d x, const Eigen::Vector3d& step, int count, double* out) {
  alignas(32) double xs[16], ys[16], zs[16];
  for (int k = 0; k < count; ++k, x += step) {
    xs[k] = x.x();
    ys[k] = x.y();
    zs[k] = x.z();
  }
  for (int k = count; k < 16; ++k) {  // past count: the last sample again (computed, ignored)
    xs[k] = xs[count - 1];
    ys[k] = ys[count - 1];
    zs[k] = zs[count - 1];
  }
  const int width = right.width;
  const Int4 zero = {0, 0, 0, 0}, last_x = {width - 2, width - 2, width - 2, width - 2};
  const Int4 last_y = {right.height - 2, right.height - 2, right.height - 2, right.height - 2};
  for (int k = 0; k < count; k += 4) {
    Double4 px, py, pz;
    std::memcpy(&px, xs + k, sizeof(px));
    std::memcpy(&py, ys + k, sizeof(py));
    std::memcpy(&pz, zs + k, sizeof(pz));
    const Double4 w = 1 / pz, qx = px * w, qy = py * w;
    Int4 ix = __builtin_convertvector(qx, Int4), iy = __builtin_convertvector(qy, Int4);  // truncation, as int(q)
    ix = ix < zero ? zero : ix > last_x ? last_x : ix;
    iy = iy < zero ? zero : iy > last_y ? last_y : iy;
    const Double4 fx = qx - __builtin_convertvector(ix, Double4), fy = qy - __builtin_convertvector(iy, Double4);
    Int4 t0, t1, b0, b1;
    for (int lane = 0; lane < 4; ++lane) {
      const std::uint8_t* top = right.pixels.data() + std::size_t(iy[lane]) * std::size_t(width) + std::size_t(ix[lane]);
      t0[lane] = top[0];
      t1[lane] = top[1];
      b0[lane] = top[width];
      b1[lane] = top[width + 1];
    }
    const Double4 top0 = __builtin_convertvector(t0, Double4), top1 = __builtin_convertvector(t1, Double4);
    const Double4 bottom0 = __builtin_convertvector(b0, Double4), bottom1 = __builtin_convertvector(b1, Double4);
    const Double4 b = (1 - fy) * ((1 - fx) * top0 + fx * top1) + fy * ((1 - fx) * bottom0 + fx * bottom1);
    std::memcpy(out + k, &b, sizeof(b));
  }
}

}  // namespace

double FastWarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                            int radius) {
  if (!WarpedCornersInside(left, p, right, h, radius)) return NAN;
  const int u0 = p.x() - radius, side = 2 * radius + 1;
  const Eigen::Vector3d step = h.col(0);
  WindowPairSums sums;
  double samples[16];
  for (int v = p.y() - radius; v <= p.y() + radius; ++v) {
    const std::uint8_t* row = left.pixels.data() + std::size_t(v) * std::size_t(left.width) + std::size_t(u0);
    Eigen::Vector3d x = h * Eigen::Vector3d(u0, v, 1.0);
    if (side <= 16) {  // the sweep's windows (radius 7)
      RightSamplesRow(right, x, step, side, samples);
      for (int k = 0; k < side; ++k) sums.Add(row[k], samples[k]);
      continue;
    }
    for (int k = 0; k < side; ++k, x += step) sums.Add(row[k], RightSample(right, x));
  }
  return sums.Zncc(radius);
}

namespace {

// The photometric check of each candidate at its sub-plane depth (WarpedWindowZncc under the
// homography of its family's plane through that point), then, where that fails, on its slanted
// window's plane (FittedNormal, when slant_radius > 0); rows in parallel: below min_zncc (or flat,
// or off the image) it is kNoMatch.
void CheckAtSubPlaneDepth(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                          const PinholeCamera& camera, const SweepRules& rules, int slant_radius, PlaneSweep* sweep,
                          std::vector<double>* plane_index) {
  const PlaneHomographies homography(left_pose, right_pose, camera);
  const Eigen::Vector3d family = sweep->plane_normal;
  const std::vector<float> candidate_depth = sweep->depth;  // the rows below change sweep->depth
  sweep->normal.assign(candidate_depth.size(), Eigen::Vector3f::Zero());
  tbb::parallel_for(0, sweep->rows, [&](int j) {
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const Eigen::Vector2i p = sweep->Pixel(i, j);
      const Eigen::Vector3d on_plane = double(sweep->depth[k]) * camera.PixelToRay(p.x(), p.y());
      const double z = FastWarpedWindowZncc(left, p, right, homography.Of(family, family.dot(on_plane)), rules.radius);
      sweep->score[k] = float(z);
      if (z >= rules.min_zncc) continue;  // NaN fails
      if (slant_radius > 0) {
        if (const auto normal = FittedNormal(*sweep, candidate_depth, camera, i, j, slant_radius)) {
          const Eigen::Vector3d point = double(sweep->depth[k]) * camera.PixelToRay(p.x(), p.y());
          const double slanted =
              FastWarpedWindowZncc(left, p, right, homography.Of(*normal, normal->dot(point)), rules.radius);
          if (slanted >= rules.min_zncc) {
            sweep->score[k] = float(slanted);
            sweep->normal[k] = normal->cast<float>();
            continue;
          }
        }
      }
      sweep->status[k] = SweepStatus::kNoMatch;
      sweep->depth[k] = NAN;
      (*plane_index)[k] = NAN;
    }
  });
}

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

// The point at `depth` along the optical axis on pixel p of camera `from`, in camera `to`'s frame.
Eigen::Vector3d InCamera(const Pose& from, const Pose& to, const PinholeCamera& camera, const Eigen::Vector2d& p, double depth) {
  return to.WorldToCamera(from.CameraToWorld(depth * camera.PixelToRay(p.x(), p.y())));
}

// The depth the left-right check reads from the sweep from the right camera at grid pixel k: its
// match's where it matched; its best plane's (PlaneSweep::best_depth) where it refused the pixel
// at the photometric check alone (kNoMatch), as SGBM's check reads the winners of its right
// disparities; none where it refused it as ambiguous, at its range's end or at an occlusion edge,
// the refusals that mark an occlusion or a doubt (read there too, Middlebury's Aloe kept 1.03 % of
// the sweep's points beyond 4 sigma instead of 0.19 %). best_depth is the family's own: the check
// runs before MergeFamily, which does not carry it.
float CheckDepth(const PlaneSweep& sweep, std::size_t k) {
  if (sweep.status[k] == SweepStatus::kMatched) return sweep.depth[k];
  return sweep.status[k] == SweepStatus::kNoMatch ? sweep.best_depth[k] : NAN;
}

// The depth along the optical axis at pixel q, bilinear from the four grid pixels around it
// (CheckDepth) when all four have one and they lie within 2 % of each other (a sample across a
// depth edge is none).
std::optional<double> DepthAt(const PlaneSweep& sweep, const Eigen::Vector2d& q) {
  const double x = (q.x() - sweep.stride / 2) / sweep.stride, y = (q.y() - sweep.stride / 2) / sweep.stride;
  if (!(x >= 0 && y >= 0 && x <= sweep.columns - 1 && y <= sweep.rows - 1)) return std::nullopt;
  const int i = std::min(int(x), sweep.columns - 2), j = std::min(int(y), sweep.rows - 2);
  const double fx = x - i, fy = y - j;
  double lo = INFINITY, hi = 0, value = 0;
  for (int dj = 0; dj < 2; ++dj)
    for (int di = 0; di < 2; ++di) {
      const std::size_t k = std::size_t(j + dj) * std::size_t(sweep.columns) + std::size_t(i + di);
      const double d = CheckDepth(sweep, k);
      if (!std::isfinite(d)) return std::nullopt;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      value += (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * d;
    }
  if (hi > 1.02 * lo) return std::nullopt;
  return value;
}

// The depths, in the right camera, of the left sweep's matches, widened by 25 % each way (the
// right sweep's range); nullopt when nothing matched.
std::optional<std::pair<double, double>> RightDepths(const PlaneSweep& sweep, const Pose& left_pose, const Pose& right_pose,
                                                     const PinholeCamera& camera) {
  double lo = INFINITY, hi = 0;
  for (int j = 0; j < sweep.rows; ++j)
    for (int i = 0; i < sweep.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i);
      if (sweep.status[k] != SweepStatus::kMatched) continue;
      const double z = InCamera(left_pose, right_pose, camera, sweep.Pixel(i, j).cast<double>(), sweep.depth[k]).z();
      if (!(z > 0)) continue;
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  if (!(hi > 0)) return std::nullopt;
  return std::pair{std::max(lo / 1.25, 1e-3), hi * 1.25};
}

// The left-right check: a left match stands when the right sweep's depth at its right pixel leads
// back to within max_diff pixels of it; otherwise kInconsistent.
void CheckLeftRight(const PlaneSweep& right_sweep, const Pose& left_pose, const Pose& right_pose,
                    const PinholeCamera& camera, double max_diff, PlaneSweep* sweep) {
  for (int j = 0; j < sweep->rows; ++j)
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const Eigen::Vector2d p = sweep->Pixel(i, j).cast<double>();
      const Eigen::Vector3d in_right = InCamera(left_pose, right_pose, camera, p, sweep->depth[k]);
      bool consistent = false;
      if (in_right.z() > 0) {
        const Eigen::Vector2d q = camera.Project(in_right);
        if (const auto z = DepthAt(right_sweep, q)) {
          const Eigen::Vector3d back = InCamera(right_pose, left_pose, camera, q, *z);
          consistent = back.z() > 0 && (camera.Project(back) - p).norm() <= max_diff;
        }
      }
      if (!consistent) {
        sweep->status[k] = SweepStatus::kInconsistent;
        sweep->depth[k] = NAN;
      }
    }
}

}  // namespace

PlaneSweep SweepFamily(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                       const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                       const PlaneSweepOptions& options, const std::optional<Eigen::Vector3d>& world_normal) {
  if (left.width != right.width || left.height != right.height || left.width != camera.width || left.height != camera.height)
    throw std::invalid_argument("plane sweep: both images must have the camera's size");
  if (stride < 1 || rules.radius < 1) throw std::invalid_argument("plane sweep: stride and radius must be >= 1");
  options.Check();
  if (!(min_depth > 0 && max_depth > min_depth)) throw std::invalid_argument("plane sweep: need 0 < min_depth < max_depth");
  const auto in_camera = [&](const Pose& pose) -> Eigen::Vector3d {
    return world_normal ? Eigen::Vector3d(pose.rotation.conjugate() * *world_normal) : Eigen::Vector3d::UnitZ();
  };
  PlaneSweep sweep =
      SweepOneWay(left, right, left_pose, right_pose, camera, in_camera(left_pose), min_depth, max_depth, stride, rules, options);
  if (options.left_right_max_diff <= 0) return sweep;
  const auto range = RightDepths(sweep, left_pose, right_pose, camera);
  if (!range) return sweep;  // nothing matched: nothing to check
  const PlaneSweep back = SweepOneWay(right, left, right_pose, left_pose, camera, in_camera(right_pose), range->first,
                                      range->second, stride, rules, options);
  CheckLeftRight(back, left_pose, right_pose, camera, options.left_right_max_diff, &sweep);
  sweep.planes_swept += back.planes_swept;
  return sweep;
}

void MergeFamily(const PlaneSweep& other, const Pose& left_pose, const Pose& right_pose, const PinholeCamera& camera,
                 double agreement, PlaneSweep* merged) {
  if (other.columns != merged->columns || other.rows != merged->rows || other.stride != merged->stride ||
      other.status.size() != merged->status.size())
    throw std::invalid_argument("MergeFamily: the sweeps must be of one grid");
  const auto right_pixel = [&](const PlaneSweep& s, std::size_t k) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector2i p = s.Pixel(int(k % std::size_t(s.columns)), int(k / std::size_t(s.columns)));
    const Eigen::Vector3d x = InCamera(left_pose, right_pose, camera, p.cast<double>(), s.depth[k]);
    if (!(x.z() > 0)) return std::nullopt;
    return camera.Project(x);
  };
  const auto refuse = [&](std::size_t k, SweepStatus why) {
    merged->status[k] = why;
    merged->depth[k] = NAN;
  };
  for (std::size_t k = 0; k < merged->status.size(); ++k) {
    const SweepStatus mine = merged->status[k], theirs = other.status[k];
    if (mine == SweepStatus::kAmbiguous || mine == SweepStatus::kFamiliesDisagree) continue;  // refused for good
    if (theirs == SweepStatus::kAmbiguous) {
      refuse(k, SweepStatus::kAmbiguous);
      continue;
    }
    if (theirs != SweepStatus::kMatched) continue;
    if (mine == SweepStatus::kMatched) {
      const auto a = right_pixel(*merged, k), b = right_pixel(other, k);
      if (!a || !b || (*a - *b).norm() > agreement) {
        refuse(k, SweepStatus::kFamiliesDisagree);
        continue;
      }
      if (!(other.score[k] > merged->score[k])) continue;  // the first family on a tie
    }
    merged->status[k] = SweepStatus::kMatched;
    merged->depth[k] = other.depth[k];
    merged->score[k] = other.score[k];
    merged->plane_score[k] = other.plane_score[k];
    merged->normal[k] = other.normal[k] == Eigen::Vector3f::Zero() ? other.plane_normal.cast<float>() : other.normal[k];
  }
}

bool IsNewFamily(const Eigen::Vector3d& world_normal, const Pose& left_pose, const PinholeCamera& camera) {
  const Eigen::Vector3d n = left_pose.rotation.conjugate() * world_normal;
  if (n.z() >= kFamilySeparationCos) return false;  // the fronto-parallel family, nearly
  // n^T ray is affine in the pixel (ray z = 1): its largest value over the image is at a corner.
  for (const double u : {0.0, camera.width - 1.0})
    for (const double v : {0.0, camera.height - 1.0})
      if (n.dot(camera.PixelToRay(u, v)) >= kMinFacing) return true;
  return false;
}

std::vector<Eigen::Vector3d> DominantNormals(const PlaneSweep& sweep, const Pose& left_pose, const PinholeCamera& camera,
                                             const std::vector<Eigen::Vector3d>& excluded, int count, int min_support) {
  std::vector<std::size_t> matched;
  for (std::size_t k = 0; k < sweep.status.size(); ++k)
    if (sweep.status[k] == SweepStatus::kMatched) matched.push_back(k);
  constexpr std::size_t kMaxNormals = 4000;
  const std::size_t step = std::max<std::size_t>(1, (matched.size() + kMaxNormals - 1) / kMaxNormals);
  std::vector<Eigen::Vector3d> normals;  // world frame
  for (std::size_t m = 0; m < matched.size(); m += step) {
    const int i = int(matched[m] % std::size_t(sweep.columns)), j = int(matched[m] / std::size_t(sweep.columns));
    if (const auto n = FittedNormal(sweep, sweep.depth, camera, i, j, 2)) normals.push_back(left_pose.rotation * *n);
  }
  const double cluster = std::cos(10 * M_PI / 180), apart = kFamilySeparationCos;
  std::vector<Eigen::Vector3d> taken = excluded;
  taken.push_back(left_pose.rotation * Eigen::Vector3d::UnitZ());
  const auto far_from_taken = [&](const Eigen::Vector3d& d) {
    return std::all_of(taken.begin(), taken.end(), [&](const Eigen::Vector3d& t) { return d.dot(t) < apart; });
  };
  // Candidate directions: a Fibonacci sphere (deterministic, evenly spread; ~4.5 degrees apart).
  constexpr int kCandidates = 2000;
  std::vector<Eigen::Vector3d> candidates;
  for (int c = 0; c < kCandidates; ++c) {
    const double z = 1 - (2 * c + 1) / double(kCandidates), r = std::sqrt(1 - z * z);
    const double phi = c * M_PI * (3 - std::sqrt(5.0));
    candidates.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  std::vector<std::uint8_t> used(normals.size(), 0);
  std::vector<Eigen::Vector3d> found;
  for (int round = 0; int(found.size()) < count && round < 4 * count; ++round) {
    int best = -1, best_support = 0;
    for (int c = 0; c < kCandidates; ++c) {
      if (!far_from_taken(candidates[std::size_t(c)])) continue;
      int support = 0;
      for (std::size_t n = 0; n < normals.size(); ++n) support += !used[n] && normals[n].dot(candidates[std::size_t(c)]) >= cluster;
      if (support > best_support) best = c, best_support = support;
    }
    if (best < 0 || best_support < min_support) break;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t n = 0; n < normals.size(); ++n)
      if (!used[n] && normals[n].dot(candidates[std::size_t(best)]) >= cluster) mean += normals[n];
    const Eigen::Vector3d direction = mean.normalized();
    // The refined direction may have drifted towards one already taken: then it is no new family
    // (its support is spent all the same, so that the next round looks elsewhere).
    if (far_from_taken(direction)) found.push_back(direction);
    for (std::size_t n = 0; n < normals.size(); ++n) used[n] = used[n] || normals[n].dot(direction) >= apart;
    taken.push_back(direction);
  }
  return found;
}

PlaneSweep SweepPair(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                     const PinholeCamera& camera, double min_depth, double max_depth, int stride, const SweepRules& rules,
                     const PlaneSweepOptions& options) {
  PlaneSweep sweep =
      SweepFamily(left, right, left_pose, right_pose, camera, min_depth, max_depth, stride, rules, options, std::nullopt);
  const auto enough = [&] {
    if (options.enough_matches == 0) return false;
    return std::size_t(std::count(sweep.status.begin(), sweep.status.end(), SweepStatus::kMatched)) >= options.enough_matches;
  };
  const auto add_family = [&](const Eigen::Vector3d& normal) {
    const PlaneSweep family =
        SweepFamily(left, right, left_pose, right_pose, camera, min_depth, max_depth, stride, rules, options, normal);
    MergeFamily(family, left_pose, right_pose, camera, options.family_agreement, &sweep);
    sweep.planes_swept += family.planes_swept;
    ++sweep.families;
  };
  for (const Eigen::Vector3d& normal : options.world_normals) {
    if (enough()) return sweep;
    if (IsNewFamily(normal, left_pose, camera)) add_family(normal);
  }
  std::vector<Eigen::Vector3d> excluded = options.world_normals;
  if (options.feature_families > 0 && !enough()) {
    std::vector<Eigen::Vector3d> points;
    for (const FeatureMatch& m : EpipolarFeatureMatches(left, right, left_pose, right_pose, camera, min_depth, max_depth))
      points.push_back(m.point);
    std::vector<Eigen::Vector3d> not_new = excluded;
    not_new.push_back(left_pose.rotation * Eigen::Vector3d::UnitZ());  // the fronto-parallel family
    for (const Eigen::Vector3d& normal :
         DominantPlaneNormals(points, left_pose.position, not_new, options.feature_families,
                              options.min_feature_plane_points, options.feature_plane_tolerance)) {
      if (enough()) return sweep;
      excluded.push_back(normal);
      if (IsNewFamily(normal, left_pose, camera)) add_family(normal);
    }
  }
  if (options.estimated_families == 0 || enough()) return sweep;
  for (const Eigen::Vector3d& normal :
       DominantNormals(sweep, left_pose, camera, excluded, options.estimated_families, options.min_family_support)) {
    if (enough()) break;
    add_family(normal);
  }
  return sweep;
}

bool GapIsOcclusion(const std::vector<double>& plane_index, int columns, int rows, int i, int j, int radius,
                    int max_cells) {
  if (columns < 1 || rows < 1 || plane_index.size() != std::size_t(columns) * std::size_t(rows) || i < 0 || j < 0 ||
      i >= columns || j >= rows || !std::isfinite(plane_index[std::size_t(j) * std::size_t(columns) + std::size_t(i)]))
    throw std::invalid_argument("GapIsOcclusion: need a grid of columns x rows and a pixel of it with a depth");
  const auto index = [&](int a, int b) { return plane_index[std::size_t(b) * std::size_t(columns) + std::size_t(a)]; };
  const auto inside = [&](int a, int b) { return a >= 0 && b >= 0 && a < columns && b < rows; };
  const double own = index(i, j);
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (di == 0 && dj == 0) continue;
      int gap = 1;  // the first pixel without a depth along the walk
      while (gap <= radius && inside(i + gap * di, j + gap * dj) && std::isfinite(index(i + gap * di, j + gap * dj))) ++gap;
      if (gap > radius || !inside(i + gap * di, j + gap * dj)) continue;  // no gap this way
      const bool behind = inside(i - di, j - dj) && std::isfinite(index(i - di, j - dj));
      const double gradient = behind ? own - index(i - di, j - dj) : 0.0;
      int n = gap + 1;
      while (n <= gap + max_cells && inside(i + n * di, j + n * dj) && !std::isfinite(index(i + n * di, j + n * dj))) ++n;
      if (n > gap + max_cells || !inside(i + n * di, j + n * dj)) return true;  // the far side is unknown
      if (std::abs(index(i + n * di, j + n * dj) - (own + n * gradient)) > 1.0) return true;
    }
  return false;
}

double WarpedWindowZncc(const GrayImage& left, const Eigen::Vector2i& p, const GrayImage& right, const Eigen::Matrix3d& h,
                        int radius) {
  WindowPairSums sums;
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
      sums.Add(left.At(u, v), (1 - fy) * ((1 - fx) * right.At(x0, y0) + fx * right.At(x0 + 1, y0)) +
                                  fy * ((1 - fx) * right.At(x0, y0 + 1) + fx * right.At(x0 + 1, y0 + 1)));
    }
  return sums.Zncc(radius);
}

}  // namespace scenic
