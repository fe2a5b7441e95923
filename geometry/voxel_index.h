// A nearest-neighbour index over voxel centres (CGAL kd-tree) that follows the map incrementally.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>

namespace scenic {

// Index over a set of voxel centres, identified by their packed voxel key (see PackKey in
// voxel_map.h). Backed by two CGAL kd-trees: a large one and a small "recent additions" one.
// Additions go to the small tree, which is rebuilt on each Update (cheap: it is small); when it
// grows past max(4096, size/8) both are merged into one rebuilt large tree. Removals use CGAL's
// in-place Kd_tree::remove. So an Update costs O(changes) amortised, never a full rebuild on
// every small change.
//
// Thread safety: const queries may run concurrently with each other; Update must not run
// concurrently with anything (both trees are built eagerly in Update, so queries never build).
class VoxelIndex {
 public:
  VoxelIndex();
  ~VoxelIndex();
  VoxelIndex(VoxelIndex&&) noexcept;
  VoxelIndex& operator=(VoxelIndex&&) noexcept;

  struct Entry {
    Eigen::Vector3d centre;
    std::uint64_t key = 0;
  };
  // Removes then adds. Adding a key that is present, or removing one that is not, is a contract
  // violation (std::logic_error) detected before anything changes.
  void Update(const std::vector<Entry>& added, const std::vector<std::uint64_t>& removed);
  void Clear();

  struct Nearest {
    Entry entry;
    double distance = 0;
  };
  // The closest centre to `query`, or nullopt when the index is empty.
  std::optional<Nearest> FindNearest(const Eigen::Vector3d& query) const;
  // Every centre within `radius` (inclusive) of `query`, in no particular order.
  std::vector<Entry> FindWithinRadius(const Eigen::Vector3d& query, double radius) const;
  // True if some centre lies within `radius` (inclusive) of `query`.
  bool AnyWithinRadius(const Eigen::Vector3d& query, double radius) const;

  std::size_t size() const { return centres_.size(); }
  bool Contains(std::uint64_t key) const { return centres_.count(key) != 0; }
  // Every indexed key, sorted (a deterministic order for outputs).
  std::vector<std::uint64_t> SortedKeys() const;
  // Number of full rebuilds of the large tree so far (for tests and benchmarks).
  std::size_t rebuild_count() const { return rebuild_count_; }

 private:
  struct Trees;
  void RebuildSmall();
  void MergeIntoLarge();

  std::unique_ptr<Trees> trees_;
  // Key -> centre of every indexed voxel, and which keys are in the small tree.
  std::unordered_map<std::uint64_t, Eigen::Vector3d> centres_;
  std::unordered_set<std::uint64_t> in_small_;
  std::size_t rebuild_count_ = 0;
};

}  // namespace scenic
