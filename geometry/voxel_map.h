// The map of section 3.1: an OctoMap occupancy octree with three voxel states (occupied, empty,
// unobserved), a store of reconstructed points with covariances per occupied voxel, the frontier
// (unobserved voxels bordering empty space) and CGAL indices over occupied and frontier voxels.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>

#include "geometry/point_fusion.h"
#include "geometry/types.h"
#include "geometry/voxel_index.h"

namespace scenic {

enum class VoxelState : std::uint8_t { kUnobserved = 0, kEmpty = 1, kOccupied = 2 };
const char* ToString(VoxelState state);

using VoxelKey = octomap::OcTreeKey;
// A voxel key packed into 48 bits (k0 | k1 << 16 | k2 << 32): a total order and a cheap hash.
inline std::uint64_t PackKey(const VoxelKey& key) {
  return std::uint64_t(key[0]) | (std::uint64_t(key[1]) << 16) | (std::uint64_t(key[2]) << 32);
}
inline VoxelKey UnpackKey(std::uint64_t packed) {
  return VoxelKey(std::uint16_t(packed & 0xffff), std::uint16_t((packed >> 16) & 0xffff),
                  std::uint16_t((packed >> 32) & 0xffff));
}
// Packed keys sorted ascending (in parallel), duplicates removed.
std::vector<std::uint64_t> SortedUniqueKeys(std::vector<std::uint64_t> keys);

// OctoMap's key arithmetic at depth 16 (OcTreeBaseImpl::coordToKeyChecked and keyToCoord), without
// a tree: the one place for it, used by VoxelMap and by code that keeps keys without the map (the
// SMC's reachable set). KeyAtResolution is nullopt for NaN and outside the addressable range.
// The centre is computed per axis in double precision: OctoMap's OcTreeKey overload rounds to
// float (point3d), and GCC 12 -O3 -march=native vectorises that round trip away in some inlined
// copies but not in others, which made the same centre differ by 1e-8 between call sites.
std::optional<VoxelKey> KeyAtResolution(double resolution, const Eigen::Vector3d& position);
Eigen::Vector3d CentreAtResolution(double resolution, const VoxelKey& key);

struct VoxelMapOptions {
  double resolution = 0.05;  // voxel edge, metres
  // Occupancy update (OctoMap's log-odds model): probability of occupancy after a hit / a miss,
  // clamped to [clamp_min, clamp_max] so the map stays responsive.
  double probability_hit = 0.7;
  double probability_miss = 0.4;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;
  // Data association (section 3.1): a new point fuses with the closest point of its voxel when
  // their squared Mahalanobis distance under the combined covariance is below this gate.
  // Default: the 99 % quantile of chi-square with 3 degrees of freedom.
  double association_gate = 11.345;
  // At most this many points per voxel; beyond it the least certain (largest covariance
  // eigenvalue) is dropped.
  int max_points_per_voxel = 8;

