// The voxel map's update: free space along the rays, occupancy, point association, the change
// report and the derived state it keeps in step (frontier, indices, known bounds).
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

std::vector<std::uint64_t> VoxelMap::ComputeFreeKeys(std::span<const Eigen::Vector3d> points,
                                                    const std::vector<std::uint32_t>& accepted,
                                                    const std::vector<std::uint64_t>& end_keys,
                                                    std::span<const Eigen::Vector3d> origins) const {
  // Every key of a ray lies in the key bounding box of its two ends, so the union of all rays'
  // keys fits a bitmap over the bounding box of all ends (unless that box is huge: then sort).
  // OctoMap's traversal works in float and can step one key past an end on a voxel boundary, so the
  // box is padded by one key, and a key still outside it goes to the (sorted) fallback list.
  std::vector<std::uint64_t> ends = end_keys;
  for (const Eigen::Vector3d& o : origins) ends.push_back(PackKey(*KeyOf(o)));
  const auto [lo, hi] = KeyBounds(ends, 1);
  const bool use_bitmap = BoxCells(lo, hi) <= KeyBitmap::kMaxCells;
  KeyBitmap bitmap(use_bitmap ? lo : std::array<int, 3>{0, 0, 0}, use_bitmap ? hi : std::array<int, 3>{-1, -1, -1});
  tbb::enumerable_thread_specific<std::vector<std::uint64_t>> local_keys;  // keys outside the bitmap
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, accepted.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      octomap::KeyRay ray;
                      for (std::size_t j = range.begin(); j != range.end(); ++j) {
                        const Eigen::Vector3d& p = points[accepted[j]];
                        for (const Eigen::Vector3d& o : origins) {
                          if (!tree_->computeRayKeys(octomap::point3d(o.x(), o.y(), o.z()),
                                                     octomap::point3d(p.x(), p.y(), p.z()), ray))
                            continue;
                          for (const VoxelKey& k : ray) {
                            if (use_bitmap && bitmap.Contains(k)) bitmap.Insert(k);
                            else local_keys.local().push_back(PackKey(k));
                          }
                        }
                      }
                    });
  std::vector<std::uint64_t> keys = use_bitmap ? bitmap.SortedKeys() : std::vector<std::uint64_t>{};
  if (use_bitmap && local_keys.empty()) return keys;
  for (const auto& v : local_keys) keys.insert(keys.end(), v.begin(), v.end());
  return SortedUniqueKeys(std::move(keys));
}

IntegrationReport VoxelMap::Integrate(std::span<const Eigen::Vector3d> points,
                                      std::span<const Eigen::Matrix3d> covariances,
                                      std::span<const Eigen::Vector3d> sensor_origins) {
  if (points.size() != covariances.size()) {
    std::ostringstream message;
    message << "Integrate: " << points.size() << " points but " << covariances.size()
            << " covariances";
    throw std::invalid_argument(message.str());
  }
  for (std::size_t i = 0; i < sensor_origins.size(); ++i) {
    if (!KeyOf(sensor_origins[i])) {
      std::ostringstream message;
      message << "Integrate: sensor origin " << i << " is not finite or out of the map's range";
      throw std::invalid_argument(message.str());
    }
  }

  IntegrationReport report;
  report.points_in = points.size();

  // Phase 1a: validate points.
  std::vector<std::uint32_t> accepted;
  std::vector<std::uint64_t> end_keys;  // parallel to `accepted`
  accepted.reserve(points.size());
  end_keys.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite() || !covariances[i].allFinite()) {
      ++report.rejected_non_finite;
    } else if (!IsSymmetricPositiveDefinite(covariances[i])) {
      ++report.rejected_not_spd;
    } else if (const auto key = KeyOf(points[i]); !key) {
      ++report.rejected_out_of_bounds;
    } else {
      accepted.push_back(std::uint32_t(i));
      end_keys.push_back(PackKey(*key));
    }
  }
  report.points_accepted = accepted.size();

  // Phase 1b: compute the update (free keys along rays, occupied end keys), in parallel.
  std::vector<std::uint64_t> occupied_keys = SortedUniqueKeys(end_keys);
  std::vector<std::uint64_t> free_keys;
  if (!sensor_origins.empty() && !accepted.empty()) {
    free_keys = ComputeFreeKeys(points, accepted, end_keys, sensor_origins);
    // Occupied wins: a voxel that ends a ray is not also carved in the same update.
    std::vector<std::uint64_t> difference;
    difference.reserve(free_keys.size());
    std::set_difference(free_keys.begin(), free_keys.end(), occupied_keys.begin(),
                        occupied_keys.end(), std::back_inserter(difference));
    free_keys.swap(difference);
  }
  ApplyOccupancy(free_keys, occupied_keys, &report);  // phase 2
  AssociatePoints(points, covariances, accepted, end_keys, &report);
  return report;
}

