// The batched occupancy update against its oracle, OctoMap's updateNode per key: the same outcomes
// and the same tree, on trees with pruned blocks, clamped leaves, unknown space and an empty tree.
#include "geometry/octree_update.h"

#include <random>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

namespace scenic {
namespace {

std::uint64_t Pack(unsigned x, unsigned y, unsigned z) {
  return std::uint64_t(x) | std::uint64_t(y) << 16 | std::uint64_t(z) << 32;
}

std::string Bytes(const octomap::OcTree& tree) {
  std::ostringstream out;
  tree.write(out);  // every node with its log-odds, inner nodes included
  return out.str();
}

// A tree around key 32768 with random leaves, some of them clamped, and whole 8^3 and 2^3 blocks at
// the clamps, pruned.
octomap::OcTree RandomTree(std::mt19937& rng) {
  octomap::OcTree tree(0.1);
  std::uniform_int_distribution<unsigned> coord(32768 - 24, 32768 + 24);
  std::bernoulli_distribution coin(0.5);
  for (int i = 0; i < 3000; ++i) {
    const octomap::OcTreeKey key(coord(rng), coord(rng), coord(rng));
    const int repeats = std::uniform_int_distribution<int>(1, 12)(rng);  // up to the clamp
    const bool hit = coin(rng);
    for (int r = 0; r < repeats; ++r) tree.updateNode(key, hit);
  }
  for (int block = 0; block < 6; ++block) {
    const unsigned size = block % 2 ? 8 : 2;
    const unsigned x0 = coord(rng) & ~(size - 1), y0 = coord(rng) & ~(size - 1), z0 = coord(rng) & ~(size - 1);
    const float value = block % 3 ? tree.getClampingThresMinLog() : tree.getClampingThresMaxLog();
    for (unsigned dx = 0; dx < size; ++dx)
      for (unsigned dy = 0; dy < size; ++dy)
        for (unsigned dz = 0; dz < size; ++dz)
          tree.setNodeValue(octomap::OcTreeKey(x0 + dx, y0 + dy, z0 + dz), value);
  }
  tree.updateInnerOccupancy();
  tree.prune();
  return tree;
}

struct Update {
  std::vector<std::uint64_t> keys;
  std::vector<std::uint8_t> hit;
};

Update RandomUpdate(std::mt19937& rng, int count) {
  std::uniform_int_distribution<unsigned> coord(32768 - 28, 32768 + 28);  // beyond the known space too
  std::bernoulli_distribution coin(0.3);
  std::set<std::uint64_t> seen;
  Update u;
  while (int(u.keys.size()) < count) {
    const std::uint64_t k = Pack(coord(rng), coord(rng), coord(rng));
    if (!seen.insert(k).second) continue;
    u.keys.push_back(k);
    u.hit.push_back(coin(rng));
  }
  return u;
}

void ExpectSameOutcomes(const std::vector<OccupancyOutcome>& a, const std::vector<OccupancyOutcome>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].skipped, b[i].skipped) << i;
    EXPECT_EQ(a[i].existed, b[i].existed) << i;
    EXPECT_EQ(a[i].before, b[i].before) << i;
    EXPECT_EQ(a[i].after, b[i].after) << i;
  }
}

TEST(UpdateOccupancyBatchTest, EqualsUpdateNodePerKeyOnRandomTrees) {
  std::mt19937 rng(7);
  std::size_t skipped = 0, trees_grown = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const octomap::OcTree start = RandomTree(rng);
    const Update update = RandomUpdate(rng, 20000);
    octomap::OcTree batch(start), per_key(start);
    const auto batch_outcomes = UpdateOccupancyBatch(&batch, update.keys, update.hit);
    const auto oracle_outcomes = UpdateOccupancyPerKey(&per_key, update.keys, update.hit);
    ExpectSameOutcomes(batch_outcomes, oracle_outcomes);
    EXPECT_EQ(batch.size(), per_key.size());
    EXPECT_EQ(Bytes(batch), Bytes(per_key)) << "trial " << trial << ": the lazy trees differ";
    batch.updateInnerOccupancy();
    per_key.updateInnerOccupancy();
    batch.prune();
    per_key.prune();
    EXPECT_EQ(Bytes(batch), Bytes(per_key)) << "trial " << trial << ": the pruned trees differ";
    for (const auto& o : batch_outcomes) skipped += o.skipped;
    trees_grown += batch.size() != start.size();
  }
  EXPECT_GT(skipped, 100u) << "the trees should hold clamped leaves and blocks to skip";
  EXPECT_GT(trees_grown, 0u);
}

