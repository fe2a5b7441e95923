#include "raycast/map_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace scenic {
namespace {

void BoxBounds(const RTCBoundsFunctionArguments* args) {
  const auto* contents = static_cast<const MapScene::Contents*>(args->geometryUserPtr);
  const float* lo = contents->boxes[args->primID].min;
  const float size = float(contents->resolution);
  RTCBounds* b = args->bounds_o;
  b->lower_x = lo[0];
  b->lower_y = lo[1];
  b->lower_z = lo[2];
  b->upper_x = lo[0] + size;
  b->upper_y = lo[1] + size;
  b->upper_z = lo[2] + size;
}

// Slab test of one ray against one box. A ray whose origin (at tnear) is inside the box hits it
// at tnear. Ties in t go to the lower primitive ID, so the first hit does not depend on the BVH.
inline void IntersectOne(const MapScene::Contents& scene, unsigned prim, unsigned geom_id, bool prefetch, RTCRay& ray,
                         RTCHit& hit) {
  const float* lo = scene.boxes[prim].min;
  const float size = float(scene.resolution);
  const float org[3] = {ray.org_x, ray.org_y, ray.org_z};
  const float dir[3] = {ray.dir_x, ray.dir_y, ray.dir_z};
  float t0 = ray.tnear, t1 = ray.tfar;
  int entry_axis = -1;
  for (int a = 0; a < 3; ++a) {
    const float inv = 1.0f / dir[a];  // +-inf for an axis-parallel ray: the comparisons still work
    float near_t = (lo[a] - org[a]) * inv, far_t = (lo[a] + size - org[a]) * inv;
    if (near_t > far_t) std::swap(near_t, far_t);
    if (std::isnan(near_t)) return;  // origin exactly on a slab plane of an axis-parallel ray
    if (near_t > t0) {
      t0 = near_t;
      entry_axis = a;
    }
    t1 = std::min(t1, far_t);
  }
  if (t0 > t1) return;
  if (t0 > ray.tfar || (t0 == ray.tfar && hit.geomID != RTC_INVALID_GEOMETRY_ID && prim >= hit.primID)) return;
  ray.tfar = t0;
  // The closest box so far is usually the final hit (Embree traverses front to back): start
  // loading its points now, so the cost of the hit overlaps with the rest of the traversal.
  const MapScene::Box& box = scene.boxes[prim];
  if (prefetch && box.point_count > 0) {
    const char* block = reinterpret_cast<const char*>(scene.blocks.data() + box.first_block);
    __builtin_prefetch(block);
    __builtin_prefetch(block + 64);
  }
  hit.geomID = geom_id;
  hit.primID = prim;
  hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  hit.u = hit.v = 0.0f;
  hit.Ng_x = hit.Ng_y = hit.Ng_z = 0.0f;
  if (entry_axis >= 0) (&hit.Ng_x)[entry_axis] = dir[entry_axis] > 0 ? -1.0f : 1.0f;
}

void BoxIntersect(const RTCIntersectFunctionNArguments* args) {
  const auto* scene = static_cast<const MapScene::Contents*>(args->geometryUserPtr);
  const bool prefetch = reinterpret_cast<const MapIntersectContext*>(args->context)->prefetch_points;
  if (args->N == 1) {
    if (!args->valid[0]) return;
    auto* rayhit = reinterpret_cast<RTCRayHit*>(args->rayhit);
    IntersectOne(*scene, args->primID, args->geomID, prefetch, rayhit->ray, rayhit->hit);
    return;
  }
  // Packets (not used by Scenic, supported for completeness): gather, intersect, scatter.
  for (unsigned i = 0; i < args->N; ++i) {
    if (!args->valid[i]) continue;
    RTCRayN* rays = RTCRayHitN_RayN(args->rayhit, args->N);
    RTCHitN* hits = RTCRayHitN_HitN(args->rayhit, args->N);
    RTCRay ray;
    ray.org_x = RTCRayN_org_x(rays, args->N, i);
    ray.org_y = RTCRayN_org_y(rays, args->N, i);
    ray.org_z = RTCRayN_org_z(rays, args->N, i);
    ray.dir_x = RTCRayN_dir_x(rays, args->N, i);
    ray.dir_y = RTCRayN_dir_y(rays, args->N, i);
    ray.dir_z = RTCRayN_dir_z(rays, args->N, i);
    ray.tnear = RTCRayN_tnear(rays, args->N, i);
    ray.tfar = RTCRayN_tfar(rays, args->N, i);
    RTCHit hit;
    hit.geomID = RTCHitN_geomID(hits, args->N, i);
    hit.primID = RTCHitN_primID(hits, args->N, i);
    IntersectOne(*scene, args->primID, args->geomID, prefetch, ray, hit);
    if (hit.geomID == args->geomID && hit.primID == args->primID) {
      RTCRayN_tfar(rays, args->N, i) = ray.tfar;
      RTCHitN_geomID(hits, args->N, i) = hit.geomID;
      RTCHitN_primID(hits, args->N, i) = hit.primID;
      RTCHitN_instID(hits, args->N, i, 0) = RTC_INVALID_GEOMETRY_ID;
      RTCHitN_Ng_x(hits, args->N, i) = hit.Ng_x;
      RTCHitN_Ng_y(hits, args->N, i) = hit.Ng_y;
      RTCHitN_Ng_z(hits, args->N, i) = hit.Ng_z;
      RTCHitN_u(hits, args->N, i) = 0.0f;
      RTCHitN_v(hits, args->N, i) = 0.0f;
    }
  }
}

}  // namespace