  // Throws std::invalid_argument naming the field when a value is impossible.
  void Check() const;
};

struct VoxelChange {
  VoxelKey key;
  VoxelState before = VoxelState::kUnobserved;
  VoxelState after = VoxelState::kUnobserved;
};

// What an Integrate (or SetVoxelStates) call did. The change lists are what the ray-casting scene
// and the planners need to follow the map incrementally; each list is sorted by PackKey.
struct IntegrationReport {
  std::size_t points_in = 0;
  std::size_t points_accepted = 0;
  std::size_t rejected_non_finite = 0;      // NaN/inf coordinate or covariance entry
  std::size_t rejected_not_spd = 0;         // covariance not symmetric positive definite
  std::size_t rejected_out_of_bounds = 0;   // outside the octree's addressable range
  std::size_t points_fused = 0;             // associated with a stored point and fused
  std::size_t points_added = 0;             // stored as a new point
  std::size_t points_dropped_by_cap = 0;    // least certain points dropped by the per-voxel cap
  std::size_t points_in_unoccupied_voxel = 0;  // end voxel not occupied after the update
  std::size_t points_removed_with_voxel = 0;   // stored points of voxels that stopped being occupied
  std::size_t voxels_updated = 0;           // voxels whose occupancy was updated (hit or miss)
  std::vector<VoxelChange> state_changes;   // voxels whose state changed
  std::vector<VoxelKey> points_changed;     // occupied voxels whose point set changed
  std::vector<VoxelKey> frontier_added;
  std::vector<VoxelKey> frontier_removed;
};

// Appends the change lists of `report` (state changes, points changed, frontier added and removed)
// to `into`, for consumers that follow several updates at once (the SMC's incremental re-scoring).
// The appended lists are not re-sorted or deduplicated.
void AppendChanges(const IntegrationReport& report, IntegrationReport* into);

// Thread safety: const methods may run concurrently with each other; Integrate, SetVoxelStates
// and Load must not run concurrently with anything (build, then query).
class VoxelMap {
 public:
  explicit VoxelMap(const VoxelMapOptions& options = {});
  ~VoxelMap();
  VoxelMap(VoxelMap&&) noexcept;
  VoxelMap& operator=(VoxelMap&&) noexcept;
  VoxelMap(const VoxelMap&) = delete;
  VoxelMap& operator=(const VoxelMap&) = delete;

  const VoxelMapOptions& options() const { return options_; }
  double resolution() const { return options_.resolution; }

  // Integrates reconstructed points with 3x3 covariances (m^2) seen from one or more sensor
  // origins (e.g. both camera centres of a stereo pair). In two phases, as OctoMap's
  // insertPointCloud: first the update is computed (free space along every ray from every origin
  // to every accepted point, the point's own voxel occupied, occupied winning over free), then it
  // is applied. With no origins, only the end voxels are updated (no free space is carved).
  // Bad points (NaN/inf, covariance not SPD, out of range) are counted and skipped, never
  // inserted. Throws std::invalid_argument, before changing anything, when the two spans differ
  // in size or an origin is not finite.
  IntegrationReport Integrate(std::span<const Eigen::Vector3d> points,
                              std::span<const Eigen::Matrix3d> covariances,
                              std::span<const Eigen::Vector3d> sensor_origins);

  // Forces the voxels containing `positions` into `state` (occupied at the upper clamp, empty at
  // the lower clamp, unobserved by deleting the node; deleting rebuilds the octree, O(map size)), for hand-built maps, priors and tests.
  // Throws std::invalid_argument, before changing anything, for a non-finite or out-of-range
  // position.
  IntegrationReport SetVoxelStates(std::span<const Eigen::Vector3d> positions, VoxelState state);

  // Voxel addressing. KeyOf returns nullopt outside the addressable range (or for NaN).
  std::optional<VoxelKey> KeyOf(const Eigen::Vector3d& position) const;
  Eigen::Vector3d CentreOf(const VoxelKey& key) const;
  VoxelState StateOf(const VoxelKey& key) const;
  VoxelState StateAt(const Eigen::Vector3d& position) const;  // unobserved outside the range

  // Points stored in an occupied voxel (empty span if none).
  std::span<const MapPoint> PointsIn(const VoxelKey& key) const;
  std::size_t NumPoints() const { return num_points_; }
  // Every occupied voxel with points, keyed by PackKey.
  const std::unordered_map<std::uint64_t, std::vector<MapPoint>>& point_store() const {
    return points_;
  }

  std::size_t NumOccupied() const { return occupied_index_.size(); }
  std::size_t NumFrontier() const { return frontier_.size(); }
  std::size_t NumEmpty() const;  // walks the tree

  // Unobserved voxels with at least one empty 6-neighbour, as packed keys.
  const std::unordered_set<std::uint64_t>& frontier() const { return frontier_; }
  // The same keys sorted: a deterministic order for outputs and for walks over the frontier.
  std::vector<std::uint64_t> SortedFrontierKeys() const;
  bool IsFrontier(const VoxelKey& key) const { return frontier_.count(PackKey(key)) != 0; }