TEST(UpdateOccupancyBatchTest, EmptyTreeAndSingleKey) {
  std::mt19937 rng(3);
  for (const int count : {1, 2, 500}) {
    const Update update = RandomUpdate(rng, count);
    octomap::OcTree batch(0.1), per_key(0.1);
    ExpectSameOutcomes(UpdateOccupancyBatch(&batch, update.keys, update.hit),
                       UpdateOccupancyPerKey(&per_key, update.keys, update.hit));
    EXPECT_EQ(Bytes(batch), Bytes(per_key)) << count;
    EXPECT_EQ(batch.size(), per_key.size());
  }
  octomap::OcTree tree(0.1);
  EXPECT_TRUE(UpdateOccupancyBatch(&tree, {}, {}).empty());
  EXPECT_EQ(tree.getRoot(), nullptr);
}

TEST(UpdateOccupancyBatchTest, KeysAtTheClampOfAPrunedBlockLeaveItPruned) {
  octomap::OcTree tree(0.1);
  for (unsigned dx = 0; dx < 4; ++dx)
    for (unsigned dy = 0; dy < 4; ++dy)
      for (unsigned dz = 0; dz < 4; ++dz)
        tree.setNodeValue(octomap::OcTreeKey(32768 + dx, 32768 + dy, 32768 + dz), tree.getClampingThresMinLog());
  tree.updateInnerOccupancy();
  tree.prune();
  const std::size_t pruned_size = tree.size();
  // Misses inside the fully empty block: skipped; the block stays one leaf.
  const std::vector<std::uint64_t> keys = {Pack(32768, 32768, 32768), Pack(32769, 32770, 32771)};
  const std::vector<std::uint8_t> misses = {0, 0};
  const auto outcomes = UpdateOccupancyBatch(&tree, keys, misses);
  EXPECT_TRUE(outcomes[0].skipped && outcomes[1].skipped);
  EXPECT_TRUE(outcomes[0].existed);
  EXPECT_EQ(outcomes[0].before, tree.getClampingThresMinLog());
  EXPECT_EQ(tree.size(), pruned_size);
  // A hit in it expands the block down to the leaf, which moves up by the hit log-odds.
  const std::vector<std::uint8_t> hits = {1, 0};
  const auto changed = UpdateOccupancyBatch(&tree, keys, hits);
  EXPECT_FALSE(changed[0].skipped);
  EXPECT_TRUE(changed[1].skipped);
  EXPECT_FLOAT_EQ(changed[0].after, tree.getClampingThresMinLog() + tree.getProbHitLog());
  EXPECT_GT(tree.size(), pruned_size);
}

TEST(UpdateOccupancyBatchTest, BadInputThrowsAndChangesNothing) {
  std::mt19937 rng(5);
  octomap::OcTree tree = RandomTree(rng);
  const std::string before = Bytes(tree);
  const std::vector<std::uint64_t> repeated = {Pack(32768, 32768, 32768), Pack(32770, 32768, 32768),
                                               Pack(32768, 32768, 32768)};
  EXPECT_THROW(UpdateOccupancyBatch(&tree, repeated, std::vector<std::uint8_t>{1, 0, 1}), std::invalid_argument);
  EXPECT_THROW(UpdateOccupancyBatch(&tree, repeated, std::vector<std::uint8_t>{1}), std::invalid_argument);
  EXPECT_EQ(Bytes(tree), before);
}

}  // namespace
}  // namespace scenic
