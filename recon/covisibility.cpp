#include "recon/covisibility.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "recon/photometric.h"
#include "recon/plane_sweep.h"

namespace scenic {
namespace {

bool SeenByRight(const Eigen::Vector3d& world, const DepthImage& right_depth, const Pose& right,
                 const PinholeCamera& camera) {
  const Eigen::Vector3d x = right.WorldToCamera(world);
  if (!(x.z() > 0)) return false;
  const Eigen::Vector2d q = camera.Project(x);
  if (!(q.x() >= 0 && q.y() >= 0 && q.x() <= camera.width - 1 && q.y() <= camera.height - 1)) return false;
  const int u0 = std::min(int(q.x()), camera.width - 2), v0 = std::min(int(q.y()), camera.height - 2);
  const double tolerance = kCovisibleDepthTolerance * x.z() + 0.01;
  for (int dv = 0; dv < 2; ++dv)
    for (int du = 0; du < 2; ++du) {
      const float d = right_depth.At(u0 + du, v0 + dv);
      if (d > 0 && std::abs(d - x.z()) <= tolerance) return true;
    }
  return false;
}

void CheckSizes(const PinholeCamera& camera, const DepthImage& left_depth, const DepthImage& right_depth,
                const GrayImage& left_gray, const char* who) {
  const std::size_t n = std::size_t(camera.width) * std::size_t(camera.height);
  if (left_depth.depth.size() != n || right_depth.depth.size() != n || left_gray.pixels.size() != n ||
      left_depth.width != camera.width || right_depth.width != camera.width || left_gray.width != camera.width)
    throw std::invalid_argument(std::string(who) + ": image sizes differ from the camera's");
}

// The left camera's point on pixel (u, v) (nullopt without depth).
std::optional<Eigen::Vector3d> LeftPoint(const DepthImage& depth, const PinholeCamera& camera, int u, int v) {
  const float z = depth.At(u, v);
  if (!(z > 0)) return std::nullopt;
  return double(z) * camera.PixelToRay(u, v);
}

// The plane (unit normal n facing the camera's side so that n^T X = distance > 0) through the
// window of radius r around (u, v), from the points at its ends along both axes, when every pixel
// of the window lies on it within kTruePlaneTolerance of its depth.
std::optional<std::pair<Eigen::Vector3d, double>> WindowPlane(const DepthImage& depth, const PinholeCamera& camera,
                                                              int u, int v, int r) {
  if (u < r || v < r || u + r >= camera.width || v + r >= camera.height) return std::nullopt;
  const auto x0 = LeftPoint(depth, camera, u - r, v), x1 = LeftPoint(depth, camera, u + r, v);
  const auto y0 = LeftPoint(depth, camera, u, v - r), y1 = LeftPoint(depth, camera, u, v + r);
  const auto centre = LeftPoint(depth, camera, u, v);
  if (!x0 || !x1 || !y0 || !y1 || !centre) return std::nullopt;
  Eigen::Vector3d n = (*x1 - *x0).cross(*y1 - *y0);
  if (!(n.norm() > 0)) return std::nullopt;
  n.normalize();
  double distance = n.dot(*centre);
  if (distance < 0) n = -n, distance = -distance;
  if (!(distance > 0)) return std::nullopt;  // seen edge-on
  for (int dv = -r; dv <= r; ++dv)
    for (int du = -r; du <= r; ++du) {
      const float z = depth.At(u + du, v + dv);
      const Eigen::Vector3d ray = camera.PixelToRay(u + du, v + dv);  // z = 1
      const double on_plane = distance / n.dot(ray);                   // the plane's depth on that ray
      if (!(z > 0) || !(on_plane > 0) || std::abs(double(z) - on_plane) > kTruePlaneTolerance * on_plane) return std::nullopt;
    }
  return std::make_pair(n, distance);
}

// max(s, 1 / s), s = sqrt |det J| of the homography h's Jacobian at left pixel (u, v).
double ScaleChange(const Eigen::Matrix3d& h, double u, double v) {
  const Eigen::Vector3d x = h * Eigen::Vector3d(u, v, 1.0);
  const double qx = x.x() / x.z(), qy = x.y() / x.z();
  const double j00 = (h(0, 0) - qx * h(2, 0)) / x.z(), j01 = (h(0, 1) - qx * h(2, 1)) / x.z();
  const double j10 = (h(1, 0) - qy * h(2, 0)) / x.z(), j11 = (h(1, 1) - qy * h(2, 1)) / x.z();
  const double s = std::sqrt(std::abs(j00 * j11 - j01 * j10));
  return std::max(s, 1.0 / s);
}

double Median(std::vector<double> values) {
  if (values.empty()) return NAN;
  const auto middle = values.begin() + std::ptrdiff_t(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace

bool IsCovisible(const DepthImage& left_depth, const DepthImage& right_depth, const Pose& left, const Pose& right,
                 const PinholeCamera& camera, int u, int v) {
  const float z = left_depth.At(u, v);
  return z > 0 && SeenByRight(left.CameraToWorld(double(z) * camera.PixelToRay(u, v)), right_depth, right, camera);
}

double Covisibility::Recall(const ReconstructionReport& report) const {
  return covisible_textured ? double(report.kept + report.dropped_by_budget) / double(covisible_textured) : 0.0;
}

Covisibility MeasureCovisibility(const DepthImage& left_depth, const DepthImage& right_depth, const GrayImage& left_gray,
                                 const Pose& left, const Pose& right, const PinholeCamera& camera,
                                 const ReconstructionOptions& options) {
  CheckSizes(camera, left_depth, right_depth, left_gray, "MeasureCovisibility");
  const std::vector<float> gradient = GradientMagnitude(left_gray);
  const int stride = SamplingStride(camera, options.point_budget);
  Covisibility c;
  for (int v = stride / 2; v < camera.height; v += stride)
    for (int u = stride / 2; u < camera.width; u += stride) {
      ++c.sampled;
      if (!IsCovisible(left_depth, right_depth, left, right, camera, u, v)) continue;
      ++c.covisible;
      if (gradient[std::size_t(v) * std::size_t(camera.width) + std::size_t(u)] >= options.min_gradient) ++c.covisible_textured;
    }
  return c;
}

TruePlaneWindows MeasureTruePlaneWindows(const DepthImage& left_depth, const DepthImage& right_depth,
                                         const GrayImage& left_gray, const GrayImage& right_gray, const Pose& left,
                                         const Pose& right, const PinholeCamera& camera,
                                         const ReconstructionOptions& options, int subsample) {
  CheckSizes(camera, left_depth, right_depth, left_gray, "MeasureTruePlaneWindows");
  if (right_gray.pixels.size() != left_gray.pixels.size() || right_gray.width != camera.width)
    throw std::invalid_argument("MeasureTruePlaneWindows: image sizes differ from the camera's");
  if (subsample < 1) throw std::invalid_argument("MeasureTruePlaneWindows: subsample must be >= 1");
  const int r = options.zncc_radius;
  if (r < 1) throw std::invalid_argument("MeasureTruePlaneWindows: zncc_radius must be >= 1");
  const std::vector<float> gradient = GradientMagnitude(left_gray);
  const int step = SamplingStride(camera, options.point_budget) * subsample;
  const PlaneHomographies homographies(left, right, camera);
  // Rows of centres in parallel, each into its own list, gathered in row order: deterministic.
  const int rows = (camera.height - step / 2 + step - 1) / step;
  std::vector<std::vector<std::pair<double, double>>> scored(std::size_t(std::max(rows, 0)));
  tbb::parallel_for(0, rows, [&](int row) {
    const int v = step / 2 + row * step;
    for (int u = step / 2; u < camera.width; u += step) {
      if (gradient[std::size_t(v) * std::size_t(camera.width) + std::size_t(u)] < options.min_gradient) continue;
      if (!IsCovisible(left_depth, right_depth, left, right, camera, u, v)) continue;
      const auto plane = WindowPlane(left_depth, camera, u, v, r);
      if (!plane) continue;
      const Eigen::Matrix3d h = homographies.Of(plane->first, plane->second);
      const double zncc = WarpedWindowZncc(left_gray, {u, v}, right_gray, h, r);
      if (std::isfinite(zncc)) scored[std::size_t(row)].emplace_back(zncc, ScaleChange(h, u, v));
    }
  });
  std::vector<double> znccs, scales;
  for (const auto& row : scored)
    for (const auto& [zncc, scale] : row) znccs.push_back(zncc), scales.push_back(scale);
  TruePlaneWindows t;
  t.windows = znccs.size();
  t.passing = std::size_t(std::count_if(znccs.begin(), znccs.end(), [&](double z) { return z >= options.min_zncc; }));
  t.median_zncc = Median(znccs);
  t.median_scale_change = Median(scales);
  return t;
}

}  // namespace scenic
