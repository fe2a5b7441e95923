#include "geometry/navigability.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "geometry/option_check.h"

namespace scenic {

void NavigabilityOptions::Check() const {
  const OptionCheckFailure fail("NavigabilityOptions");
  if (!std::isfinite(robot_radius) || robot_radius < 0) fail("robot_radius", robot_radius, "must be finite and >= 0");
  if (region && !IsProperBox(*region))
    fail("region", BoxText(*region), "must be finite with min < max on every axis");
}

Navigability::Navigability(const VoxelMap& map, const NavigabilityOptions& options)
    : map_(map), options_(options) {
  options_.Check();
  clearance_ = options_.robot_radius + map.resolution() * std::sqrt(3.0) / 2.0;
}

bool Navigability::IsFreeWithClearance(const Eigen::Vector3d& position, double clearance) const {
  if (!options_.InRegion(position)) return false;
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

namespace {

// Scratch of the 1D transform, one per task (lines of one pass are independent).
struct EnvelopeScratch {
  std::vector<float> f, d, z;
  std::vector<int> v;
  explicit EnvelopeScratch(std::size_t line) : f(line), d(line), z(line + 1), v(line) {}
};

// One pass of the 1D lower-envelope-of-parabolas transform along a strided line.
void TransformLine(float* data, int n, std::ptrdiff_t stride, EnvelopeScratch* scratch) {
  const float inf = std::numeric_limits<float>::infinity();
  float* f = scratch->f.data();
  float* d = scratch->d.data();
  float* z = scratch->z.data();
  int* v = scratch->v.data();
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
}

// The lines along one axis, `count` of them: line i starts at first(i) with `stride` between
// cells. In parallel; each line is written by one task only, so the result does not depend on
// the schedule.
template <typename First>
void TransformLines(float* data, std::size_t count, int n, std::ptrdiff_t stride, First first) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 64), [&](const tbb::blocked_range<std::size_t>& range) {
    EnvelopeScratch scratch{std::size_t(n)};
    for (std::size_t i = range.begin(); i != range.end(); ++i) TransformLine(data + first(i), n, stride, &scratch);
  });
}

}  // namespace

void SquaredDistanceTransform3d(std::vector<float>* grid, int nx, int ny, int nz) {
  float* data = grid->data();
  const std::ptrdiff_t sx = 1, sy = nx, sz = std::ptrdiff_t(nx) * ny;
  // Along x: line (y, z) starts at y sy + z sz, i.e. at i nx for i = y + ny z.
  TransformLines(data, std::size_t(ny) * nz, nx, sx, [&](std::size_t i) { return std::ptrdiff_t(i) * nx; });
  // Along y: line (x, z), i = x + nx z.
  TransformLines(data, std::size_t(nx) * nz, ny, sy, [&](std::size_t i) {
    return std::ptrdiff_t(i % std::size_t(nx)) * sx + std::ptrdiff_t(i / std::size_t(nx)) * sz;
  });
  // Along z: line (x, y), i = x + nx y, starts at i.
  TransformLines(data, std::size_t(nx) * ny, nz, sz, [&](std::size_t i) { return std::ptrdiff_t(i); });
}

std::vector<std::uint8_t> ConnectedCells(const std::vector<std::uint8_t>& open, const int dims[3], std::size_t start) {
  const std::size_t nx = std::size_t(dims[0]), ny = std::size_t(dims[1]), nz = std::size_t(dims[2]);
  if (open.size() != nx * ny * nz || start >= open.size())
    throw std::invalid_argument("ConnectedCells: the grid's size differs from its dimensions, or the start is outside it");
  std::vector<std::uint8_t> seen(open.size(), 0);
  if (!open[start]) return seen;
  // Scanline fill: a seed grows into its maximal run of open cells along x; the four rows beside
  // the run (y +- 1, z +- 1) get one seed per run of open, unseen cells they hold under it.
  std::vector<std::size_t> seeds{start};
  const std::size_t row_stride[2] = {nx, nx * ny};
  const std::size_t row_count[2] = {ny, nz};
  while (!seeds.empty()) {
    const std::size_t seed = seeds.back();
    seeds.pop_back();
    if (seen[seed]) continue;
    const std::size_t row = seed - seed % nx;  // index of x = 0 in the seed's row
    std::size_t begin = seed, end = seed + 1;
    while (begin > row && open[begin - 1] && !seen[begin - 1]) --begin;
    while (end < row + nx && open[end] && !seen[end]) ++end;
    std::fill(seen.begin() + std::ptrdiff_t(begin), seen.begin() + std::ptrdiff_t(end), 1);
    const std::size_t coordinate[2] = {(seed / nx) % ny, seed / (nx * ny)};
    for (int a = 0; a < 2; ++a) {
      for (int side : {-1, 1}) {
        if ((side < 0 && coordinate[a] == 0) || (side > 0 && coordinate[a] + 1 == row_count[a])) continue;
        const std::size_t offset = row_stride[a];
        bool in_run = false;
        for (std::size_t i = begin; i < end; ++i) {
          const std::size_t j = side < 0 ? i - offset : i + offset;
          const bool fillable = open[j] && !seen[j];
          if (fillable && !in_run) seeds.push_back(j);
          in_run = fillable;
        }
      }
    }
  }
  return seen;
}

