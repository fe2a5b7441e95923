#include "geometry/voxel_map.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "geometry/octree_update.h"
#include "geometry/option_check.h"

#include "geometry/voxel_map_internal.h"

namespace scenic {

using namespace voxel_map_detail;


std::vector<std::uint64_t> SortedUniqueKeys(std::vector<std::uint64_t> keys) {
  tbb::parallel_sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

const char* ToString(VoxelState state) {
  switch (state) {
    case VoxelState::kUnobserved: return "unobserved";
    case VoxelState::kEmpty: return "empty";
    case VoxelState::kOccupied: return "occupied";
  }
  return "?";
}

void VoxelMapOptions::Check() const {
  const OptionCheckFailure fail("VoxelMapOptions");
  if (!std::isfinite(resolution) || resolution <= 1e-4 || resolution > 10)
    fail("resolution", resolution, "must be in (1e-4, 10] metres");
  if (!(probability_hit > 0.5 && probability_hit < 1)) fail("probability_hit", probability_hit, "must be in (0.5, 1)");
  if (!(probability_miss > 0 && probability_miss < 0.5)) fail("probability_miss", probability_miss, "must be in (0, 0.5)");
  if (!(clamp_min > 0 && clamp_min < 0.5)) fail("clamp_min", clamp_min, "must be in (0, 0.5)");
  if (!(clamp_max > 0.5 && clamp_max < 1)) fail("clamp_max", clamp_max, "must be in (0.5, 1)");
  if (!(association_gate >= 0) || !std::isfinite(association_gate)) fail("association_gate", association_gate, "must be finite and >= 0");
  if (max_points_per_voxel < 1) fail("max_points_per_voxel", max_points_per_voxel, "must be >= 1");
}

VoxelMap::VoxelMap(const VoxelMapOptions& options) : options_(options) {
  options_.Check();
  tree_ = std::make_unique<octomap::OcTree>(options_.resolution);
  tree_->setProbHit(options_.probability_hit);
  tree_->setProbMiss(options_.probability_miss);
  tree_->setClampingThresMin(options_.clamp_min);
  tree_->setClampingThresMax(options_.clamp_max);
  tree_->setOccupancyThres(0.5);
}

VoxelMap::~VoxelMap() = default;
VoxelMap::VoxelMap(VoxelMap&&) noexcept = default;
VoxelMap& VoxelMap::operator=(VoxelMap&&) noexcept = default;

namespace {
constexpr int kKeyOffset = 32768;  // OctoMap's tree_max_val at depth 16
}  // namespace

std::optional<VoxelKey> KeyAtResolution(double resolution, const Eigen::Vector3d& position) {
  if (!position.allFinite()) return std::nullopt;
  const double factor = 1.0 / resolution;  // OctoMap's resolution_factor
  std::uint16_t key[3];
  for (int a = 0; a < 3; ++a) {
    const double scaled = std::floor(factor * position(a));
    if (scaled < -kKeyOffset || scaled >= kKeyOffset) return std::nullopt;
    key[a] = std::uint16_t(int(scaled) + kKeyOffset);
  }
  return VoxelKey(key[0], key[1], key[2]);
}

Eigen::Vector3d CentreAtResolution(double resolution, const VoxelKey& key) {
  Eigen::Vector3d centre;
  for (int a = 0; a < 3; ++a) centre(a) = (double(int(key[a]) - kKeyOffset) + 0.5) * resolution;
  return centre;
}

std::optional<VoxelKey> VoxelMap::KeyOf(const Eigen::Vector3d& position) const {
  return KeyAtResolution(resolution(), position);
}

Eigen::Vector3d VoxelMap::CentreOf(const VoxelKey& key) const { return CentreAtResolution(resolution(), key); }

void VoxelMap::ForEachKnownLeafInParallel(const LeafFunction& fn) const {
  const octomap::OcTreeNode* root = tree_->getRoot();
  if (root == nullptr) return;
  struct Subtree {
    const octomap::OcTreeNode* node;
    unsigned depth;
    VoxelKey key;
  };
  // The nodes at depth 3 (at most 512) and the leaves above it become the tasks.
  std::vector<Subtree> subtrees;
  auto collect = [&](const octomap::OcTreeNode* node, unsigned depth, const VoxelKey& key) {
    if (depth < 3 && tree_->nodeHasChildren(node)) return true;
    subtrees.push_back({node, depth, key});
    return false;
  };
  const auto centre = octomap::key_type(1u << (tree_->getTreeDepth() - 1));
  Descend(root, 0, VoxelKey(centre, centre, centre), collect);
  tbb::parallel_for(std::size_t(0), subtrees.size(), [&](std::size_t i) {
    VisitLeaves(subtrees[i].node, subtrees[i].depth, subtrees[i].key, fn);
  });
}

VoxelState VoxelMap::StateOf(const VoxelKey& key) const { return StateOfNode(tree_->search(key)); }

VoxelState VoxelMap::StateAt(const Eigen::Vector3d& position) const {
  const std::optional<VoxelKey> key = KeyOf(position);
  return key ? StateOf(*key) : VoxelState::kUnobserved;
}

std::span<const MapPoint> VoxelMap::PointsIn(const VoxelKey& key) const {
  const auto it = points_.find(PackKey(key));
  if (it == points_.end()) return {};
  return it->second;
}

std::vector<std::uint64_t> VoxelMap::SortedFrontierKeys() const {
  std::vector<std::uint64_t> keys(frontier_.begin(), frontier_.end());
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::size_t VoxelMap::NumEmpty() const {
  std::size_t count = 0;
  if (tree_->getRoot() == nullptr) return 0;
  const unsigned max_depth = tree_->getTreeDepth();
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (StateOfNode(&*it) != VoxelState::kEmpty) continue;
    const std::size_t size = std::size_t(1) << (max_depth - it.getDepth());
    count += size * size * size;
  }
  return count;
}

void AppendChanges(const IntegrationReport& report, IntegrationReport* into) {
  into->state_changes.insert(into->state_changes.end(), report.state_changes.begin(), report.state_changes.end());
  into->points_changed.insert(into->points_changed.end(), report.points_changed.begin(), report.points_changed.end());
  into->frontier_added.insert(into->frontier_added.end(), report.frontier_added.begin(), report.frontier_added.end());
  into->frontier_removed.insert(into->frontier_removed.end(), report.frontier_removed.begin(), report.frontier_removed.end());
}

std::optional<AlignedBox> VoxelMap::KnownBounds() const {
  if (!known_keys_) return std::nullopt;
  const double half = 0.5 * options_.resolution;
  AlignedBox box;
  for (int axis = 0; axis < 3; ++axis) {
    box.min[axis] = tree_->keyToCoord(known_keys_->min[axis]) - half;
    box.max[axis] = tree_->keyToCoord(known_keys_->max[axis]) + half;
  }
  return box;
}

void VoxelMap::ExtendKnownBounds(const VoxelKey& key) {
  if (!known_keys_) {
    known_keys_ = KeyBox{key, key};
    return;
  }
  for (int axis = 0; axis < 3; ++axis) {
    known_keys_->min[axis] = std::min(known_keys_->min[axis], key[axis]);
    known_keys_->max[axis] = std::max(known_keys_->max[axis], key[axis]);
  }
}

void VoxelMap::RecomputeKnownBounds() {
  known_keys_.reset();
  if (tree_->getRoot() == nullptr) return;
  const unsigned max_depth = tree_->getTreeDepth();
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    // A pruned leaf covers `size` voxels per axis from its index key (its lowest corner).
    const unsigned size = 1u << (max_depth - it.getDepth());
    const VoxelKey base = it.getIndexKey();
    ExtendKnownBounds(base);
    ExtendKnownBounds(VoxelKey(std::uint16_t(base[0] + size - 1), std::uint16_t(base[1] + size - 1),
                               std::uint16_t(base[2] + size - 1)));
  }
}

FaceNeighbourList FaceNeighbours(const VoxelKey& key) {
  FaceNeighbourList neighbours;
  for (int axis = 0; axis < 3; ++axis) {
    if (key[axis] > 0) {
      VoxelKey k = key;
      k[axis] = std::uint16_t(k[axis] - 1);
      neighbours.push_back(k);
    }
    if (key[axis] < 0xffff) {
      VoxelKey k = key;
      k[axis] = std::uint16_t(k[axis] + 1);
      neighbours.push_back(k);
    }
  }
  return neighbours;
}

bool VoxelMap::ComputeIsFrontier(const VoxelKey& key) const {
  if (StateOf(key) != VoxelState::kUnobserved) return false;
  for (const VoxelKey& n : FaceNeighbours(key)) {
    if (StateOf(n) == VoxelState::kEmpty) return true;
  }
  return false;
}

void VoxelMap::RebuildDerivedState() {
  RecomputeKnownBounds();
  frontier_.clear();
  occupied_index_.Clear();
  frontier_index_.Clear();
  std::vector<VoxelIndex::Entry> occupied;
  ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) {
    occupied.push_back({CentreOf(key), PackKey(key)});
  });
  occupied_index_.Update(occupied, {});

  // Frontier candidates: unobserved face neighbours of empty voxels. Only the faces of pruned
  // empty blocks can border unobserved space, so only their outer neighbours are checked.
  std::vector<std::uint64_t> candidates;
  if (tree_->getRoot() != nullptr) {
    const unsigned max_depth = tree_->getTreeDepth();
    for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
      if (StateOfNode(&*it) != VoxelState::kEmpty) continue;
      const int size = 1 << (max_depth - it.getDepth());
      const VoxelKey base = it.getIndexKey();
      for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int a = 0; a < size; ++a) {
          for (int b = 0; b < size; ++b) {
            for (int side : {-1, size}) {
              int k[3];
              k[axis] = int(base[axis]) + side;
              k[u] = int(base[u]) + a;
              k[v] = int(base[v]) + b;
              if (k[axis] < 0 || k[axis] > 0xffff) continue;
              const VoxelKey n{std::uint16_t(k[0]), std::uint16_t(k[1]), std::uint16_t(k[2])};
              if (StateOf(n) == VoxelState::kUnobserved) candidates.push_back(PackKey(n));
            }
          }
        }
      }
    }
  }
  std::vector<VoxelIndex::Entry> frontier;
  for (std::uint64_t k : SortedUniqueKeys(std::move(candidates))) {
    frontier_.insert(k);
    frontier.push_back({CentreOf(UnpackKey(k)), k});
  }
  frontier_index_.Update(frontier, {});
}

}  // namespace scenic
