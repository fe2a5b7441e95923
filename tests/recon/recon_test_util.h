// Rendering helpers for the reconstruction tests.
#pragma once

#include "raycast/renderer.h"
#include "recon/plane_sweep.h"
#include "recon/synthetic_sensor.h"

namespace scenic {

inline GrayImage ToGray(const RenderedImage& image) { return {image.width, image.height, image.gray}; }
inline DepthImage ToDepth(const RenderedImage& image) { return {image.width, image.height, image.depth}; }

// A large textured plane z = 0 (seen from above) as two triangles.
inline TriangleMesh GroundPlane() {
  TriangleMesh plane;
  plane.vertices = {{-30, -30, 0}, {30, -30, 0}, {30, 30, 0}, {-30, 30, 0}};
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  return plane;
}

// Looking straight down from height h at (x, y), image +X along world +X.
inline Pose LookingDown(double x, double y, double h) {
  // Pitch -90 degrees: optical axis -Z; with yaw pi/2 the image's right is world +X.
  return Pose::FromPositionYawPitch({x, y, h}, M_PI / 2, -M_PI / 2);
}

// Calls visit(k, pixel) for each matched grid pixel of the sweep, in grid order; returns how many.
template <typename Visit>
int ForEachMatch(const PlaneSweep& sweep, Visit visit) {
  int matched = 0;
  for (int j = 0; j < sweep.rows; ++j)
    for (int i = 0; i < sweep.columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i);
      if (sweep.status[k] != SweepStatus::kMatched) continue;
      ++matched;
      visit(k, sweep.Pixel(i, j));
    }
  return matched;
}

}  // namespace scenic
