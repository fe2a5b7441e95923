#include "geometry/navigability.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace scenic {

void NavigabilityOptions::Check() const {
  if (!std::isfinite(robot_radius) || robot_radius < 0) {
    std::ostringstream message;
    message << "NavigabilityOptions.robot_radius must be finite and >= 0, got " << robot_radius;
    throw std::invalid_argument(message.str());
  }
}

Navigability::Navigability(const VoxelMap& map, const NavigabilityOptions& options)
    : map_(map), options_(options) {
  options_.Check();
  clearance_ = options_.robot_radius + map.resolution() * std::sqrt(3.0) / 2.0;
}

bool Navigability::IsFreeWithClearance(const Eigen::Vector3d& position, double clearance) const {
  const std::optional<VoxelKey> key = map_.KeyOf(position);
  if (!key) return false;
  const VoxelState state = map_.StateOf(*key);
  if (state == VoxelState::kOccupied) return false;
  if (options_.unobserved_is_obstacle && state == VoxelState::kUnobserved) return false;
  if (map_.occupied_index().AnyWithinRadius(position, clearance)) return false;
  if (options_.unobserved_is_obstacle && map_.frontier_index().AnyWithinRadius(position, clearance))
    return false;
  return true;
}

bool Navigability::IsPositionFree(const Eigen::Vector3d& position) const {
  return IsFreeWithClearance(position, clearance_);
}

bool Navigability::IsMotionFree(const Eigen::Vector3d& from, const Eigen::Vector3d& to) const {
  if (!from.allFinite() || !to.allFinite()) return false;
  const double length = (to - from).norm();
  const double max_step = map_.resolution() / 2.0;
  const int steps = std::max(1, int(std::ceil(length / max_step)));
  const double step = length / steps;
  // Every point of the segment lies within step / 2 of a sample.
  const double inflated = clearance_ + step / 2.0;
  for (int i = 0; i <= steps; ++i) {
    const double t = double(i) / steps;
    if (!IsFreeWithClearance(from + t * (to - from), inflated)) return false;
  }
  return true;
}

bool Navigability::Reachable::Contains(const VoxelKey& key) const {
  return std::binary_search(voxels.begin(), voxels.end(), PackKey(key));
}

void SquaredDistanceTransform3d(std::vector<float>* grid, int nx, int ny, int nz) {
  const int n_max = std::max({nx, ny, nz});
  const auto line = std::size_t(n_max);
  std::vector<float> f(line), d(line), z(line + 1);
  std::vector<int> v(line);
  const float inf = std::numeric_limits<float>::infinity();
  // One pass of the 1D lower-envelope-of-parabolas transform along a strided line.
  auto transform_line = [&](float* data, int n, std::ptrdiff_t stride) {
    for (int q = 0; q < n; ++q) f[q] = data[q * stride];
    // Lower envelope of the parabolas (x - q)^2 + f[q] over the cells with a finite f[q].
    int k = -1;
    for (int q = 0; q < n; ++q) {
      if (f[q] == inf) continue;
      if (k < 0) {
        k = 0;
        v[0] = q;
        z[0] = -inf;
        z[1] = inf;
        continue;
      }
      float s;
      while (true) {
        const int p = v[k];
        s = ((f[q] + float(q) * float(q)) - (f[p] + float(p) * float(p))) / (2.0f * float(q - p));
        if (s > z[k]) break;
        --k;  // terminates: z[0] = -inf
      }
      ++k;
      v[k] = q;
      z[k] = s;
      z[k + 1] = inf;
    }
    if (k < 0) return;  // no obstacle on this line: stays +inf
    k = 0;
    for (int q = 0; q < n; ++q) {
      while (z[k + 1] < float(q)) ++k;
      const float diff = float(q - v[k]);
      d[q] = diff * diff + f[v[k]];
    }
    for (int q = 0; q < n; ++q) data[q * stride] = d[q];
  };
  float* data = grid->data();
  const std::ptrdiff_t sx = 1, sy = nx, sz = std::ptrdiff_t(nx) * ny;
  for (int zi = 0; zi < nz; ++zi)
    for (int yi = 0; yi < ny; ++yi) transform_line(data + yi * sy + zi * sz, nx, sx);
  for (int zi = 0; zi < nz; ++zi)
    for (int xi = 0; xi < nx; ++xi) transform_line(data + xi * sx + zi * sz, ny, sy);
  for (int yi = 0; yi < ny; ++yi)
    for (int xi = 0; xi < nx; ++xi) transform_line(data + xi * sx + yi * sy, nz, sz);
}

