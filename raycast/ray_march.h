// Ray marches that traverse unobserved space: what an exploration gain needs (the Embree scene
// stops every ray at the first voxel that is not empty). A dense snapshot of the map's voxel
// states over its known bounds turns each step into one array read; the march walks the voxels a
// ray crosses (Amanatides & Woo, as OctoMap's computeRayKeys), through empty and unobserved
// voxels, and stops at the first occupied one.
//
// Determinism: a view's gain is a count of distinct voxels, independent of thread count.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"
#include "geometry/voxel_map.h"

namespace scenic {

// The map's voxel states, densely, over its known bounds widened by `margin` voxels (outside it
// everything is unobserved). Built in one pass over the octree's leaves.
class DenseStateGrid {
 public:
  explicit DenseStateGrid(const VoxelMap& map, int margin = 2);
  VoxelState At(int x, int y, int z) const {  // key coordinates
    if (x < lo_[0] || y < lo_[1] || z < lo_[2] || x > hi_[0] || y > hi_[1] || z > hi_[2]) return VoxelState::kUnobserved;
    return VoxelState(cells_[(std::size_t(z - lo_[2]) * std::size_t(size_[1]) + std::size_t(y - lo_[1])) * std::size_t(size_[0]) +
                             std::size_t(x - lo_[0])]);
  }
  double resolution() const { return resolution_; }

 private:
  double resolution_;
  int lo_[3] = {0, 0, 0}, hi_[3] = {-1, -1, -1}, size_[3] = {0, 0, 0};
  std::vector<std::uint8_t> cells_;
};

struct RayMarch {
  std::uint32_t unobserved = 0;  // unobserved voxels crossed before an occupied one (or the range)
  std::uint32_t voxels = 0;      // voxels crossed (the start voxel included)
  bool hit_occupied = false;
};

// Marches from `origin` along `direction` (any length; normalised here) for `range` metres,
// counting unobserved voxels until the first occupied voxel (not counted). If `keys` is given,
// the packed keys of the unobserved voxels are appended to it.
RayMarch MarchRay(const DenseStateGrid& grid, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                  double range, std::vector<std::uint64_t>* keys = nullptr);

struct UnobservedGainOptions {
  double range = 1.5;  // metres: how far a camera's gain reaches (nbvplanner's gain/range)
  int rays_x = 32, rays_y = 24;  // the ray grid over the image (cell centres, as the NBV cost's)
  void Check() const;
};

// The unmapped volume a camera at `pose` would see (Bircher et al. 2016's gain, unmapped weight
// 1, the others 0): the number of distinct unobserved voxels that some ray of the grid reaches
// within the range through empty or unobserved space, times the voxel volume (m^3).
double UnobservedGain(const DenseStateGrid& grid, const Pose& pose, const PinholeCamera& camera,
                      const UnobservedGainOptions& options);
// The same for many poses, in parallel over poses (TBB).
std::vector<double> UnobservedGains(const DenseStateGrid& grid, std::span<const Pose> poses, const PinholeCamera& camera,
                                    const UnobservedGainOptions& options);

// ---- Reference: OctoMap ------------------------------------------------------------------------
// The same march the obvious way: OctoMap's castRay with ignoreUnknownCells = true to find the
// first occupied voxel within the range, then computeRayKeys from the origin to it (or to the
// range's end) to list the voxels crossed; the oracle of the tests and the benchmark's peer.
RayMarch ReferenceMarchRay(const VoxelMap& map, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           double range);

}  // namespace scenic
