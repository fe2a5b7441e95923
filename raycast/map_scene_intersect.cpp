// The map scene's ray queries: the user-geometry callbacks Embree calls (the bounds of a run of
// boxes, the intersection of rays with a run) and the single-ray cast of the map's users.
#include "raycast/map_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "raycast/map_scene_callbacks.h"

namespace scenic {
namespace {

// The single scene's primitive order, kept across chunks: occupied before frontier, then by key.
inline std::uint64_t RankOf(const MapScene::Box& box) {
  return box.key | (box.kind == std::uint8_t(HitKind::kFrontier) ? std::uint64_t(1) << 48 : 0);
}

}  // namespace

namespace map_scene_detail {

// The bounds Embree builds its BVH over: the run's, widened by a margin far above float rounding
// (1/1000 of a voxel, plus 1e-6 of the coordinates) and far below a voxel. Embree's node tests
// round differently from our slab test (fused multiply-adds), so with exact bounds it culled
// nodes holding a box our test hits at its very edge (an origin on a voxel face, a tie at a
// shared edge), and which box won depended on the BVH: with the margin every box our test hits
// is tested, so the first hit is that of the boxes alone, whatever the BVH or the layout.
void RunBounds(const RTCBoundsFunctionArguments* args) {
  const auto* chunk = static_cast<const MapScene::Chunk*>(args->geometryUserPtr);
  const MapScene::Run& run = chunk->runs[args->primID];
  float extent = 0;
  for (int a = 0; a < 3; ++a) extent = std::max({extent, std::abs(run.min[a]), std::abs(run.max[a])});
  const float margin = 1e-3f * chunk->box_size + 1e-6f * extent;
  RTCBounds* b = args->bounds_o;
  b->lower_x = run.min[0] - margin;
  b->lower_y = run.min[1] - margin;
  b->lower_z = run.min[2] - margin;
  b->upper_x = run.max[0] + margin;
  b->upper_y = run.max[1] + margin;
  b->upper_z = run.max[2] + margin;
}

}  // namespace map_scene_detail

namespace {

// Records box `prim`, entered at t0 (through the face normal to entry_axis, -1 when the ray starts
// inside), as the ray's hit unless the current hit is closer or ties with a lower rank. Reads the
// box records only on a tie (rare): the test itself never loads one.
inline bool AcceptHit(const MapScene::Chunk& chunk, unsigned prim, unsigned geom_id, const MapIntersectContext& context,
                      float t0, int entry_axis, RTCRay& ray, RTCHit& hit) {
  if (t0 == ray.tfar && hit.geomID != RTC_INVALID_GEOMETRY_ID &&
      RankOf(chunk.boxes[prim]) >= RankOf(*context.scene->Resolve(hit).box))
    return false;
  ray.tfar = t0;
  // The closest box so far is usually the final hit (Embree traverses front to back): start
  // loading its record now, so that it overlaps with the rest of the traversal (the caller then
  // prefetches its points from it; see NbvCostEvaluator::EvaluateOne).
  if (context.prefetch_hit) __builtin_prefetch(&chunk.boxes[prim]);
  hit.geomID = geom_id;
  hit.primID = prim;
  hit.instID[0] = RTC_INVALID_GEOMETRY_ID;  // the chunks are not instanced
  hit.u = hit.v = 0.0f;
  hit.Ng_x = hit.Ng_y = hit.Ng_z = 0.0f;
  if (entry_axis >= 0) (&hit.Ng_x)[entry_axis] = (&ray.dir_x)[entry_axis] > 0 ? -1.0f : 1.0f;
  return true;
}

// One slab of the slab test: the ray's interval [near, far] between the planes lo and hi of
// axis a. False (no interval) for an axis-parallel ray whose origin lies exactly on a plane.
inline bool Slab(float lo, float hi, float org, float inv, float* near_t, float* far_t) {
  *near_t = (lo - org) * inv;  // +-inf for an axis-parallel ray: the comparisons still work
  *far_t = (hi - org) * inv;
  if (*near_t > *far_t) std::swap(*near_t, *far_t);
  return !std::isnan(*near_t);
}

// Slab test of one ray against a run of one box, whose bounds are the box's own (min, and min +
// size, the float sum FillChunk forms for every box). A ray whose origin (at tnear) is inside the
// box hits it at tnear. Ties in t go to the box of lower rank, so the first hit depends neither
// on the BVH nor on the chunks.
inline bool IntersectOne(const MapScene::Chunk& chunk, const MapScene::Run& run, unsigned geom_id,
                         const MapIntersectContext& context, const float* inverse_direction, RTCRay& ray,
                         RTCHit& hit) {
  const float org[3] = {ray.org_x, ray.org_y, ray.org_z};
  float t0 = ray.tnear, t1 = ray.tfar;
  int entry_axis = -1;
  for (int a = 0; a < 3; ++a) {
    float near_t, far_t;
    if (!Slab(run.min[a], run.max[a], org[a], inverse_direction[a], &near_t, &far_t)) return false;
    if (near_t > t0) {
      t0 = near_t;
      entry_axis = a;
    }
    t1 = std::min(t1, far_t);
  }
  if (t0 > t1 || t0 > ray.tfar) return false;
  return AcceptHit(chunk, run.first_box, geom_id, context, t0, entry_axis, ray, hit);
}

// One ray against one run: the boxes' own slab test, with the two slabs that every box of the run
// shares (the same bounds across the run's axis) computed once. The maxima and minima of the
// slabs' distances are exact, so combining them in another order gives the per-box test's t.
// Along the run the boxes' entries are ordered, so the ray's first box is the one holding the
// point where it enters the run; that index is estimated from the entry point (its float error is
// ~1e-5 of a voxel), and the estimate and its two neighbours (the entry point on a shared face:
// either box, possibly tied) get the exact test, which also decides ties by rank. Writes the
// hit's primID as the box's index in its chunk.
inline bool IntersectRun(const MapScene::Chunk& chunk, unsigned run_index, unsigned geom_id,
                         const MapIntersectContext& context, const float* inverse_direction, RTCRay& ray,
                         RTCHit& hit) {
  const MapScene::Run& run = chunk.runs[run_index];
  if (run.length == 1) return IntersectOne(chunk, run, geom_id, context, inverse_direction, ray, hit);
  const float org[3] = {ray.org_x, ray.org_y, ray.org_z};
  const int axis = run.axis;
  // The shared slabs, in axis order as the per-box test takes them.
  float t0 = ray.tnear, t1 = ray.tfar;
  int entry_axis = -1;
  for (int a = 0; a < 3; ++a) {
    if (a == axis) continue;
    float near_t, far_t;
    if (!Slab(run.min[a], run.max[a], org[a], inverse_direction[a], &near_t, &far_t)) return false;  // as every box
    if (near_t > t0) {
      t0 = near_t;
      entry_axis = a;
    }
    t1 = std::min(t1, far_t);
  }
  // The run as a whole along its axis (its bounds contain its boxes'): reject, or find the entry.
  float run_near, run_far;
  float entry_t = t0;
  if (Slab(run.min[axis], run.max[axis], org[axis], inverse_direction[axis], &run_near, &run_far)) {
    entry_t = std::max(t0, run_near);
    if (entry_t > std::min(t1, run_far) || entry_t > ray.tfar) return false;
  }
  const float entry = org[axis] + entry_t * (&ray.dir_x)[axis];
  const float offset = (entry - run.min[axis]) / chunk.box_size;
  const int last = int(run.length) - 1;
  const bool estimated = std::isfinite(offset);
  const int estimate = estimated ? std::clamp(int(std::floor(offset)), 0, last) : 0;
  const int from = estimated ? std::max(0, estimate - 1) : 0;
  const int to = estimated ? std::min(last, estimate + 1) : last;
  bool updated = false;
  for (int j = from; j <= to; ++j) {
    const unsigned prim = run.first_box + unsigned(j);
    const float lo = chunk.axis_min[run.first_slot + unsigned(j)];  // == chunk.boxes[prim].min[axis]
    float near_t, far_t;
    if (!Slab(lo, lo + chunk.box_size, org[axis], inverse_direction[axis], &near_t, &far_t)) continue;
    const float box_t0 = std::max(t0, near_t);
    const float box_t1 = std::min(t1, far_t);
    if (box_t0 > box_t1 || box_t0 > ray.tfar) continue;
    // (On an exact tie between two axes' distances the normal may name the other axis than the
    // per-box test would; nothing reads the map scene's normals.)
    updated |= AcceptHit(chunk, prim, geom_id, context, box_t0, near_t > t0 ? axis : entry_axis, ray, hit);
  }
  return updated;
}

}  // namespace

namespace map_scene_detail {

void BoxIntersect(const RTCIntersectFunctionNArguments* args) {
  const auto* chunk = static_cast<const MapScene::Chunk*>(args->geometryUserPtr);
  const auto& context = *reinterpret_cast<const MapIntersectContext*>(args->context);
  if (args->N == 1) {
    if (!args->valid[0]) return;
    auto* rayhit = reinterpret_cast<RTCRayHit*>(args->rayhit);
    IntersectRun(*chunk, args->primID, args->geomID, context, context.inverse_direction, rayhit->ray, rayhit->hit);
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
    hit.instID[0] = RTCHitN_instID(hits, args->N, i, 0);
    const float inverse_direction[3] = {1.0f / ray.dir_x, 1.0f / ray.dir_y, 1.0f / ray.dir_z};
    if (IntersectRun(*chunk, args->primID, args->geomID, context, inverse_direction, ray, hit)) {
      RTCRayN_tfar(rays, args->N, i) = ray.tfar;
      RTCHitN_geomID(hits, args->N, i) = hit.geomID;
      RTCHitN_primID(hits, args->N, i) = hit.primID;
      RTCHitN_instID(hits, args->N, i, 0) = hit.instID[0];
      RTCHitN_Ng_x(hits, args->N, i) = hit.Ng_x;
      RTCHitN_Ng_y(hits, args->N, i) = hit.Ng_y;
      RTCHitN_Ng_z(hits, args->N, i) = hit.Ng_z;
      RTCHitN_u(hits, args->N, i) = 0.0f;
      RTCHitN_v(hits, args->N, i) = 0.0f;
    }
  }
}

}  // namespace map_scene_detail

void InitMapIntersectContext(MapIntersectContext* context, const MapScene& scene, bool prefetch_hit) {
  rtcInitIntersectContext(&context->embree);
  context->embree.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  context->prefetch_hit = prefetch_hit;
  context->scene = &scene;
}

RTCRayHit CastMapRay(const MapScene& scene, MapIntersectContext* context, const Eigen::Vector3f& origin,
                     const Eigen::Vector3f& direction, float near, float far) {
  RTCRayHit rh;
  rh.ray.org_x = origin.x();
  rh.ray.org_y = origin.y();
  rh.ray.org_z = origin.z();
  rh.ray.dir_x = direction.x();
  rh.ray.dir_y = direction.y();
  rh.ray.dir_z = direction.z();
  rh.ray.tnear = near;
  rh.ray.tfar = far;
  rh.ray.time = 0;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  SetRayDirection(context, direction.x(), direction.y(), direction.z());
  rtcIntersect1(scene.scene(), &context->embree, &rh);
  return rh;
}

}  // namespace scenic