Navigability::FreeGrid Navigability::ComputeFreeGrid() const {
  FreeGrid grid;
  grid.options = options_;
  grid.resolution = map_.resolution();
  const std::optional<AlignedBox> bounds = map_.KnownBounds();
  if (!bounds) return grid;
  const std::optional<VoxelKey> lo_key = map_.KeyOf(bounds->min + Eigen::Vector3d::Constant(map_.resolution() / 2));
  const std::optional<VoxelKey> hi_key = map_.KeyOf(bounds->max - Eigen::Vector3d::Constant(map_.resolution() / 2));
  if (!lo_key || !hi_key) return grid;
  const int margin = 1;
  int* lo = grid.lo;
  int* dims = grid.dims;
  for (int a = 0; a < 3; ++a) {
    lo[a] = int((*lo_key)[a]) - margin;
    dims[a] = int((*hi_key)[a]) - int((*lo_key)[a]) + 1 + 2 * margin;
  }
  const std::size_t n = std::size_t(dims[0]) * dims[1] * dims[2];
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> distance(n, inf);
  std::vector<std::uint8_t>& navigable = grid.navigable;
  navigable.assign(n, 0);
  map_.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& k) { distance[grid.IndexOf(k)] = 0.0f; });
  map_.ForEachVoxel(VoxelState::kEmpty, [&](const VoxelKey& k) { navigable[grid.IndexOf(k)] = 1; });
  if (options_.unobserved_is_obstacle) {
    for (std::uint64_t packed : map_.frontier()) {
      const VoxelKey k = UnpackKey(packed);
      if (grid.Contains(k)) distance[grid.IndexOf(k)] = 0.0f;
    }
  }
  SquaredDistanceTransform3d(&distance, dims[0], dims[1], dims[2]);
  const double clearance_cells = clearance_ / map_.resolution();
  const float threshold = float(clearance_cells * clearance_cells);
  // Free iff no obstacle centre within the clearance (inclusive), as IsPositionFree.
  for (std::size_t i = 0; i < n; ++i) navigable[i] = navigable[i] && distance[i] > threshold;
  grid.valid = true;
  return grid;
}

Navigability::Reachable Navigability::ReachableFrom(const Eigen::Vector3d& start) const {
  return ReachableFrom(ComputeFreeGrid(), start);
}

Navigability::Reachable Navigability::ReachableFrom(const FreeGrid& grid, const Eigen::Vector3d& start) const {
  if (grid.options.robot_radius != options_.robot_radius ||
      grid.options.unobserved_is_obstacle != options_.unobserved_is_obstacle || grid.resolution != map_.resolution())
    throw std::invalid_argument("Navigability::ReachableFrom: the free grid was computed with other options or resolution");
  Reachable result;
  const std::optional<VoxelKey> start_key = map_.KeyOf(start);
  if (!start_key || !grid.valid || !grid.Contains(*start_key)) {
    result.status = ReachStatus::kStartOutsideMap;
    return result;
  }
  const int* lo = grid.lo;
  const int* dims = grid.dims;
  const std::size_t n = grid.navigable.size();
  auto navigable = [&](std::size_t i) { return grid.navigable[i] != 0; };

  const std::size_t start_index = grid.IndexOf(*start_key);
  if (!navigable(start_index)) {
    result.status = ReachStatus::kStartBlocked;
    return result;
  }
  // Breadth-first search with a plain vector as the queue; the result is then read off the
  // visited grid in index order, which is PackKey order (z, then y, then x): no sort needed.
  std::vector<std::uint8_t> seen(n, 0);
  std::vector<std::size_t> queue;
  queue.reserve(1024);
  queue.push_back(start_index);
  seen[start_index] = 1;
  const std::ptrdiff_t strides[3] = {1, dims[0], std::ptrdiff_t(dims[0]) * dims[1]};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t i = queue[head];
    const int c[3] = {int(i % std::size_t(dims[0])), int((i / std::size_t(dims[0])) % std::size_t(dims[1])),
                      int(i / (std::size_t(dims[0]) * dims[1]))};
    for (int a = 0; a < 3; ++a) {
      for (int s : {-1, 1}) {
        const int na = c[a] + s;
        if (na < 0 || na >= dims[a]) continue;
        const std::size_t j = std::size_t(std::ptrdiff_t(i) + s * strides[a]);
        if (!seen[j] && navigable(j)) {
          seen[j] = 1;
          queue.push_back(j);
        }
      }
    }
  }
  result.voxels.reserve(queue.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!seen[i]) continue;
    const std::size_t x = i % std::size_t(dims[0]), y = (i / std::size_t(dims[0])) % std::size_t(dims[1]),
                      z = i / (std::size_t(dims[0]) * dims[1]);
    result.voxels.push_back(PackKey(VoxelKey(std::uint16_t(int(x) + lo[0]), std::uint16_t(int(y) + lo[1]),
                                             std::uint16_t(int(z) + lo[2]))));
  }
  return result;
}

IntegrationReport ClearRobotFootprint(VoxelMap* map, const Eigen::Vector3d& position, const NavigabilityOptions& options) {
  options.Check();
  // The planners' clearance plus the motion check's largest inflation (a quarter voxel: samples
  // every half voxel, IsMotionFree): with the bare clearance a start could be free while no motion
  // out of it was (an obstacle centre 0.245-0.256 m away; seen as "no path" for both agents).
  const double h = map->resolution(), clearance = options.robot_radius + h * std::sqrt(3.0) / 2 + h / 4;
  const int reach = int(std::ceil(clearance / h)) + 1;
  const std::optional<VoxelKey> centre = position.allFinite() ? map->KeyOf(position) : std::nullopt;
  if (!centre) return {};
  const Eigen::Vector3d c = map->CentreOf(*centre);
  std::vector<Eigen::Vector3d> clear;
  for (int dz = -reach; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx) {
        const Eigen::Vector3d p = c + h * Eigen::Vector3d(dx, dy, dz);
        if ((p - position).norm() > clearance) continue;
        const std::optional<VoxelKey> key = map->KeyOf(p);
        if (key && map->StateOf(*key) != VoxelState::kEmpty) clear.push_back(p);
      }
  if (clear.empty()) return {};
  return map->SetVoxelStates(clear, VoxelState::kEmpty);
}

}  // namespace scenic
