#include "geometry/octree_update.h"

#include <stdexcept>
#include <utility>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "geometry/voxel_map.h"  // UnpackKey

namespace scenic {
namespace {

constexpr unsigned kTreeDepth = 16;

// The 16 bits of v on every third bit (bit b to bit 3b).
std::uint64_t SpreadBits(std::uint64_t v) {
  v &= 0xffff;
  v = (v | v << 16) & 0x0000ff0000ffULL;
  v = (v | v << 8) & 0x00f00f00f00fULL;
  v = (v | v << 4) & 0x0c30c30c30c3ULL;
  v = (v | v << 2) & 0x249249249249ULL;
  return v;
}

// The key in octree order: the 3-bit digit at position 15 - d is OctoMap's child index at depth d
// (computeChildIdx: bit 0 from x, bit 1 from y, bit 2 from z), so sorting by the code orders the
// keys as a depth-first walk visits them, and the keys below one node are contiguous.
std::uint64_t OctreeOrder(std::uint64_t packed) {
  return SpreadBits(packed) | SpreadBits(packed >> 16) << 1 | SpreadBits(packed >> 32) << 2;
}

unsigned ChildDigit(std::uint64_t code, unsigned depth) { return unsigned(code >> (3 * (kTreeDepth - 1 - depth))) & 7u; }

struct Entry {
  std::uint64_t code;
  std::uint32_t index;  // into the caller's keys
};

class BatchUpdate {
 public:
  BatchUpdate(octomap::OcTree* tree, std::span<const std::uint8_t> hit, std::vector<OccupancyOutcome>* outcomes)
      : tree_(*tree), hit_(hit), outcomes_(*outcomes), hit_log_(tree->getProbHitLog()), miss_log_(tree->getProbMissLog()),
        clamp_min_(tree->getClampingThresMinLog()), clamp_max_(tree->getClampingThresMaxLog()) {}

  // The keys [begin, end) all lie below `node` at `depth`; just_created says the node was made
  // by this update (then nothing below it existed).
  void Descend(octomap::OcTreeNode* node, bool just_created, unsigned depth, const Entry* begin, const Entry* end) {
    if (depth == kTreeDepth) return UpdateLeaf(node, just_created, *begin);
    if (!just_created && !tree_.nodeHasChildren(node)) {
      // A pruned node: every key below it has its value. OctoMap's lookup finds this node, so a
      // key at the clamp is skipped here; the node is expanded (as updateNode would) only when a
      // key below it changes.
      if (!RecordCovering(node, begin, end)) return;
      tree_.expandNode(node);
    }
    for (const Entry* group = begin; group != end;) {
      const unsigned digit = ChildDigit(group->code, depth);
      const Entry* group_end = group;
      while (group_end != end && ChildDigit(group_end->code, depth) == digit) ++group_end;
      bool created = false;
      if (!tree_.nodeChildExists(node, digit)) {
        tree_.createNodeChild(node, digit);
        created = true;
      }
      Descend(tree_.getNodeChild(node, digit), created, depth + 1, group, group_end);
      group = group_end;
    }
  }

  float Update(const Entry& e) const { return hit_[e.index] ? hit_log_ : miss_log_; }
  // OctoMap's early abort in updateNode.
  bool AtClamp(float value, float update) const {
    return (update >= 0 && value >= clamp_max_) || (update <= 0 && value <= clamp_min_);
  }

 private:
  void UpdateLeaf(octomap::OcTreeNode* leaf, bool just_created, const Entry& e) {
    OccupancyOutcome& out = outcomes_[e.index];
    const float update = Update(e);
    if (!just_created) {
      out.existed = true;
      out.before = leaf->getLogOdds();
      if (AtClamp(out.before, update)) {
        out.skipped = true;
        out.after = out.before;
        return;
      }
    }
    tree_.updateNodeLogOdds(leaf, update);
    out.after = leaf->getLogOdds();
  }

  // Records the covering node's value for [begin, end); whether any of them is not at its clamp.
  bool RecordCovering(const octomap::OcTreeNode* node, const Entry* begin, const Entry* end) {
    const float value = node->getLogOdds();
    bool any_changes = false;
    for (const Entry* e = begin; e != end; ++e) {
      OccupancyOutcome& out = outcomes_[e->index];
      out.existed = true;
      out.before = value;
      out.skipped = AtClamp(value, Update(*e));
      out.after = value;
      any_changes = any_changes || !out.skipped;
    }
    return any_changes;
  }

  octomap::OcTree& tree_;
  std::span<const std::uint8_t> hit_;
  std::vector<OccupancyOutcome>& outcomes_;
  float hit_log_, miss_log_, clamp_min_, clamp_max_;
};

void CheckSizes(std::span<const std::uint64_t> keys, std::span<const std::uint8_t> hit, const char* who) {
  if (keys.size() != hit.size() || keys.size() > std::size_t(UINT32_MAX))
    throw std::invalid_argument(std::string(who) + ": keys and hit flags differ in size (or too many keys)");
}

}  // namespace

std::vector<OccupancyOutcome> UpdateOccupancyBatch(octomap::OcTree* tree, std::span<const std::uint64_t> keys,
                                                   std::span<const std::uint8_t> hit) {
  CheckSizes(keys, hit, "UpdateOccupancyBatch");
  if (tree->getTreeDepth() != kTreeDepth) throw std::invalid_argument("UpdateOccupancyBatch: tree depth is not 16");
  std::vector<Entry> entries(keys.size());
  tbb::parallel_for(std::size_t(0), keys.size(), [&](std::size_t i) { entries[i] = {OctreeOrder(keys[i]), std::uint32_t(i)}; });
  tbb::parallel_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.code < b.code; });
  for (std::size_t i = 1; i < entries.size(); ++i)
    if (entries[i].code == entries[i - 1].code) throw std::invalid_argument("UpdateOccupancyBatch: a key repeats");
  std::vector<OccupancyOutcome> outcomes(keys.size());
  if (entries.empty()) return outcomes;
  BatchUpdate batch(tree, hit, &outcomes);
  const Entry* begin = entries.data();
  if (tree->getRoot() == nullptr) {
    // Only OctoMap may create the root (a protected member): the first key goes through updateNode.
    const Entry& first = *begin++;
    const octomap::OcTreeNode* leaf = tree->updateNode(UnpackKey(keys[first.index]), batch.Update(first), /*lazy_eval=*/true);
    outcomes[first.index].after = leaf->getLogOdds();
  }
  batch.Descend(tree->getRoot(), /*just_created=*/false, 0, begin, entries.data() + entries.size());
  return outcomes;
}

std::vector<OccupancyOutcome> UpdateOccupancyPerKey(octomap::OcTree* tree, std::span<const std::uint64_t> keys,
                                                    std::span<const std::uint8_t> hit) {
  CheckSizes(keys, hit, "UpdateOccupancyPerKey");
  const float clamp_min = tree->getClampingThresMinLog(), clamp_max = tree->getClampingThresMaxLog();
  std::vector<OccupancyOutcome> outcomes(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const octomap::OcTreeKey key = UnpackKey(keys[i]);
    const float update = hit[i] ? tree->getProbHitLog() : tree->getProbMissLog();
    OccupancyOutcome& out = outcomes[i];
    if (const octomap::OcTreeNode* node = tree->search(key)) {
      out.existed = true;
      out.before = node->getLogOdds();
      out.skipped = (update >= 0 && out.before >= clamp_max) || (update <= 0 && out.before <= clamp_min);
    }
    out.after = tree->updateNode(key, update, /*lazy_eval=*/true)->getLogOdds();
  }
  return outcomes;
}

}  // namespace scenic
