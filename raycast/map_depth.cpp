#include "raycast/map_depth.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "geometry/option_check.h"

namespace scenic {

void KnownDepthOptions::Check() const {
  const OptionCheckFailure fail("KnownDepthOptions");
  if (columns < 1 || columns > 1024) fail("columns", columns, "must be in [1, 1024]");
  if (rows < 1 || rows > 1024) fail("rows", rows, "must be in [1, 1024]");
  if (!(min_known_share > 0 && min_known_share <= 1)) fail("min_known_share", min_known_share, "must be in (0, 1]");
}

std::optional<DepthRange> KnownDepthRange(const MapScene& scene, const Pose& pose, const PinholeCamera& camera,
                                          const KnownDepthOptions& options) {
  options.Check();
  camera.Check();
  if (!pose.IsFinite()) throw std::invalid_argument("KnownDepthRange: pose is not finite");
  MapIntersectContext context;
  InitMapIntersectContext(&context, scene, false);
  const Eigen::Vector3f origin = pose.position.cast<float>();
  const Eigen::Matrix3f rotation = pose.rotation.toRotationMatrix().cast<float>();
  int known = 0;
  DepthRange range{INFINITY, -INFINITY};
  for (int r = 0; r < options.rows; ++r)
    for (int c = 0; c < options.columns; ++c) {
      const double u = (c + 0.5) * camera.width / options.columns - 0.5, v = (r + 0.5) * camera.height / options.rows - 0.5;
      // z = 1 in the camera: the distance along the ray is the depth along the optical axis.
      const Eigen::Vector3f d = rotation * camera.PixelToRay(u, v).cast<float>();
      const RTCRayHit rh = CastMapRay(scene, &context, origin, d, float(camera.near), float(camera.far));
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      if (scene.Resolve(rh.hit).box->kind != std::uint8_t(HitKind::kOccupied)) continue;
      ++known;
      range.min = std::min(range.min, double(rh.ray.tfar));
      range.max = std::max(range.max, double(rh.ray.tfar));
    }
  if (known < options.min_known_share * options.rows * options.columns) return std::nullopt;
  range.max = std::min(range.max + std::sqrt(3.0) * scene.resolution(), camera.far);
  return range;
}

}  // namespace scenic