std::vector<std::uint8_t> ConnectedCellsBreadthFirst(const std::vector<std::uint8_t>& open, const int dims[3],
                                                     std::size_t start) {
  const std::size_t n = std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
  if (open.size() != n || start >= n)
    throw std::invalid_argument("ConnectedCellsBreadthFirst: the grid's size differs from its dimensions, or the start is outside it");
  std::vector<std::uint8_t> seen(n, 0);
  if (!open[start]) return seen;
  std::vector<std::size_t> queue{start};
  seen[start] = 1;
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
        if (!seen[j] && open[j]) {
          seen[j] = 1;
          queue.push_back(j);
        }
      }
    }
  }
  return seen;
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
  // Occupied voxels are obstacles (distance 0), empty ones candidates; one pass over the leaves
  // (in parallel: leaves are disjoint, so are the cells they write), a pruned leaf filled a row of
  // x at a time. Every known voxel lies inside the known bounds.
  map_.ForEachKnownLeafInParallel([&](const VoxelKey& base, unsigned size, VoxelState state) {
    for (unsigned dz = 0; dz < size; ++dz)
      for (unsigned dy = 0; dy < size; ++dy) {
        const std::size_t row = grid.IndexOf(VoxelKey(base[0], std::uint16_t(base[1] + dy), std::uint16_t(base[2] + dz)));
        if (state == VoxelState::kOccupied)
          std::fill_n(distance.begin() + std::ptrdiff_t(row), size, 0.0f);
        else
          std::fill_n(navigable.begin() + std::ptrdiff_t(row), size, std::uint8_t(1));
      }
  });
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
  if (options_.region) {  // and inside the region, as IsPositionFree: the voxel centre
    const double h = map_.resolution();
    for (std::size_t i = 0; i < n; ++i) {
      if (!navigable[i]) continue;
      const std::size_t x = i % std::size_t(dims[0]), y = i / std::size_t(dims[0]) % std::size_t(dims[1]),
                        z = i / (std::size_t(dims[0]) * std::size_t(dims[1]));
      const VoxelKey key(std::uint16_t(lo[0] + int(x)), std::uint16_t(lo[1] + int(y)), std::uint16_t(lo[2] + int(z)));
      navigable[i] = options_.InRegion(CentreAtResolution(h, key));
    }
  }
  grid.valid = true;
  return grid;
}

Navigability::Reachable Navigability::ReachableFrom(const Eigen::Vector3d& start) const {
  return ReachableFrom(ComputeFreeGrid(), start);
}

Navigability::Reachable Navigability::ReachableFrom(const FreeGrid& grid, const Eigen::Vector3d& start) const {
  auto same_region = [](const std::optional<AlignedBox>& a, const std::optional<AlignedBox>& b) {
    return a.has_value() == b.has_value() && (!a || (a->min == b->min && a->max == b->max));
  };
  if (grid.options.robot_radius != options_.robot_radius ||
      grid.options.unobserved_is_obstacle != options_.unobserved_is_obstacle ||
      !same_region(grid.options.region, options_.region) || grid.resolution != map_.resolution())
    throw std::invalid_argument("Navigability::ReachableFrom: the free grid was computed with other options or resolution");
  Reachable result;
  const std::optional<VoxelKey> start_key = map_.KeyOf(start);
  if (!start_key || !grid.valid || !grid.Contains(*start_key)) {
    result.status = ReachStatus::kStartOutsideMap;
    return result;
  }
  const int* lo = grid.lo;
  const int* dims = grid.dims;

  const std::size_t start_index = grid.IndexOf(*start_key);
  if (!grid.navigable[start_index]) {
    result.status = ReachStatus::kStartBlocked;
    return result;
  }
  // The result is read off the filled grid in index order, which is PackKey order (z, then y,
  // then x): no sort needed.
  const std::vector<std::uint8_t> seen = ConnectedCells(grid.navigable, dims, start_index);
  std::size_t count = 0;
  for (std::uint8_t s : seen) count += s;
  result.voxels.reserve(count);
  std::size_t i = 0;
  for (int z = 0; z < dims[2]; ++z)
    for (int y = 0; y < dims[1]; ++y)
      for (int x = 0; x < dims[0]; ++x, ++i)
        if (seen[i])
          result.voxels.push_back(PackKey(VoxelKey(std::uint16_t(x + lo[0]), std::uint16_t(y + lo[1]), std::uint16_t(z + lo[2]))));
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