  // Spatial indices (CGAL) over occupied and frontier voxel centres; kept up to date by every
  // update. OccupiedIndex().FindNearest(I) is eq. 8's G.
  const VoxelIndex& occupied_index() const { return occupied_index_; }
  const VoxelIndex& frontier_index() const { return frontier_index_; }

  // Calls fn(key) for every voxel (expanded from pruned octree leaves) in the given state
  // (occupied or empty), in a deterministic order.
  template <typename Fn>
  void ForEachVoxel(VoxelState state, Fn&& fn) const;
  // Calls fn(base, size, state) for every known octree leaf, in the same order: the cube of
  // size^3 voxels from key `base` (size > 1 where OctoMap pruned equal children), occupied or
  // empty. For filling dense grids a cube at a time.
  template <typename Fn>
  void ForEachKnownLeaf(Fn&& fn) const;
  // The same leaves, the subtrees below depth 3 walked in parallel (TBB): fn is called from
  // several threads at once, each leaf once, in no particular order.
  using LeafFunction = std::function<void(const VoxelKey& base, unsigned size, VoxelState state)>;
  void ForEachKnownLeafInParallel(const LeafFunction& fn) const;

  // Bounding box of every known (occupied or empty) voxel; nullopt for an empty map.
  std::optional<AlignedBox> KnownBounds() const;

  // The underlying octree, read-only (e.g. for OctoMap's castRay in reference evaluators).
  const octomap::OcTree& octree() const { return *tree_; }

  // Persistence (map_io.cpp). Save writes a temporary file next to `path` and renames it, so a
  // crash never leaves half a map. Load replaces this map only if the whole file is valid; a
  // truncated, corrupted or foreign file throws std::runtime_error and leaves the map unchanged.
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);
  // The same, to and from bytes.
  std::string Serialize() const;
  static VoxelMap Deserialize(const std::string& bytes);

 private:
  VoxelState StateOfNode(const octomap::OcTreeNode* node) const;
  template <typename OnNode>
  void Descend(const octomap::OcTreeNode* node, unsigned depth, const VoxelKey& key, OnNode& on_node) const;
  template <typename Fn>
  void VisitLeaves(const octomap::OcTreeNode* node, unsigned depth, const VoxelKey& key, Fn& fn) const;
  // Applies occupancy changes already written to the tree: diff states, update frontier,
  // indices and the point store. `before` maps packed key -> state before the update.
  // Known bounds in key space, kept up to date by every update (O(changed voxels)): OctoMap's own
  // bounds cost a pass over every leaf after each change, and its lazy cache refresh is a write
  // that raced between concurrent const readers.
  void ExtendKnownBounds(const VoxelKey& key);
  void RecomputeKnownBounds();  // one pass over the leaves: after the tree is rebuilt or loaded
  // `after` holds the touched voxels' states after the update (parallel to `touched`).
  void FinishUpdate(const std::vector<std::uint64_t>& touched, const std::vector<VoxelState>& before,
                    const std::vector<VoxelState>& after, IntegrationReport* report);
  std::vector<VoxelState> StatesOf(const std::vector<std::uint64_t>& keys) const;  // in parallel
  void RebuildDerivedState();
  // Phase 1 of Integrate: the sorted, unique keys traversed by the rays from every origin to
  // every accepted point (end voxels excluded), computed in parallel.
  std::vector<std::uint64_t> ComputeFreeKeys(std::span<const Eigen::Vector3d> points,
                                             const std::vector<std::uint32_t>& accepted,
                                             const std::vector<std::uint64_t>& end_keys,
                                             std::span<const Eigen::Vector3d> origins) const;
  void RebuildTreeWithout(const std::vector<std::uint64_t>& sorted_keys);  // frontier and indices from the tree (after Load)
  void ApplyOccupancy(const std::vector<std::uint64_t>& free_keys, const std::vector<std::uint64_t>& occupied_keys,
                      IntegrationReport* report);
  void AssociatePoints(std::span<const Eigen::Vector3d> points, std::span<const Eigen::Matrix3d> covariances,
                       const std::vector<std::uint32_t>& accepted, const std::vector<std::uint64_t>& end_keys,
                       IntegrationReport* report);
  bool ComputeIsFrontier(const VoxelKey& key) const;