void InitMapIntersectContext(MapIntersectContext* context, bool prefetch_points) {
  rtcInitIntersectContext(&context->embree);
  context->embree.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  context->prefetch_points = prefetch_points;
}

void MapSceneOptions::Check() const {
  if (!std::isfinite(lambda_unit) || lambda_unit < 0) {
    std::ostringstream message;
    message << "MapSceneOptions.lambda_unit must be finite and >= 0 (0: squared voxel size), got "
            << lambda_unit;
    throw std::invalid_argument(message.str());
  }
}

MapScene::MapScene(const EmbreeDevice& device, const VoxelMap& map, const MapSceneOptions& options)
    : device_(device), options_(options) {
  options_.Check();
  Rebuild(map);
}

MapScene::~MapScene() = default;

std::unique_ptr<MapScene::Contents> MapScene::BuildContents(const VoxelMap& map) const {
  auto contents = std::make_unique<Contents>();
  contents->resolution = map.resolution();
  contents->lambda_unit = options_.lambda_unit > 0 ? options_.lambda_unit : contents->resolution * contents->resolution;
  // Boxes in key order (occupied, then frontier) so that primitive IDs are deterministic.
  std::vector<std::uint64_t> occupied;
  occupied.reserve(map.NumOccupied());
  map.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) { occupied.push_back(PackKey(key)); });
  std::sort(occupied.begin(), occupied.end());
  std::vector<std::uint64_t> frontier(map.frontier().begin(), map.frontier().end());
  std::sort(frontier.begin(), frontier.end());
  if (occupied.size() + frontier.size() > std::numeric_limits<std::uint32_t>::max() / 2)
    throw std::length_error("MapScene: too many voxels for 32-bit primitive IDs");

  std::vector<Box>& boxes = contents->boxes;
  std::vector<PointBlock>& blocks = contents->blocks;
  boxes.reserve(occupied.size() + frontier.size());
  const double half = contents->resolution / 2;
  const double scale = 1.0 / contents->lambda_unit;
  auto add = [&](std::uint64_t packed, HitKind kind) {
    const Eigen::Vector3d c = map.CentreOf(UnpackKey(packed));
    Box box{};
    for (int a = 0; a < 3; ++a) box.min[a] = float(c(a) - half);
    box.key = packed;
    box.kind = std::uint8_t(kind);
    box.first_block = std::uint32_t(blocks.size());
    if (kind == HitKind::kOccupied) {
      std::uint32_t count = 0;
      for (const MapPoint& p : map.PointsIn(UnpackKey(packed))) {
        if (count % kPointLanes == 0) blocks.push_back(PointBlock{});
        PointBlock& block = blocks.back();
        block.x[count % kPointLanes] = float(p.lambda_e.x() * scale);
        block.y[count % kPointLanes] = float(p.lambda_e.y() * scale);
        block.z[count % kPointLanes] = float(p.lambda_e.z() * scale);
        ++count;
      }
      box.point_count = count;
    }
    boxes.push_back(box);
  };
  for (std::uint64_t k : occupied) add(k, HitKind::kOccupied);
  for (std::uint64_t k : frontier) add(k, HitKind::kFrontier);
  return contents;
}

void MapScene::Rebuild(const VoxelMap& map) {
  std::unique_ptr<Contents> contents = BuildContents(map);
  SceneHandle scene(rtcNewScene(device_.get()));
  ThrowOnEmbreeError(device_.get(), "rtcNewScene");
  if (!contents->boxes.empty()) {
    RTCGeometry geometry = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_USER);
    ThrowOnEmbreeError(device_.get(), "rtcNewGeometry (map scene)");
    rtcSetGeometryUserPrimitiveCount(geometry, unsigned(contents->boxes.size()));
    rtcSetGeometryUserData(geometry, contents.get());
    rtcSetGeometryBoundsFunction(geometry, BoxBounds, nullptr);
    rtcSetGeometryIntersectFunction(geometry, BoxIntersect);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene.get(), geometry);
    rtcReleaseGeometry(geometry);
    ThrowOnEmbreeError(device_.get(), "rtcAttachGeometry (map scene)");
  }
  rtcSetSceneFlags(scene.get(), RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(scene.get(), RTC_BUILD_QUALITY_MEDIUM);
  rtcCommitScene(scene.get());
  ThrowOnEmbreeError(device_.get(), "rtcCommitScene (map scene)");
  // Nothing below throws: the new scene and what it indexes replace the old ones together.
  scene_ = std::move(scene);  // the old scene is released before its contents
  contents_ = std::move(contents);
}

}  // namespace scenic
