#include "raycast/map_scene.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "raycast/map_scene_callbacks.h"
#include "geometry/option_check.h"

namespace scenic {
namespace {

// `sorted` minus `remove` (both ascending) plus `add` (ascending, disjoint from the result).
std::vector<std::uint64_t> Replace(const std::vector<std::uint64_t>& sorted, const std::vector<std::uint64_t>& remove,
                                   const std::vector<std::uint64_t>& add) {
  std::vector<std::uint64_t> kept, result;
  std::set_difference(sorted.begin(), sorted.end(), remove.begin(), remove.end(), std::back_inserter(kept));
  std::merge(kept.begin(), kept.end(), add.begin(), add.end(), std::back_inserter(result));
  return result;
}

}  // namespace

void MapSceneOptions::Check() const {
  const OptionCheckFailure fail("MapSceneOptions");
  if (!std::isfinite(lambda_unit) || lambda_unit < 0) fail("lambda_unit", lambda_unit, "must be finite and >= 0 (0: squared voxel size)");
  if (chunk_voxels != 0 && (chunk_voxels < 2 || chunk_voxels > 1024 || !std::has_single_bit(unsigned(chunk_voxels))))
    fail("chunk_voxels", chunk_voxels, "must be 0 (one scene) or a power of two in [2, 1024]");
}

MapScene::MapScene(const EmbreeDevice& device, const VoxelMap& map, const MapSceneOptions& options)
    : device_(device), options_(options) {
  options_.Check();
  if (options_.chunk_voxels > 0) chunk_shift_ = std::countr_zero(unsigned(options_.chunk_voxels));
  Rebuild(map);
}

MapScene::~MapScene() = default;

RTCScene MapScene::scene() const { return generation_->scene.get(); }
std::size_t MapScene::num_boxes() const { return generation_->num_boxes; }
std::size_t MapScene::num_runs() const { return generation_->num_runs; }
std::size_t MapScene::num_chunks() const { return generation_->chunks.size(); }

std::uint64_t MapScene::ChunkIdOf(std::uint64_t packed_key) const {
  if (options_.chunk_voxels == 0) return 0;
  const VoxelKey key = UnpackKey(packed_key);
  return PackKey(VoxelKey(std::uint16_t(key[0] >> chunk_shift_), std::uint16_t(key[1] >> chunk_shift_),
                          std::uint16_t(key[2] >> chunk_shift_)));
}

namespace {

// The boxes of a chunk in run order along `axis`: sorted by the other two coordinates, then along
// the axis; a run ends where the row changes or a voxel is missing.
struct RunOrder {
  std::vector<std::pair<std::uint64_t, HitKind>> boxes;  // packed key, kind
  std::vector<std::uint16_t> lengths;
};
RunOrder OrderIntoRuns(const std::vector<std::pair<std::uint64_t, HitKind>>& boxes, int axis) {
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  auto sort_key = [&](std::uint64_t packed) {
    const VoxelKey k = UnpackKey(packed);
    return (std::uint64_t(k[b]) << 32) | (std::uint64_t(k[c]) << 16) | std::uint64_t(k[axis]);
  };
  RunOrder order;
  order.boxes = boxes;
  std::sort(order.boxes.begin(), order.boxes.end(),
            [&](const auto& x, const auto& y) { return sort_key(x.first) < sort_key(y.first); });
  for (std::size_t i = 0; i < order.boxes.size(); ++i) {
    const bool continues = i > 0 && sort_key(order.boxes[i].first) == sort_key(order.boxes[i - 1].first) + 1 &&
                           order.lengths.back() < std::numeric_limits<std::uint16_t>::max();
    if (continues) {
      ++order.lengths.back();
    } else {
      order.lengths.push_back(1);
    }
  }
  return order;
}

// A chunk's boxes (occupied, then frontier; each ascending) in the order FillChunk lays them out:
// with `runs`, in runs along the axis that gives the fewest (*axis); without, each box its own run.
RunOrder ChunkOrder(const std::vector<std::uint64_t>& occupied, const std::vector<std::uint64_t>& frontier, bool runs,
                    int* axis) {
  std::vector<std::pair<std::uint64_t, HitKind>> boxes;
  boxes.reserve(occupied.size() + frontier.size());
  for (std::uint64_t k : occupied) boxes.emplace_back(k, HitKind::kOccupied);
  for (std::uint64_t k : frontier) boxes.emplace_back(k, HitKind::kFrontier);
  RunOrder order;
  *axis = 0;
  if (!runs) {
    order.boxes = std::move(boxes);
    order.lengths.assign(order.boxes.size(), 1);
    return order;
  }
  for (int a = 0; a < 3; ++a) {
    RunOrder candidate = OrderIntoRuns(boxes, a);
    if (a == 0 || candidate.lengths.size() < order.lengths.size()) {
      order = std::move(candidate);
      *axis = a;
    }
  }
  return order;
}

}  // namespace

// One chunk's boxes from its occupied and frontier keys (each ascending), with the points' scaled
// lambda e. With `runs`, grouped into runs along the axis that gives the fewest; without, in key
// order (occupied, then frontier), each box its own run: the one-scene oracle layout.
std::shared_ptr<const MapScene::Chunk> MapScene::FillChunk(const VoxelMap& map, const Generation& generation,
                                                            const ChunkKeys& keys, bool runs) {
  int axis = 0;
  const RunOrder order = ChunkOrder(keys.occupied, keys.frontier, runs, &axis);

  auto chunk = std::make_shared<Chunk>();
  const float size = float(generation.resolution);
  chunk->box_size = size;
  chunk->boxes.reserve(order.boxes.size());
  chunk->runs.reserve(order.lengths.size());
  const double half = generation.resolution / 2;
  const double scale = 1.0 / generation.lambda_unit;
  std::vector<std::array<float, 3>> mins;  // the boxes' min corners (edge: size), for the runs
  mins.reserve(order.boxes.size());
  for (const auto& [packed, kind] : order.boxes) {
    const Eigen::Vector3d c = map.CentreOf(UnpackKey(packed));
    mins.push_back({float(c(0) - half), float(c(1) - half), float(c(2) - half)});
    Box box{};
    box.key = packed;
    box.kind = std::uint8_t(kind);
    box.first_block = std::uint32_t(chunk->blocks.size());
    if (kind == HitKind::kOccupied) {
      std::uint32_t count = 0;
      for (const MapPoint& p : map.PointsIn(UnpackKey(packed))) {
        if (count % kPointLanes == 0) chunk->blocks.push_back(PointBlock{});
        PointBlock& block = chunk->blocks.back();
        block.x[count % kPointLanes] = float(p.lambda_e.x() * scale);
        block.y[count % kPointLanes] = float(p.lambda_e.y() * scale);
        block.z[count % kPointLanes] = float(p.lambda_e.z() * scale);
        ++count;
      }
      box.point_count = count;
    }
    chunk->boxes.push_back(box);
  }
  // The run axis's rows: from the lowest key along it, each row's box min (FillChunk's own value).
  std::uint16_t lowest = std::numeric_limits<std::uint16_t>::max(), highest = 0;
  if (runs) {
    for (const Box& box : chunk->boxes) {
      const std::uint16_t k = UnpackKey(box.key)[axis];
      lowest = std::min(lowest, k);
      highest = std::max(highest, k);
    }
    if (!chunk->boxes.empty()) chunk->axis_min.resize(std::size_t(highest - lowest) + 1, 0.0f);
    // A run lies within these rows, so this bounds Run::length as well as Run::first_slot (the
    // one-scene layout's runs are single boxes).
    if (chunk->axis_min.size() > kMaxRunLength)
      throw std::logic_error("MapScene: a chunk wider than 1024 voxels (chunk_voxels is at most 1024)");
    for (std::size_t i = 0; i < chunk->boxes.size(); ++i)
      chunk->axis_min[UnpackKey(chunk->boxes[i].key)[axis] - lowest] = mins[i][axis];
  }
  std::uint32_t first = 0;
  for (std::uint16_t length : order.lengths) {
    const Box& head = chunk->boxes[first];
    const std::array<float, 3>& head_min = mins[first];
    const std::array<float, 3>& tail_min = mins[first + length - 1u];
    Run run{};
    for (int a = 0; a < 3; ++a) {
      run.min[a] = head_min[a];
      run.max[a] = (a == axis ? tail_min[a] : head_min[a]) + size;  // as each box's own bound: min + size
    }
    run.first_box = first;
    run.length = length;
    run.axis = std::uint32_t(axis);
    run.first_slot = runs ? std::uint32_t(UnpackKey(head.key)[axis] - lowest) : 0;
    chunk->runs.push_back(run);
    first += length;
  }
  return chunk;
}

void MapScene::CountPrimitives(Generation* generation) {
  for (const auto& chunk : generation->chunks) {
    generation->num_boxes += chunk->boxes.size();
    generation->num_runs += chunk->runs.size();
  }
}

// Fills the chunks of `keys` in parallel (no Embree call).
std::vector<std::shared_ptr<const MapScene::Chunk>> MapScene::FillChunks(const VoxelMap& map, const Generation& generation,
                                                                        const std::vector<ChunkKeys>& keys, bool runs) {
  std::vector<std::shared_ptr<const Chunk>> chunks(keys.size());
  tbb::parallel_for(std::size_t(0), keys.size(), [&](std::size_t c) {
    if (!keys[c].occupied.empty() || !keys[c].frontier.empty()) chunks[c] = FillChunk(map, generation, keys[c], runs);
  });
  return chunks;
}

// The scene of a generation: one user geometry per chunk (user pointer: the chunk, geometry ID:
// its index), one static BVH over all of their runs. Measured against the two-level alternatives
// (bench_raycast, and an SMC-heavy experiment run): instancing each chunk's own scene costs 13-16 %
// of the full cost's throughput in the benchmark room and ~30 % of the SMC's time in the
// experiment; Embree's two-level dynamic scene (RTC_BUILD_QUALITY_LOW) commits an update in 6 ms
// but is 20-40 % slower for the SMC's views; so an update re-fills only the touched chunks and
// rebuilds the one BVH. (That LOW once changed first hits was Embree's culling at box edges, fixed
// by map_scene_detail::RunBounds' margin; now every quality gives the same hits.) Build quality HIGH rather than
// MEDIUM: for user geometry it costs no measurable build time and the full cost is 8-11 % faster
// in the benchmark room. Commits run on this thread: a commit that fails inside a TBB task of
// ours never returns (seen with a failing allocation: Embree's cancellation of its tasks spins).
void MapScene::BuildScene(Generation* generation) const {
  SceneHandle scene(rtcNewScene(device_.get()));
  ThrowOnEmbreeError(device_.get(), "rtcNewScene (map scene)");
  for (std::size_t i = 0; i < generation->chunks.size(); ++i) {
    const Chunk& chunk = *generation->chunks[i];
    RTCGeometry geometry = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_USER);
    ThrowOnEmbreeError(device_.get(), "rtcNewGeometry (map chunk)");
    rtcSetGeometryUserPrimitiveCount(geometry, unsigned(chunk.runs.size()));
    rtcSetGeometryUserData(geometry, const_cast<Chunk*>(&chunk));  // read only, by the callbacks
    rtcSetGeometryBoundsFunction(geometry, map_scene_detail::RunBounds, nullptr);
    rtcSetGeometryIntersectFunction(geometry, map_scene_detail::BoxIntersect);
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(scene.get(), geometry, unsigned(i));
    rtcReleaseGeometry(geometry);
    ThrowOnEmbreeError(device_.get(), "rtcAttachGeometryByID (map chunk)");
  }
  rtcSetSceneFlags(scene.get(), RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(scene.get(), RTC_BUILD_QUALITY_HIGH);
  rtcCommitScene(scene.get());
  ThrowOnEmbreeError(device_.get(), "rtcCommitScene (map scene)");
  generation->scene = std::move(scene);
}

void MapScene::Rebuild(const VoxelMap& map) {
  // Keys grouped by chunk, ascending within each: chunk-major order of (chunk id, key).
  std::vector<std::pair<std::uint64_t, std::uint64_t>> occupied, frontier;
  occupied.reserve(map.NumOccupied());
  map.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) {
    const std::uint64_t packed = PackKey(key);
    occupied.emplace_back(ChunkIdOf(packed), packed);
  });
  for (std::uint64_t packed : map.frontier()) frontier.emplace_back(ChunkIdOf(packed), packed);
  std::sort(occupied.begin(), occupied.end());
  std::sort(frontier.begin(), frontier.end());
  if (occupied.size() + frontier.size() > std::numeric_limits<std::uint32_t>::max() / 2)
    throw std::length_error("MapScene: too many voxels for 32-bit primitive IDs");

  auto generation = std::make_unique<Generation>();
  generation->resolution = map.resolution();
  generation->lambda_unit = options_.lambda_unit > 0 ? options_.lambda_unit : map.resolution() * map.resolution();
  std::vector<ChunkKeys> keys;
  // Merge the two chunk-major lists so that chunk ids come out ascending.
  std::size_t i = 0, j = 0;
  while (i < occupied.size() || j < frontier.size()) {
    const bool take_occupied = j == frontier.size() || (i < occupied.size() && occupied[i].first <= frontier[j].first);
    const std::uint64_t id = take_occupied ? occupied[i].first : frontier[j].first;
    generation->ids.push_back(id);
    ChunkKeys& k = keys.emplace_back();
    for (; i < occupied.size() && occupied[i].first == id; ++i) k.occupied.push_back(occupied[i].second);
    for (; j < frontier.size() && frontier[j].first == id; ++j) k.frontier.push_back(frontier[j].second);
  }
  generation->chunks = FillChunks(map, *generation, keys, UsesRuns());
  CountPrimitives(generation.get());
  BuildScene(generation.get());
  generation_ = std::move(generation);  // nothing below the builds throws
}

