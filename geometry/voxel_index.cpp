#include "geometry/voxel_index.h"

#include <algorithm>
#include <stdexcept>
#include <tuple>

#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>

namespace scenic {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point3 = Kernel::Point_3;
using PointWithKey = std::tuple<Point3, std::uint64_t>;
using BaseTraits = CGAL::Search_traits_3<Kernel>;
using Traits = CGAL::Search_traits_adapter<PointWithKey, CGAL::Nth_of_tuple_property_map<0, PointWithKey>,
                                          BaseTraits>;
using KNeighbourSearch = CGAL::Orthogonal_k_neighbor_search<Traits>;
using Tree = KNeighbourSearch::Tree;
using Sphere = CGAL::Fuzzy_sphere<Traits>;

constexpr std::size_t kMinMergeSize = 4096;

struct SameKey {
  std::uint64_t key;
  bool operator()(const PointWithKey& p) const { return std::get<1>(p) == key; }
};

PointWithKey MakePoint(const Eigen::Vector3d& c, std::uint64_t key) {
  return {Point3(c.x(), c.y(), c.z()), key};
}

VoxelIndex::Entry ToEntry(const PointWithKey& p) {
  const Point3& q = std::get<0>(p);
  return {Eigen::Vector3d(q.x(), q.y(), q.z()), std::get<1>(p)};
}

void ConsiderNearest(const Tree& tree, const Point3& query, std::optional<VoxelIndex::Nearest>* best) {
  if (tree.size() == 0) return;
  KNeighbourSearch search(tree, query, 1);
  const auto it = search.begin();
  if (it == search.end()) return;
  const double distance = std::sqrt(it->second);
  if (!*best || distance < (*best)->distance ||
      (distance == (*best)->distance && std::get<1>(it->first) < (*best)->entry.key)) {
    *best = VoxelIndex::Nearest{ToEntry(it->first), distance};
  }
}

void BuildIfNeeded(Tree* tree) {
  if (!tree->empty() && !tree->is_built()) tree->build();
}

}  // namespace

struct VoxelIndex::Trees {
  Tree large;
  Tree small;
};

VoxelIndex::VoxelIndex() : trees_(std::make_unique<Trees>()) {}
VoxelIndex::~VoxelIndex() = default;
VoxelIndex::VoxelIndex(VoxelIndex&&) noexcept = default;
VoxelIndex& VoxelIndex::operator=(VoxelIndex&&) noexcept = default;

void VoxelIndex::Clear() {
  trees_ = std::make_unique<Trees>();
  centres_.clear();
  in_small_.clear();
}

void VoxelIndex::Update(const std::vector<Entry>& added, const std::vector<std::uint64_t>& removed) {
  // Validate the whole update first so that a broken contract changes nothing. Sorted key vectors
  // rather than hash sets: the first update of a fresh map adds ~350 k frontier voxels at once,
  // and a node allocation per key was a quarter of that update's index time.
  std::vector<std::uint64_t> removed_sorted(removed);
  std::sort(removed_sorted.begin(), removed_sorted.end());
  if (std::adjacent_find(removed_sorted.begin(), removed_sorted.end()) != removed_sorted.end())
    throw std::logic_error("VoxelIndex: key removed twice");
  for (std::uint64_t key : removed) {
    if (!centres_.count(key)) throw std::logic_error("VoxelIndex: removing a key that is not indexed");
  }
  std::vector<std::uint64_t> added_sorted;
  added_sorted.reserve(added.size());
  for (const Entry& e : added) added_sorted.push_back(e.key);
  std::sort(added_sorted.begin(), added_sorted.end());
  if (std::adjacent_find(added_sorted.begin(), added_sorted.end()) != added_sorted.end())
    throw std::logic_error("VoxelIndex: key added twice");
  for (const Entry& e : added) {
    if (centres_.count(e.key) && !std::binary_search(removed_sorted.begin(), removed_sorted.end(), e.key))
      throw std::logic_error("VoxelIndex: adding a key that is already indexed");
  }
  if (added.empty() && removed.empty()) return;

  bool small_changed = false;
  for (std::uint64_t key : removed) {
    const Eigen::Vector3d centre = centres_.at(key);
    const PointWithKey point = MakePoint(centre, key);
    if (in_small_.erase(key)) {
      small_changed = true;
    } else {
      trees_->large.remove(point, SameKey{key});
    }
    centres_.erase(key);
  }
  // The added keys are not indexed now, so the sizes after the additions are known: when they
  // will trigger a merge, the keys skip the small set (the merge empties it) and the table gets
  // the merge's headroom at once instead of growing step by step and rehashing again there.
  const std::size_t size_after = centres_.size() + added.size();
  const bool merge = in_small_.size() + added.size() > std::max(kMinMergeSize, size_after / 8);
  centres_.reserve(merge ? 2 * size_after : size_after);
  for (const Entry& e : added) {
    centres_.emplace(e.key, e.centre);
    if (!merge) in_small_.insert(e.key);
    small_changed = true;
  }
  if (merge) {
    MergeIntoLarge();
  } else if (small_changed) {
    RebuildSmall();
  }
  // Build eagerly so that const queries never trigger CGAL's lazy build. (Building a built
  // tree would resurrect removed points: CGAL rebuilds from its original point vector.)
  BuildIfNeeded(&trees_->large);
}

