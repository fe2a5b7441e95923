// Rendering of simulated camera images: 8-bit grayscale with a procedural solid texture that
// dense matching can lock onto, and a float depth image.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "raycast/mesh_scene.h"

namespace scenic {

struct RenderOptions {
  std::uint64_t texture_seed = 1;  // the texture is a function of world position and this seed
  // Band-limited value noise: octave wavelengths in metres, from coarse to fine; an octave fades
  // out where its wavelength drops below ~2 pixels, so distant surfaces do not alias.
  double coarsest_wavelength = 0.4;
  int octaves = 10;  // at most; octaves finer than ~2 pixels are skipped, so near surfaces get more
  double ambient = 0.25;  // shading: ambient + headlight + key light from above
  int threads = 0;        // 0 = all available
  bool depth_only = false;  // skip texture and shading (gray stays 0): depth for the synthetic sensor
  void Check() const;
};

struct RenderedImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> gray;  // row-major, width x height
  std::vector<float> depth;        // z-depth in metres; 0 where nothing was hit within [near, far]
  std::uint8_t Gray(int u, int v) const { return gray[std::size_t(v) * std::size_t(width) + std::size_t(u)]; }
  float Depth(int u, int v) const { return depth[std::size_t(v) * std::size_t(width) + std::size_t(u)]; }
};

// Albedo in [0.05, 0.95] of the procedural texture at a world point, with octaves whose
// wavelength is below 2 x `footprint` (metres per pixel) faded out.
double TextureAlbedo(const Eigen::Vector3d& world, double footprint, const RenderOptions& options);

// Renders the scene as seen by `camera` at `pose`, in parallel over rows. Deterministic.
// Throws std::invalid_argument for a non-finite pose or a camera that fails Check().
RenderedImage Render(const MeshScene& scene, const Pose& pose, const PinholeCamera& camera,
                     const RenderOptions& options = {});

}  // namespace scenic