  VoxelMapOptions options_;
  std::unique_ptr<octomap::OcTree> tree_;
  std::unordered_map<std::uint64_t, std::vector<MapPoint>> points_;
  std::size_t num_points_ = 0;
  std::unordered_set<std::uint64_t> frontier_;
  struct KeyBox {
    VoxelKey min, max;  // inclusive
  };
  std::optional<KeyBox> known_keys_;  // nullopt while no voxel is known
  VoxelIndex occupied_index_;
  VoxelIndex frontier_index_;
};

// The six face neighbours of a key (fewer at the edge of the addressable range), without
// allocating.
struct FaceNeighbourList {
  std::array<VoxelKey, 6> keys;
  std::size_t count = 0;
  void push_back(const VoxelKey& k) { keys[count++] = k; }
  const VoxelKey* begin() const { return keys.data(); }
  const VoxelKey* end() const { return keys.data() + count; }
};
FaceNeighbourList FaceNeighbours(const VoxelKey& key);

inline VoxelState VoxelMap::StateOfNode(const octomap::OcTreeNode* node) const {
  if (node == nullptr) return VoxelState::kUnobserved;
  return tree_->isNodeOccupied(node) ? VoxelState::kOccupied : VoxelState::kEmpty;
}

// Depth first, children 0 to 7: the order of OctoMap's leaf iterator (which pushes them on a
// stack in reverse), without its stack of copied elements.
template <typename OnNode>
void VoxelMap::Descend(const octomap::OcTreeNode* node, unsigned depth, const VoxelKey& key, OnNode& on_node) const {
  if (!on_node(node, depth, key) || depth == tree_->getTreeDepth() || !tree_->nodeHasChildren(node)) return;
  const auto offset = octomap::key_type((1u << (tree_->getTreeDepth() - 1)) >> (depth + 1));  // tree_max_val >> depth + 1
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree_->nodeChildExists(node, i)) continue;
    VoxelKey child;
    octomap::computeChildKey(i, offset, key, child);
    Descend(tree_->getNodeChild(node, i), depth + 1, child, on_node);
  }
}

template <typename Fn>
void VoxelMap::VisitLeaves(const octomap::OcTreeNode* node, unsigned depth, const VoxelKey& key, Fn& fn) const {
  const unsigned max_depth = tree_->getTreeDepth();
  auto on_node = [&](const octomap::OcTreeNode* n, unsigned d, const VoxelKey& k) {
    if (d < max_depth && tree_->nodeHasChildren(n)) return true;
    const unsigned level = max_depth - d;
    fn(octomap::computeIndexKey(octomap::key_type(level), k), 1u << level, StateOfNode(n));
    return false;
  };
  Descend(node, depth, key, on_node);
}

template <typename Fn>
void VoxelMap::ForEachKnownLeaf(Fn&& fn) const {
  const octomap::OcTreeNode* root = tree_->getRoot();
  if (root == nullptr) return;
  const auto centre = octomap::key_type(1u << (tree_->getTreeDepth() - 1));
  VisitLeaves(root, 0, VoxelKey(centre, centre, centre), fn);
}

template <typename Fn>
void VoxelMap::ForEachVoxel(VoxelState state, Fn&& fn) const {
  ForEachKnownLeaf([&](const VoxelKey& base, unsigned size, VoxelState leaf_state) {
    if (leaf_state != state) return;
    for (unsigned dz = 0; dz < size; ++dz)
      for (unsigned dy = 0; dy < size; ++dy)
        for (unsigned dx = 0; dx < size; ++dx)
          fn(VoxelKey(std::uint16_t(base[0] + dx), std::uint16_t(base[1] + dy), std::uint16_t(base[2] + dz)));
  });
}

}  // namespace scenic
