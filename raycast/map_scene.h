// The Embree scene of a VoxelMap for the NBV cost (section 3.2.2): one axis-aligned box per
// occupied voxel and per frontier voxel, so that a ray from free space first hits the first voxel
// along it that is not empty (design.md: free space is left either through an occupied voxel or
// through an unobserved voxel bordering free space, a frontier voxel).
//
// Geometry choice: Embree user-geometry boxes with our own slab test. Measured on this machine
// (Embree 3.13.5, 136 k-voxel room, first hits, 1 thread): boxes ~5.6 M rays/s, exposed faces as
// quads ~5.0, 12 triangles per cube ~2.6. Boxes also build fastest (~31 ms vs 326 ms for
// triangles) and carry the voxel identity directly as the primitive ID.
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
  void Check() const;  // throws std::invalid_argument naming the field
};

enum class HitKind : std::uint8_t { kNone = 0, kOccupied = 1, kFrontier = 2 };

// Embree intersect context extended with what the box callback needs to know: whether the
// caller will read the hit's points (then the callback prefetches them).
struct MapIntersectContext {
  RTCIntersectContext embree;  // first member: Embree passes a pointer to it to the callback
  bool prefetch_points = false;
};
void InitMapIntersectContext(MapIntersectContext* context, bool prefetch_points);

// Thread safety: build (constructor or Rebuild), then query from many threads; Rebuild must not
// run concurrently with queries.
// Error policy: Rebuild gives the strong guarantee. The new boxes, point blocks and BVH are built
// completely beside the old ones and swapped in only after Embree's commit succeeded; if anything
// throws (an Embree error, memory), the scene answers exactly as before.
class MapScene {
 public:
  MapScene(const EmbreeDevice& device, const VoxelMap& map, const MapSceneOptions& options = {});
  ~MapScene();
  MapScene(const MapScene&) = delete;
  MapScene& operator=(const MapScene&) = delete;

  // Follows the map after an Integrate (strong guarantee, above). The scene is rebuilt from the map's occupied and frontier
  // voxels: bench_raycast's BM_SceneUpdate shows this costs tens of milliseconds for the 136 k-voxel
  // room, less than scoring one SMC iteration, and it keeps points, frontier and boxes consistent.
  void Rebuild(const VoxelMap& map);

  RTCScene scene() const { return scene_.get(); }
  std::size_t num_boxes() const { return contents_->boxes.size(); }
  double resolution() const { return contents_->resolution; }
  double lambda_unit() const { return contents_->lambda_unit; }

  // One record per box, 32 bytes, so that the intersect callback and the cost of a hit read one
  // cache line: the box, its kind and key, and where its points are.
  struct alignas(32) Box {
    float min[3];                 // min corner; edge = resolution
    std::uint32_t first_block;    // index of its first point block
    std::uint64_t key;            // packed voxel key
    std::uint32_t point_count;
    std::uint8_t kind;            // HitKind
  };
  // The scaled lambda e of up to kPointLanes points as a structure of arrays (x[8], y[8], z[8]),
  // zero-padded: eq. 3 runs over whole SIMD-width blocks.
  static constexpr std::uint32_t kPointLanes = 8;
  struct alignas(32) PointBlock {
    float x[kPointLanes];
    float y[kPointLanes];
    float z[kPointLanes];
  };

  // What the BVH indexes; the Embree callbacks read it through the geometry's user pointer, so
  // it lives on the heap and is replaced as a whole with the scene that points to it.
  struct Contents {
    double resolution = 0, lambda_unit = 0;
    std::vector<Box> boxes;
    std::vector<PointBlock> blocks;
  };

  const Box& box(std::uint32_t prim) const { return contents_->boxes[prim]; }
  HitKind KindOf(std::uint32_t prim) const { return HitKind(contents_->boxes[prim].kind); }
  std::uint64_t KeyOf(std::uint32_t prim) const { return contents_->boxes[prim].key; }
  const PointBlock* blocks() const { return contents_->blocks.data(); }
  float box_size() const { return float(contents_->resolution); }

 private:
  std::unique_ptr<Contents> BuildContents(const VoxelMap& map) const;

  const EmbreeDevice& device_;
  MapSceneOptions options_;
  std::unique_ptr<Contents> contents_;
  SceneHandle scene_;  // declared after contents_: released first, while its user data still exists
};

}  // namespace scenic
