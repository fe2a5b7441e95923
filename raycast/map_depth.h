// The depths of the surfaces the map already holds in a camera's view: the rectified stereo path
// searches their disparities instead of the camera's whole [near, far] (issue 13, "the disparity
// range from the map's depth").
#pragma once

#include <optional>

#include "geometry/types.h"
#include "raycast/map_scene.h"

namespace scenic {

struct KnownDepthOptions {
  int columns = 32, rows = 24;   // the grid of rays through the image (pixel centres of its cells)
  double min_known_share = 0.95; // of the rays that must end on an occupied voxel
  void Check() const;            // throws std::invalid_argument naming the field
};

struct DepthRange {
  double min = 0, max = 0;  // metres along the optical axis
};

// The smallest and largest depth at which the grid's rays meet an occupied voxel within the
// camera's [near, far], the largest widened by the voxel's diagonal (a ray enters a voxel up to
// that far in front of the surface it holds); nullopt when under `min_known_share` of the rays end
// on an occupied voxel: a ray that meets a frontier voxel or nothing leaves the depth there
// unknown, and a range taken from the other rays could exclude the surface it would have seen.
// Surfaces between the grid's rays may lie outside the range: its user widens it (recon's
// known_depth_margin). Deterministic.
std::optional<DepthRange> KnownDepthRange(const MapScene& scene, const Pose& pose, const PinholeCamera& camera,
                                          const KnownDepthOptions& options = {});

}  // namespace scenic