// Phase 2 of Integrate: the occupancy updates, then the change report and the frontier.
void VoxelMap::ApplyOccupancy(const std::vector<std::uint64_t>& free_keys, const std::vector<std::uint64_t>& occupied_keys,
                              IntegrationReport* report_out) {
  IntegrationReport& report = *report_out;
  // A voxel already clamped in the direction of its update cannot change (OctoMap would only look
  // it up and return): in a mapped area most carved voxels are already fully empty. The updates
  // run in one descent per shared key prefix (UpdateOccupancyBatch, exactly OctoMap's per-key
  // updateNode; measured on a 20 k-point pair: lookups and updates ~45 -> 13 ms). Lazy: inner
  // nodes are brought up to date once below, not along every leaf's path (131 -> 104 ms earlier).
  // The two key lists are disjoint (Integrate removed the occupied keys from the free ones).
  std::vector<std::uint64_t> all_touched;
  std::vector<std::uint8_t> hit;
  all_touched.reserve(free_keys.size() + occupied_keys.size());
  hit.reserve(free_keys.size() + occupied_keys.size());
  for (std::size_t f = 0, o = 0; f < free_keys.size() || o < occupied_keys.size();) {  // the sorted union
    const bool take_occupied = f == free_keys.size() || (o < occupied_keys.size() && occupied_keys[o] < free_keys[f]);
    all_touched.push_back(take_occupied ? occupied_keys[o++] : free_keys[f++]);
    hit.push_back(take_occupied ? 1 : 0);
  }
  const std::vector<OccupancyOutcome> outcomes = UpdateOccupancyBatch(tree_.get(), all_touched, hit);
  const float occupied_from = tree_->getOccupancyThresLog();
  const auto state = [&](float log_odds) { return log_odds >= occupied_from ? VoxelState::kOccupied : VoxelState::kEmpty; };
  std::vector<std::uint64_t> touched;
  std::vector<VoxelState> before, after;
  touched.reserve(all_touched.size());
  before.reserve(all_touched.size());
  after.reserve(all_touched.size());
  for (std::size_t i = 0; i < all_touched.size(); ++i) {
    const OccupancyOutcome& outcome = outcomes[i];
    if (outcome.skipped) continue;
    touched.push_back(all_touched[i]);
    before.push_back(outcome.existed ? state(outcome.before) : VoxelState::kUnobserved);
    // Each key is updated once, so the leaf's value is final (pruning below merges only equal leaves).
    after.push_back(state(outcome.after));
  }
  if (!touched.empty()) {
    tree_->updateInnerOccupancy();
    tree_->prune();
  }
  report.voxels_updated = touched.size();
  FinishUpdate(touched, before, after, &report);

}

