// Occupancy updates of many voxels of an OctoMap tree at once, in one descent per shared prefix
// of their keys instead of OctoMap's lookup plus root-to-leaf descent per key (updateNode).
//
// The result is the tree that updateNode(key, hit, lazy_eval = true) gives for each key in turn
// (the oracle, UpdateOccupancyPerKey, is that loop): the same nodes, the same log-odds, the same
// tree size, inner nodes left stale for one updateInnerOccupancy() afterwards. Each key is
// updated once; the updates of different keys commute (a pruned node is expanded, with its value
// copied into its eight children, before the first update below it), so the order of the descent
// (octree order) does not change the tree.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <octomap/OcTree.h>

namespace scenic {

// What the update did to one key.
struct OccupancyOutcome {
  // The key's leaf was already at the clamp in the update's direction: OctoMap skips it without
  // touching the tree (nothing created, nothing expanded), and so does the batch.
  bool skipped = false;
  bool existed = false;      // a node (leaf or pruned inner node) covered the key before
  float before = 0.0f;       // its log-odds before (0 when it did not exist)
  float after = 0.0f;        // the leaf's log-odds after (== before when skipped)
};

// Updates the leaf of every packed key (scenic's PackKey layout: x | y << 16 | z << 32) with
// OctoMap's hit (hit[i] true) or miss log-odds, lazily. Keys must be unique (any order); the
// outcomes are parallel to the keys. Throws std::invalid_argument when the spans differ in size
// or a key repeats, before changing anything.
std::vector<OccupancyOutcome> UpdateOccupancyBatch(octomap::OcTree* tree, std::span<const std::uint64_t> keys,
                                                   std::span<const std::uint8_t> hit);

// The oracle: for each key in turn OctoMap's search (the outcome's before) and updateNode.
std::vector<OccupancyOutcome> UpdateOccupancyPerKey(octomap::OcTree* tree, std::span<const std::uint64_t> keys,
                                                    std::span<const std::uint8_t> hit);

}  // namespace scenic