void VoxelIndex::RebuildSmall() {
  std::vector<PointWithKey> points;
  points.reserve(in_small_.size());
  for (std::uint64_t key : in_small_) points.push_back(MakePoint(centres_.at(key), key));
  // Sorting makes the tree (and tie-breaking) independent of hash-set iteration order.
  std::sort(points.begin(), points.end(),
            [](const PointWithKey& a, const PointWithKey& b) { return std::get<1>(a) < std::get<1>(b); });
  trees_->small.clear();
  trees_->small.insert(points.begin(), points.end());
  BuildIfNeeded(&trees_->small);
}

void VoxelIndex::MergeIntoLarge() {
  std::vector<PointWithKey> points;
  points.reserve(centres_.size());
  for (const auto& [key, centre] : centres_) points.push_back(MakePoint(centre, key));
  std::sort(points.begin(), points.end(),
            [](const PointWithKey& a, const PointWithKey& b) { return std::get<1>(a) < std::get<1>(b); });
  trees_->large.clear();
  trees_->large.insert(points.begin(), points.end());
  // Headroom so that the additions before the next merge never rehash a million-entry table.
  centres_.reserve(2 * centres_.size());
  in_small_.reserve(std::max(kMinMergeSize, centres_.size() / 8) + 1);
  BuildIfNeeded(&trees_->large);
  trees_->small.clear();
  in_small_.clear();
  ++rebuild_count_;
}

std::optional<VoxelIndex::Nearest> VoxelIndex::FindNearest(const Eigen::Vector3d& query) const {
  std::optional<Nearest> best;
  const Point3 q(query.x(), query.y(), query.z());
  ConsiderNearest(trees_->large, q, &best);
  ConsiderNearest(trees_->small, q, &best);
  return best;
}

std::vector<VoxelIndex::Entry> VoxelIndex::FindWithinRadius(const Eigen::Vector3d& query,
                                                            double radius) const {
  std::vector<PointWithKey> found;
  const Sphere sphere(Point3(query.x(), query.y(), query.z()), radius, 0.0);
  if (trees_->large.size()) trees_->large.search(std::back_inserter(found), sphere);
  if (trees_->small.size()) trees_->small.search(std::back_inserter(found), sphere);
  std::vector<Entry> entries;
  entries.reserve(found.size());
  for (const PointWithKey& p : found) entries.push_back(ToEntry(p));
  return entries;
}

bool VoxelIndex::AnyWithinRadius(const Eigen::Vector3d& query, double radius) const {
  const std::optional<Nearest> nearest = FindNearest(query);
  return nearest && nearest->distance <= radius;
}

std::vector<std::uint64_t> VoxelIndex::SortedKeys() const {
  std::vector<std::uint64_t> keys;
  keys.reserve(centres_.size());
  for (const auto& [key, centre] : centres_) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  return keys;
}

}  // namespace scenic