// The point store: data association of each accepted point against the points of its (still)
// occupied end voxel; fused under the gate, added otherwise, the least certain dropped over the cap.
void VoxelMap::AssociatePoints(std::span<const Eigen::Vector3d> points, std::span<const Eigen::Matrix3d> covariances,
                               const std::vector<std::uint32_t>& accepted, const std::vector<std::uint64_t>& end_keys,
                               IntegrationReport* report_out) {
  IntegrationReport& report = *report_out;
  // Per point, in parallel (the tree is only read, each point's own work): whether its voxel is
  // occupied, and the point as stored (its λe needs an eigen-decomposition). The association
  // itself stays in point order (points of one voxel depend on each other).
  std::vector<std::optional<MapPoint>> incoming(accepted.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, accepted.size(), 512),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t j = range.begin(); j != range.end(); ++j)
                        if (StateOf(UnpackKey(end_keys[j])) == VoxelState::kOccupied)
                          incoming[j] = MakeMapPoint(points[accepted[j]], covariances[accepted[j]]);
                    });
  std::vector<std::uint64_t> points_changed;
  for (std::size_t j = 0; j < accepted.size(); ++j) {
    const std::uint64_t packed = end_keys[j];
    if (!incoming[j]) {
      ++report.points_in_unoccupied_voxel;
      continue;
    }
    std::vector<MapPoint>& stored = points_[packed];
    int best = -1;
    double best_distance = options_.association_gate;
    for (std::size_t i = 0; i < stored.size(); ++i) {
      const double d2 = MahalanobisSquared(incoming[j]->mean, incoming[j]->covariance, stored[i].mean,
                                           stored[i].covariance);
      if (d2 < best_distance) {
        best_distance = d2;
        best = int(i);
      }
    }
    if (best >= 0) {
      stored[std::size_t(best)] = FusePoints(stored[std::size_t(best)], *incoming[j]);
      ++report.points_fused;
    } else {
      stored.push_back(*incoming[j]);
      ++num_points_;
      ++report.points_added;
      if (stored.size() > std::size_t(options_.max_points_per_voxel)) {
        const auto least_certain = std::max_element(
            stored.begin(), stored.end(),
            [](const MapPoint& a, const MapPoint& b) { return MaxEigenvalue(a) < MaxEigenvalue(b); });
        stored.erase(least_certain);
        --num_points_;
        ++report.points_dropped_by_cap;
      }
    }
    points_changed.push_back(packed);
  }
  for (std::uint64_t k : SortedUniqueKeys(std::move(points_changed))) report.points_changed.push_back(UnpackKey(k));
}

IntegrationReport VoxelMap::SetVoxelStates(std::span<const Eigen::Vector3d> positions,
                                           VoxelState state) {
  std::vector<std::uint64_t> keys;
  keys.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const std::optional<VoxelKey> key = KeyOf(positions[i]);
    if (!key) {
      std::ostringstream message;
      message << "SetVoxelStates: position " << i << " is not finite or out of the map's range";
      throw std::invalid_argument(message.str());
    }
    keys.push_back(PackKey(*key));
  }
  keys = SortedUniqueKeys(std::move(keys));
  std::vector<VoxelState> before(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) before[i] = StateOf(UnpackKey(keys[i]));

  const float occupied_value = octomap::logodds(options_.clamp_max);
  const float empty_value = octomap::logodds(options_.clamp_min);
  if (state == VoxelState::kUnobserved) {
    RebuildTreeWithout(keys);
  } else {
    for (std::uint64_t k : keys)
      tree_->setNodeValue(UnpackKey(k), state == VoxelState::kOccupied ? occupied_value : empty_value);
  }
  IntegrationReport report;
  report.voxels_updated = keys.size();
  FinishUpdate(keys, before, StatesOf(keys), &report);
  return report;
}

void VoxelMap::RebuildTreeWithout(const std::vector<std::uint64_t>& sorted_keys) {
  // OctoMap 1.9.7's deleteNode deletes an inner node whose children were all deleted without
  // freeing its child array (an assertion in its debug builds, a leak otherwise), so deleting
  // voxels rebuilds the tree from the leaves that stay. O(map size); only hand-built maps use it.
  auto rebuilt = std::make_unique<octomap::OcTree>(options_.resolution);
  rebuilt->setProbHit(options_.probability_hit);
  rebuilt->setProbMiss(options_.probability_miss);
  rebuilt->setClampingThresMin(options_.clamp_min);
  rebuilt->setClampingThresMax(options_.clamp_max);
  rebuilt->setOccupancyThres(0.5);
  if (tree_->getRoot() != nullptr) {
    const unsigned max_depth = tree_->getTreeDepth();
    for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
      const unsigned size = 1u << (max_depth - it.getDepth());
      const VoxelKey base = it.getIndexKey();
      const float value = it->getLogOdds();
      for (unsigned dz = 0; dz < size; ++dz)
        for (unsigned dy = 0; dy < size; ++dy)
          for (unsigned dx = 0; dx < size; ++dx) {
            const VoxelKey key(std::uint16_t(base[0] + dx), std::uint16_t(base[1] + dy),
                               std::uint16_t(base[2] + dz));
            if (!std::binary_search(sorted_keys.begin(), sorted_keys.end(), PackKey(key)))
              rebuilt->setNodeValue(key, value, true);
          }
    }
    rebuilt->updateInnerOccupancy();
    rebuilt->prune();
  }
  tree_ = std::move(rebuilt);
  RecomputeKnownBounds();  // the removed voxels may have been the extreme ones
}