SceneUpdateReport MapScene::Update(const VoxelMap& map, const IntegrationReport& changes) {
  SceneUpdateReport report;
  if (options_.chunk_voxels == 0 || map.resolution() != resolution()) {
    Rebuild(map);
    report.full = true;
    report.chunks = report.chunks_rebuilt = num_chunks();
    report.boxes_rebuilt = num_boxes();
    return report;
  }
  // The candidates of each touched chunk: keys whose occupied or frontier membership may have
  // changed (their final state is read from the map: the gathered lists may hold a key twice),
  // and chunks whose points changed.
  std::map<std::uint64_t, ChunkKeys> touched;
  for (const VoxelChange& c : changes.state_changes)
    if (c.before == VoxelState::kOccupied || c.after == VoxelState::kOccupied)
      touched[ChunkIdOf(PackKey(c.key))].occupied.push_back(PackKey(c.key));
  for (const VoxelKey& k : changes.points_changed) touched[ChunkIdOf(PackKey(k))];
  for (const auto* list : {&changes.frontier_added, &changes.frontier_removed})
    for (const VoxelKey& k : *list) touched[ChunkIdOf(PackKey(k))].frontier.push_back(PackKey(k));
  if (touched.empty()) {
    report.chunks = num_chunks();
    return report;
  }

  const Generation& old = *generation_;
  std::vector<std::uint64_t> ids;
  std::vector<ChunkKeys*> work;
  for (auto& [id, candidates] : touched) {
    ids.push_back(id);
    work.push_back(&candidates);
  }
  std::vector<ChunkKeys> keys(ids.size());
  tbb::parallel_for(std::size_t(0), ids.size(), [&](std::size_t w) {
    ChunkKeys& candidates = *work[w];
    candidates.occupied = SortedUniqueKeys(std::move(candidates.occupied));
    candidates.frontier = SortedUniqueKeys(std::move(candidates.frontier));
    std::vector<std::uint64_t> occupied_before, frontier_before, occupied_now, frontier_now;
    const auto at = std::lower_bound(old.ids.begin(), old.ids.end(), ids[w]);
    if (at != old.ids.end() && *at == ids[w])
      for (const Box& box : old.chunks[std::size_t(at - old.ids.begin())]->boxes)
        (box.kind == std::uint8_t(HitKind::kOccupied) ? occupied_before : frontier_before).push_back(box.key);
    std::sort(occupied_before.begin(), occupied_before.end());  // the boxes are in run order
    std::sort(frontier_before.begin(), frontier_before.end());
    for (std::uint64_t k : candidates.occupied)
      if (map.StateOf(UnpackKey(k)) == VoxelState::kOccupied) occupied_now.push_back(k);
    for (std::uint64_t k : candidates.frontier)
      if (map.frontier().count(k) != 0) frontier_now.push_back(k);
    keys[w].occupied = Replace(occupied_before, candidates.occupied, occupied_now);
    keys[w].frontier = Replace(frontier_before, candidates.frontier, frontier_now);
  });
  // The new generation: the old chunks merged with the rebuilt ones (removed when empty).
  auto generation = std::make_unique<Generation>();
  generation->resolution = old.resolution;
  generation->lambda_unit = old.lambda_unit;
  std::vector<std::shared_ptr<const Chunk>> rebuilt = FillChunks(map, *generation, keys, UsesRuns());  // null: now empty
  std::size_t o = 0;
  auto keep_old_until = [&](std::uint64_t end) {
    for (; o < old.ids.size() && old.ids[o] < end; ++o) {
      generation->ids.push_back(old.ids[o]);
      generation->chunks.push_back(old.chunks[o]);
    }
  };
  for (std::size_t w = 0; w < ids.size(); ++w) {
    keep_old_until(ids[w]);
    const bool existed = o < old.ids.size() && old.ids[o] == ids[w];
    if (existed) ++o;  // replaced or removed
    if (!existed && !rebuilt[w]) continue;  // touched, but empty before and after
    ++report.chunks_rebuilt;
    if (!rebuilt[w]) continue;
    report.boxes_rebuilt += rebuilt[w]->boxes.size();
    generation->ids.push_back(ids[w]);
    generation->chunks.push_back(std::move(rebuilt[w]));
  }
  keep_old_until(std::numeric_limits<std::uint64_t>::max());  // chunk ids have 48 bits
  CountPrimitives(generation.get());
  BuildScene(generation.get());
  generation_ = std::move(generation);  // nothing below the builds throws
  report.chunks = num_chunks();
  return report;
}

}  // namespace scenic
