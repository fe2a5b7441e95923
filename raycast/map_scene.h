// The Embree scene of a VoxelMap for the NBV cost (section 3.2.2): one axis-aligned box per
// occupied voxel and per frontier voxel, so that a ray from free space first hits the first voxel
// along it that is not empty (design.md: free space is left either through an occupied voxel or
// through an unobserved voxel bordering free space, a frontier voxel).
//
// Geometry choice: Embree user-geometry boxes with our own slab test. Measured on this machine
// (Embree 3.13.5, 136 k-voxel room, first hits, 1 thread): boxes ~5.6 M rays/s, exposed faces as
// quads ~5.0, 12 triangles per cube ~2.6. Boxes also build fastest (~31 ms vs 326 ms for
// triangles). The primitive is a run of boxes (Run); a hit's primID names the box itself.
//
// Layout: the boxes are partitioned into cubic chunks of `chunk_voxels` voxels per edge, each one
// Embree user geometry whose primitives are runs of boxes along a row (Run); one static BVH
// indexes them all. After an observation only the chunks its
// change report touches are filled anew from the map (the others are shared with the previous
// generation), then the BVH is rebuilt: the part Embree does not let us do incrementally without
// losing traversal speed or exactness (map_scene.cpp, BuildScene, has the measurements).
// `chunk_voxels = 0` puts every box in one chunk, rebuilt whole: the first round's layout, the
// oracle of the chunked one and the baseline of BM_SceneUpdate and BM_NbvCost_Layout.
//
// Determinism: the first hit of a ray does not depend on the layout or the BVH. Ties in t (a ray
// through an edge shared by two boxes) go to the box of lower rank, occupied before frontier, then
// by packed key: the order of the single scene's primitive IDs, across chunks as within one. The
// bounds Embree sees are widened by a tiny margin so that its own rounding never culls a box the
// slab test hits at its edge (map_scene.cpp, RunBounds).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "geometry/voxel_map.h"
#include "raycast/embree_device.h"

namespace scenic {

struct MapSceneOptions {
  // Reference unit of lambda in eq. 2 (design.md): covariances are divided by this (m^2) before
  // lambda e is formed, so that the cost can tell good views from bad. 0 means the squared voxel
  // size: a point as uncertain as one voxel has lambda = 1.
  double lambda_unit = 0.0;
  // Edge of a chunk in voxels: a power of two in [2, 1024], or 0 for one scene of every box.
  // 8, 16 and 32 measured within noise of each other in bench_raycast (docs/performance.md, "Incremental
  // scene"); 16 (0.8 m at 5 cm) keeps the chunk count in the hundreds for a room.
  int chunk_voxels = 16;
  void Check() const;  // throws std::invalid_argument naming the field
};

enum class HitKind : std::uint8_t { kNone = 0, kOccupied = 1, kFrontier = 2 };

class MapScene;

// Embree intersect context extended with what the box callback needs to know: whether the
// caller will read the hit's box (then the callback prefetches the record of each box it accepts,
// so that it is in cache when the traversal ends), and the scene (to rank a tie against a box of
// another chunk).
struct MapIntersectContext {
  RTCIntersectContext embree;  // first member: Embree passes a pointer to it to the callback
  bool prefetch_hit = false;
  const MapScene* scene = nullptr;
  // 1 / direction of the ray about to be cast with rtcIntersect1, set by the caller for each ray
  // (SetRayDirection): the slab test of every box the ray meets uses it instead of dividing.
  float inverse_direction[3] = {0, 0, 0};
};
inline void SetRayDirection(MapIntersectContext* context, float x, float y, float z) {
  context->inverse_direction[0] = 1.0f / x;  // +-inf for an axis-parallel ray: the slab test still works
  context->inverse_direction[1] = 1.0f / y;
  context->inverse_direction[2] = 1.0f / z;
}
void InitMapIntersectContext(MapIntersectContext* context, const MapScene& scene, bool prefetch_hit);

// One ray through `scene` from `origin` along `direction`, clipped to [near, far] in units of the
// direction's length; sets the context's inverse direction first (the box test needs it). Returns
// Embree's ray and hit: geomID RTC_INVALID_GEOMETRY_ID when nothing was hit, else
// MapScene::Resolve(hit) gives the box and tfar the distance.
RTCRayHit CastMapRay(const MapScene& scene, MapIntersectContext* context, const Eigen::Vector3f& origin,
                     const Eigen::Vector3f& direction, float near, float far);

// What an Update did, for benchmarks, tests and logs.
struct SceneUpdateReport {
  bool full = false;               // rebuilt from scratch (one-scene layout, or Rebuild)
  std::size_t chunks = 0;          // chunks after the update
  std::size_t chunks_rebuilt = 0;  // chunks filled anew, added or removed
  std::size_t boxes_rebuilt = 0;   // boxes in the chunks built anew
};

// Thread safety: build (constructor, Rebuild or Update), then query from many threads; Rebuild
// and Update must not run concurrently with queries.
// Error policy: Rebuild and Update give the strong guarantee. The new generation (the re-filled
// chunks, the unchanged ones shared, and the BVH over them) is built completely beside the old one
// and swapped in only after Embree's commit succeeded; if anything throws (an Embree error,
// memory), the scene answers exactly as before, resolution included.
class MapScene {
 public:
  MapScene(const EmbreeDevice& device, const VoxelMap& map, const MapSceneOptions& options = {});
  ~MapScene();
  MapScene(const MapScene&) = delete;
  MapScene& operator=(const MapScene&) = delete;

