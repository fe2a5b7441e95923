#include "recon/covisibility.h"

#include <cmath>
#include <stdexcept>

#include "recon/photometric.h"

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
  const std::size_t n = std::size_t(camera.width) * std::size_t(camera.height);
  if (left_depth.depth.size() != n || right_depth.depth.size() != n || left_gray.pixels.size() != n ||
      left_depth.width != camera.width || right_depth.width != camera.width || left_gray.width != camera.width)
    throw std::invalid_argument("MeasureCovisibility: image sizes differ from the camera's");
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

}  // namespace scenic
