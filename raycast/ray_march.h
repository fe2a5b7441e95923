// Ray marches that traverse unobserved space: what an exploration gain needs (the Embree scene
// stops every ray at the first voxel that is not empty). A dense snapshot of the map's voxel
// states over its known bounds turns each step into one array read; the march walks the voxels a
// ray crosses (Amanatides & Woo, as OctoMap's computeRayKeys), through empty and unobserved
// voxels, and stops at the first occupied one.
//
// Determinism: a view's gain is a count of distinct voxels, independent of thread count.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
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
  // With `probabilities`, each known voxel's occupancy probability is kept too (entropy gains).
  explicit DenseStateGrid(const VoxelMap& map, int margin = 2, bool probabilities = false);
  VoxelState At(int x, int y, int z) const {  // key coordinates
    if (x < lo_[0] || y < lo_[1] || z < lo_[2] || x > hi_[0] || y > hi_[1] || z > hi_[2]) return VoxelState::kUnobserved;
    return VoxelState(cells_[(std::size_t(z - lo_[2]) * std::size_t(size_[1]) + std::size_t(y - lo_[1])) * std::size_t(size_[0]) +
                             std::size_t(x - lo_[0])]);
  }
  // Occupancy probability (0.5 for unobserved voxels); requires `probabilities`.
  float Probability(int x, int y, int z) const {
    if (x < lo_[0] || y < lo_[1] || z < lo_[2] || x > hi_[0] || y > hi_[1] || z > hi_[2]) return 0.5f;
    return probability_[Index(x, y, z)];
  }
  double resolution() const { return resolution_; }

 private:
  std::size_t Index(int x, int y, int z) const {
    return (std::size_t(z - lo_[2]) * std::size_t(size_[1]) + std::size_t(y - lo_[1])) * std::size_t(size_[0]) +
           std::size_t(x - lo_[0]);
  }
  double resolution_;
  int lo_[3] = {0, 0, 0}, hi_[3] = {-1, -1, -1}, size_[3] = {0, 0, 0};
  std::vector<std::uint8_t> cells_;
  std::vector<float> probability_;
};

// Calls fn(x, y, z, state) (key coordinates) for each voxel a ray from `origin` along `direction`
// crosses, in order, from the origin's voxel, while the voxel is entered within `range` metres
// and fn returns true (Amanatides & Woo). Returns the voxels visited.
template <typename Fn>
std::uint32_t WalkRay(const DenseStateGrid& grid, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      double range, Fn&& fn);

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

// The rays of a gain: a grid over the image (cell centres, as the NBV cost's) and how far they
// reach. Shared by the unmapped-volume gain below and the per-ray gains of exploration_gain.h.
struct GainRays {
  double range = 1.5;  // metres (nbvplanner's gain/range)
  int rays_x = 32, rays_y = 24;
  void Check() const;
};

// The unmapped volume a camera at `pose` would see (Bircher et al. 2016's gain, unmapped weight
// 1, the others 0): the number of distinct unobserved voxels that some ray of the grid reaches
// within the range through empty or unobserved space, times the voxel volume (m^3).
double UnobservedGain(const DenseStateGrid& grid, const Pose& pose, const PinholeCamera& camera,
                      const GainRays& options);
// The same for many poses, in parallel over poses (TBB).
std::vector<double> UnobservedGains(const DenseStateGrid& grid, std::span<const Pose> poses, const PinholeCamera& camera,
                                    const GainRays& options);

// ---- Reference: OctoMap ------------------------------------------------------------------------
// The same march the obvious way: OctoMap's castRay with ignoreUnknownCells = true to find the
// first occupied voxel within the range, then computeRayKeys from the origin to it (or to the
// range's end) to list the voxels crossed; the oracle of the tests and the benchmark's peer.
RayMarch ReferenceMarchRay(const VoxelMap& map, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           double range);

template <typename Fn>
std::uint32_t WalkRay(const DenseStateGrid& grid, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      double range, Fn&& fn) {
  const double r = grid.resolution();
  const std::optional<VoxelKey> start = KeyAtResolution(r, origin);
  const Eigen::Vector3d unit = direction.normalized();
  if (!start || !unit.allFinite()) return 0;
  int key[3] = {int((*start)[0]), int((*start)[1]), int((*start)[2])};
  int step[3];
  double t_max[3], t_delta[3];
  const Eigen::Vector3d centre = CentreAtResolution(r, *start);
  for (int a = 0; a < 3; ++a) {
    step[a] = unit(a) > 0 ? 1 : unit(a) < 0 ? -1 : 0;
    if (step[a] != 0) {
      t_max[a] = (centre(a) + step[a] * 0.5 * r - origin(a)) / unit(a);
      t_delta[a] = r / std::abs(unit(a));
    } else {
      t_max[a] = t_delta[a] = 1e300;
    }
  }
  std::uint32_t visited = 0;
  for (double t = 0; t <= range;) {
    ++visited;
    if (!fn(key[0], key[1], key[2], grid.At(key[0], key[1], key[2]))) break;
    const int dim = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    t = t_max[dim];
    t_max[dim] += t_delta[dim];
    key[dim] += step[dim];
    if (key[dim] < 0 || key[dim] > 65535) break;
  }
  return visited;
}

}  // namespace scenic