std::vector<VoxelState> VoxelMap::StatesOf(const std::vector<std::uint64_t>& keys) const {
  std::vector<VoxelState> states(keys.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keys.size(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) states[i] = StateOf(UnpackKey(keys[i]));
                    });
  return states;
}

void VoxelMap::FinishUpdate(const std::vector<std::uint64_t>& touched, const std::vector<VoxelState>& before,
                            const std::vector<VoxelState>& after_states, IntegrationReport* report) {
  std::vector<VoxelIndex::Entry> occupied_added;
  std::vector<std::uint64_t> occupied_removed;
  // Frontier status depends on a voxel's own state and on whether its face neighbours are
  // empty, so the candidates are the changed voxels and, where emptiness changed, their
  // neighbours.
  std::vector<std::uint64_t> changed;
  std::vector<std::uint64_t> emptiness_changed;
  changed.reserve(touched.size());
  for (std::size_t i = 0; i < touched.size(); ++i) {
    const VoxelKey key = UnpackKey(touched[i]);
    const VoxelState after = after_states[i];
    if (after == before[i]) continue;
    if (before[i] == VoxelState::kUnobserved) ExtendKnownBounds(key);  // newly known: may widen them
    report->state_changes.push_back({key, before[i], after});
    changed.push_back(touched[i]);
    if ((after == VoxelState::kEmpty) != (before[i] == VoxelState::kEmpty)) emptiness_changed.push_back(touched[i]);
    if (after == VoxelState::kOccupied) occupied_added.push_back({CentreOf(key), touched[i]});
    if (before[i] == VoxelState::kOccupied) {
      occupied_removed.push_back(touched[i]);
      if (const auto it = points_.find(touched[i]); it != points_.end()) {
        report->points_removed_with_voxel += it->second.size();
        num_points_ -= it->second.size();
        points_.erase(it);
      }
    }
  }
  occupied_index_.Update(occupied_added, occupied_removed);
  std::vector<std::uint64_t> frontier_candidates;
  const auto [lo, hi] = KeyBounds(changed, 1);
  if (!changed.empty() && BoxCells(lo, hi) <= KeyBitmap::kMaxCells) {
    KeyBitmap candidates(lo, hi);
    for (std::uint64_t k : changed) candidates.Insert(UnpackKey(k));
    for (std::uint64_t k : emptiness_changed)
      for (const VoxelKey& n : FaceNeighbours(UnpackKey(k))) candidates.Insert(n);
    frontier_candidates = candidates.SortedKeys();
  } else {
    frontier_candidates = changed;
    for (std::uint64_t k : emptiness_changed)
      for (const VoxelKey& n : FaceNeighbours(UnpackKey(k))) frontier_candidates.push_back(PackKey(n));
    frontier_candidates = SortedUniqueKeys(std::move(frontier_candidates));
  }
  std::vector<VoxelIndex::Entry> frontier_added;
  std::vector<std::uint64_t> frontier_removed;
  // Per candidate, in parallel (reads only): bit 0 whether it is a frontier voxel now, bit 1
  // whether it was one.
  std::vector<std::uint8_t> flags(frontier_candidates.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, frontier_candidates.size(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        const std::uint64_t k = frontier_candidates[i];
                        flags[i] = std::uint8_t((ComputeIsFrontier(UnpackKey(k)) ? 1 : 0) | (frontier_.count(k) ? 2 : 0));
                      }
                    });
  // One reserve for the additions instead of rehashing as the set grows (a fresh map's first
  // update adds ~350 k); nothing depends on the set's iteration order (its users sort).
  frontier_.reserve(frontier_.size() + std::size_t(std::count(flags.begin(), flags.end(), std::uint8_t(1))));
  for (std::size_t c = 0; c < frontier_candidates.size(); ++c) {
    const std::uint64_t k = frontier_candidates[c];
    const VoxelKey key = UnpackKey(k);
    if (flags[c] == 1) {  // became a frontier voxel
      frontier_.insert(k);
      frontier_added.push_back({CentreOf(key), k});
      report->frontier_added.push_back(key);
    } else if (flags[c] == 2) {  // stopped being one
      frontier_.erase(k);
      frontier_removed.push_back(k);
      report->frontier_removed.push_back(key);
    }
  }
  frontier_index_.Update(frontier_added, frontier_removed);
}

}  // namespace scenic
