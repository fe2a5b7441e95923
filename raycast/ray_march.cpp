#include "raycast/ray_march.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "geometry/option_check.h"
#include "raycast/nbv_cost.h"

namespace scenic {

DenseStateGrid::DenseStateGrid(const VoxelMap& map, int margin, bool probabilities) : resolution_(map.resolution()) {
  const std::optional<AlignedBox> bounds = map.KnownBounds();
  if (!bounds) return;
  const std::optional<VoxelKey> lo = map.KeyOf(bounds->min), hi = map.KeyOf(bounds->max);
  if (!lo || !hi) return;
  for (int a = 0; a < 3; ++a) {
    lo_[a] = int((*lo)[a]) - margin;
    hi_[a] = int((*hi)[a]) + margin;
    size_[a] = hi_[a] - lo_[a] + 1;
  }
  cells_.assign(std::size_t(size_[0]) * std::size_t(size_[1]) * std::size_t(size_[2]), std::uint8_t(VoxelState::kUnobserved));
  for (VoxelState state : {VoxelState::kEmpty, VoxelState::kOccupied})
    map.ForEachVoxel(state, [&](const VoxelKey& k) { cells_[Index(k[0], k[1], k[2])] = std::uint8_t(state); });
  if (!probabilities) return;
  probability_.assign(cells_.size(), 0.5f);
  const octomap::OcTree& tree = map.octree();
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const float p = float(it->getOccupancy());
    const unsigned size = 1u << (max_depth - it.getDepth());
    const VoxelKey base = it.getIndexKey();
    for (unsigned dz = 0; dz < size; ++dz)
      for (unsigned dy = 0; dy < size; ++dy)
        for (unsigned dx = 0; dx < size; ++dx) {
          const int x = base[0] + int(dx), y = base[1] + int(dy), z = base[2] + int(dz);
          if (x >= lo_[0] && y >= lo_[1] && z >= lo_[2] && x <= hi_[0] && y <= hi_[1] && z <= hi_[2])
            probability_[Index(x, y, z)] = p;
        }
  }
}

RayMarch MarchRay(const DenseStateGrid& grid, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                  double range, std::vector<std::uint64_t>* keys) {
  RayMarch march;
  march.voxels = WalkRay(grid, origin, direction, range, [&](int x, int y, int z, VoxelState state) {
    if (state == VoxelState::kOccupied) {
      march.hit_occupied = true;
      return false;
    }
    if (state == VoxelState::kUnobserved) {
      ++march.unobserved;
      if (keys) keys->push_back(PackKey(VoxelKey(std::uint16_t(x), std::uint16_t(y), std::uint16_t(z))));
    }
    return true;
  });
  return march;
}

void GainRays::Check() const {
  const OptionCheckFailure fail("GainRays");
  if (!(range > 0 && range < 100)) fail("range", range, "must be in (0, 100) m");
  if (rays_x < 1 || rays_x > 4096) fail("rays_x", rays_x, "must be in [1, 4096]");
  if (rays_y < 1 || rays_y > 4096) fail("rays_y", rays_y, "must be in [1, 4096]");
}

double UnobservedGain(const DenseStateGrid& grid, const Pose& pose, const PinholeCamera& camera,
                      const GainRays& options) {
  const Eigen::Matrix3d rotation = pose.rotation.toRotationMatrix();
  std::vector<std::uint64_t> keys;
  for (const Eigen::Vector3d& g : CameraRayGrid(camera, options.rays_x, options.rays_y))
    MarchRay(grid, pose.position, rotation * g, options.range, &keys);
  std::sort(keys.begin(), keys.end());
  const std::size_t distinct = std::size_t(std::unique(keys.begin(), keys.end()) - keys.begin());
  const double r = grid.resolution();
  return double(distinct) * r * r * r;
}

std::vector<double> UnobservedGains(const DenseStateGrid& grid, std::span<const Pose> poses, const PinholeCamera& camera,
                                    const GainRays& options) {
  options.Check();
  std::vector<double> gains(poses.size());
  tbb::parallel_for(std::size_t(0), poses.size(),
                    [&](std::size_t i) { gains[i] = UnobservedGain(grid, poses[i], camera, options); });
  return gains;
}

RayMarch ReferenceMarchRay(const VoxelMap& map, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           double range) {
  RayMarch march;
  const octomap::OcTree& tree = map.octree();
  const Eigen::Vector3d unit = direction.normalized();
  const Eigen::Vector3d last = origin + range * unit;
  const octomap::point3d o(float(origin.x()), float(origin.y()), float(origin.z()));
  const octomap::point3d e(float(last.x()), float(last.y()), float(last.z()));
  octomap::point3d hit;
  march.hit_occupied = tree.castRay(o, octomap::point3d(float(unit.x()), float(unit.y()), float(unit.z())), hit,
                                    /*ignoreUnknownCells=*/true, range);
  // The voxels of the segment in order (computeRayKeys stops before the end's voxel: added), up
  // to castRay's hit.
  octomap::KeyRay ray;
  tree.computeRayKeys(o, e, ray);
  std::vector<octomap::OcTreeKey> keys(ray.begin(), ray.end());
  keys.push_back(tree.coordToKey(e));
  const octomap::OcTreeKey hit_key = tree.coordToKey(hit);
  for (const octomap::OcTreeKey& k : keys) {
    ++march.voxels;
    if (march.hit_occupied && k == hit_key) break;
    if (map.StateOf(k) == VoxelState::kUnobserved) ++march.unobserved;
  }
  return march;
}

}  // namespace scenic
