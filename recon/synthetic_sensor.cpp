#include "recon/synthetic_sensor.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include <Eigen/Cholesky>

namespace scenic {

ReconstructionResult SimulatePair(const DepthImage& left_depth, const DepthImage& right_depth, const Pose& left_pose,
                                  const Pose& right_pose, const PinholeCamera& camera,
                                  const ReconstructionOptions& options, std::uint64_t seed,
                                  std::vector<Eigen::Vector3d>* exact_points) {
  options.Check();
  camera.Check();
  for (const DepthImage* d : {&left_depth, &right_depth}) {
    if (d->width != camera.width || d->height != camera.height ||
        d->depth.size() != std::size_t(camera.width) * std::size_t(camera.height))
      throw std::invalid_argument("SimulatePair: depth image size differs from the camera's");
  }
  if (!left_pose.IsFinite() || !right_pose.IsFinite()) throw std::invalid_argument("SimulatePair: pose is not finite");
  ReconstructionResult result;
  result.report.degenerate_reason = DegenerateGeometryReason(left_pose, right_pose, options);
  if (!result.report.degenerate_reason.empty()) return result;
  const int stride = SamplingStride(camera, options.point_budget);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> matches;
  ReconstructionReport& report = result.report;
  for (int v = stride / 2; v < camera.height; v += stride) {
    for (int u = stride / 2; u < camera.width; u += stride) {
      ++report.pixels_sampled;
      const float z = left_depth.At(u, v);
      if (!(z > 0)) {
        ++report.rejected_low_texture;  // nothing there to see
        continue;
      }
      const Eigen::Vector3d world = left_pose.CameraToWorld(z * camera.PixelToRay(u, v));
      const Eigen::Vector3d in_right = right_pose.WorldToCamera(world);
      if (in_right.z() <= 0) {
        ++report.rejected_out_of_image;
        continue;
      }
      const Eigen::Vector2d b = camera.Project(in_right);
      const int bu = int(std::lround(b.x())), bv = int(std::lround(b.y()));
      if (bu < 0 || bv < 0 || bu >= camera.width || bv >= camera.height) {
        ++report.rejected_out_of_image;
        continue;
      }
      // Occlusion: the right view must see this surface (its depth there agrees to 1 %).
      const float seen = right_depth.At(bu, bv);
      if (!(seen > 0) || std::abs(double(seen) - in_right.z()) > 0.01 * in_right.z() + 0.005) {
        ++report.rejected_forward_backward;  // what matching would reject: not visible in both
        continue;
      }
      matches.emplace_back(Eigen::Vector2d(u, v), b);
    }
  }
  report.matched = matches.size();
  TriangulateMatches(camera, left_pose, right_pose, matches, options, &result);
  if (exact_points) *exact_points = result.points;
  // Perturb each (exact) point with a draw from its own covariance.
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (std::size_t i = 0; i < result.points.size(); ++i) {
    const Eigen::LLT<Eigen::Matrix3d> llt(result.covariances[i]);
    const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
    result.points[i] += llt.matrixL() * z;
  }
  return result;
}

}  // namespace scenic