  // Builds the scene from the map's occupied and frontier voxels.
  void Rebuild(const VoxelMap& map);
  // Follows the map after the updates whose change lists `changes` holds (one report, or several
  // gathered with AppendChanges since the scene last followed the map): the chunks holding a
  // voxel that became or stopped being occupied or frontier, or whose points changed, are built
  // anew from the map; the others are kept. The result equals Rebuild(map) ray for ray
  // (tests/raycast/map_scene_test.cpp) when `changes` lists every change since then.
  SceneUpdateReport Update(const VoxelMap& map, const IntegrationReport& changes);

  RTCScene scene() const;
  std::size_t num_boxes() const;
  std::size_t num_runs() const;  // Embree primitives
  std::size_t num_chunks() const;
  double resolution() const { return generation_->resolution; }
  double lambda_unit() const { return generation_->lambda_unit; }

  // One record per box, 16 bytes, read once per ray that hits it (its bounds are its run's and
  // the chunk's axis_min): its kind and key, and where its points are.
  struct alignas(16) Box {
    std::uint64_t key : 48;       // packed voxel key
    std::uint64_t kind : 8;       // HitKind
    std::uint32_t first_block;    // index of its first point block in its chunk
    std::uint32_t point_count;
  };
  static_assert(sizeof(Box) == 16, "four boxes per cache line");
  // The scaled lambda e of up to kPointLanes points as a structure of arrays (x[8], y[8], z[8]),
  // zero-padded: eq. 3 runs over whole SIMD-width blocks.
  static constexpr std::uint32_t kPointLanes = 8;
  struct alignas(32) PointBlock {
    float x[kPointLanes];
    float y[kPointLanes];
    float z[kPointLanes];
  };
  // A run: consecutive boxes of one row of a chunk along one axis (their other two coordinates
  // equal), the primitive Embree indexes. A wall of a chunk is 16 runs instead of 256 boxes, so
  // the BVH an update rebuilds is over fewer primitives (benchmark room: 144 k boxes, 16.2 k runs). The ray's first box of a run is
  // decided by the same per-box slab test as before (map_scene.cpp, IntersectRun), so the first
  // hit is that of the boxes themselves.
  struct Run {
    float min[3];                 // min corner of its first box
    float max[3];                 // max corner of its last box
    std::uint32_t first_box;      // its boxes are boxes[first_box, first_box + length), ascending along axis
    std::uint32_t length : 11;    // <= 1024, the largest chunk edge (one box per run in the one-scene layout)
    std::uint32_t axis : 2;
    std::uint32_t first_slot : 11;  // its first box's row in the chunk's axis_min (box j: first_slot + j)
  };
  static constexpr std::uint32_t kMaxRunLength = 1024;
  static_assert(sizeof(Run) == 32, "two runs per cache line");
  // One chunk: its boxes, their runs and their point blocks; the user data of its Embree geometry.
  // Boxes are ordered run by run (the one-scene layout: occupied by key, then frontier by key,
  // each box its own run). Immutable once built; shared by the generations that hold it.
  struct Chunk {
    float box_size = 0;
    std::vector<Box> boxes;
    std::vector<Run> runs;
    std::vector<PointBlock> blocks;
    // The boxes' min coordinate along the chunk's run axis, one per row of the chunk across that
    // axis (a box's min along an axis depends only on its key there): all that the ray-run test
    // reads of a box, from a table of at most 1024 floats instead of the box records.
    std::vector<float> axis_min;
  };

  // The box a first hit refers to, and the point blocks of its chunk (box->first_block indexes
  // them). `hit` must be a hit of this scene (geomID valid).
  struct HitBox {
    const Box* box;
    const PointBlock* blocks;
  };
  HitBox Resolve(const RTCHit& hit) const {
    const Chunk& chunk = ChunkOfHit(hit);
    return {&chunk.boxes[hit.primID], chunk.blocks.data()};
  }

 private:
  // What queries see, replaced as a whole by Rebuild and Update.
  struct Generation {
    std::vector<std::uint64_t> ids;                    // chunk ids, ascending (one-scene layout: {0})
    std::vector<std::shared_ptr<const Chunk>> chunks;  // parallel to ids; index = geometry ID
    std::size_t num_boxes = 0, num_runs = 0;
    double resolution = 0, lambda_unit = 0;  // of the map it was built from; the boxes' edge and lambda's unit
    SceneHandle scene;  // declared last: released first, while the chunks it points to exist
  };
  struct ChunkKeys {
    std::vector<std::uint64_t> occupied, frontier;  // ascending
  };
  const Chunk& ChunkOfHit(const RTCHit& hit) const { return *generation_->chunks[hit.geomID]; }
  std::uint64_t ChunkIdOf(std::uint64_t packed_key) const;
  static std::shared_ptr<const Chunk> FillChunk(const VoxelMap& map, const Generation& generation, const ChunkKeys& keys,
                                                bool runs);
  static std::vector<std::shared_ptr<const Chunk>> FillChunks(const VoxelMap& map, const Generation& generation,
                                                              const std::vector<ChunkKeys>& keys, bool runs);
  void BuildScene(Generation* generation) const;
  static void CountPrimitives(Generation* generation);  // num_boxes and num_runs from its chunks
  // Runs of boxes as primitives; the one-scene oracle layout keeps one box per primitive.
  bool UsesRuns() const { return options_.chunk_voxels != 0; }

  const EmbreeDevice& device_;
  MapSceneOptions options_;
  int chunk_shift_ = 0;  // log2(chunk_voxels); unused for the one-scene layout
  std::unique_ptr<Generation> generation_;
};

}  // namespace scenic
