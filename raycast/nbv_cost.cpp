#include "raycast/nbv_cost.h"

#include <algorithm>
#include <cmath>
#include <bit>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

// exp(x) for x <= 0 in float, written so that a loop over it vectorises (Cephes' expf: range
// reduction by ln 2, degree-5 polynomial; relative error below 2e-7 on [-87, 0]).
inline float ExpNonPositive(float x) {
  x = x < -87.0f ? -87.0f : x;
  const float n = std::floor(x * 1.44269504088896341f + 0.5f);
  float r = x - n * 0.693359375f;
  r = r + n * 2.12194440e-4f;
  const float r2 = r * r;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float y = p * r2 + r + 1.0f;
  const float scale = std::bit_cast<float>((std::int32_t(n) + 127) << 23);
  return y * scale;
}

// Eq. 3 on the scene's structure of arrays: mean over the voxel's points of eq. 2, in blocks of
// kPointLanes (the arrays are zero-padded), with the lanes beyond the point count weighted 0 and
// the lanes summed in a fixed order, so that the loop vectorises and the result is deterministic.
inline float VoxelRayCostSoA(const MapScene::HitBox& hit, float rx, float ry, float rz) {
  constexpr std::uint32_t kLanes = MapScene::kPointLanes;
  const MapScene::Box& box = *hit.box;
  const std::uint32_t count = box.point_count;
  if (count == 0) return 1.0f;
  float sum = 0.0f;
  for (std::uint32_t block = 0; block * kLanes < count; ++block) {
    const MapScene::PointBlock& b = hit.blocks[box.first_block + block];
    float phi[kLanes];
    for (std::uint32_t j = 0; j < kLanes; ++j) {  // vectorised: one SIMD block of points
      const float cx = b.y[j] * rz - b.z[j] * ry;
      const float cy = b.z[j] * rx - b.x[j] * rz;
      const float cz = b.x[j] * ry - b.y[j] * rx;
      phi[j] = ExpNonPositive(-std::sqrt(cx * cx + cy * cy + cz * cz));  // eq. 2
    }
    // Only the block's points: the padded lanes would add +0.0f, which changes no sum (the sum is
    // never -0), so this is the sum over all lanes bit for bit, with fewer dependent adds.
    const std::uint32_t points = std::min(kLanes, count - block * kLanes);
    for (std::uint32_t j = 0; j < points; ++j) sum += phi[j];
  }
  return sum / float(count);
}

// The depth at which a ray (origin, direction d with depth as its parameter) leaves the voxel of
// packed key `key` (edge `resolution`): the nearest of the three far slabs, in double.
double ExitDepth(double resolution, std::uint64_t key, const Eigen::Vector3f& origin, const Eigen::Vector3f& d) {
  const Eigen::Vector3d centre = CentreAtResolution(resolution, UnpackKey(key));
  double exit = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) continue;
    const double face = centre[a] + (d[a] > 0 ? 0.5 : -0.5) * resolution;
    exit = std::min(exit, (face - double(origin[a])) / double(d[a]));
  }
  return exit;
}

// NbvCostOptions::look_through on the scene: casts again from just past every frontier box the ray
// enters before `look_through`, until it meets an occupied box, a frontier box at or beyond it, or
// nothing (nullopt). The scene holds exactly the occupied and frontier voxels, so this is the
// reference's voxel walk restricted to the voxels that can stop it.
std::optional<MapScene::HitBox> FirstHitLookingThrough(const MapScene& scene, MapIntersectContext* context,
                                                       const Eigen::Vector3f& origin, const Eigen::Vector3f& d,
                                                       float near, float far, float look_through) {
  float from = near;
  // A step past the exit face far below a voxel: the next cast starts inside the next voxel.
  const double past = 1e-4 * scene.resolution();
  while (from < far) {
    const RTCRayHit rh = CastMapRay(scene, context, origin, d, from, far);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    const MapScene::HitBox hit = scene.Resolve(rh.hit);
    if (hit.box->kind == std::uint8_t(HitKind::kOccupied) || rh.ray.tfar >= look_through) return hit;
    const float next = float(ExitDepth(scene.resolution(), hit.box->key, origin, d) + past);
    from = next > from ? next : std::nextafter(from, far);  // always forward
  }
  return std::nullopt;
}

void CheckPoses(std::span<const Pose> poses) {
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!poses[i].IsFinite() || std::abs(poses[i].rotation.norm() - 1.0) > 1e-6) {
      std::ostringstream message;
      message << "NBV cost: pose " << i << " is not finite or its quaternion is not unit";
      throw std::invalid_argument(message.str());
    }
  }
}

template <typename Body>
void ParallelOverPoses(int threads, std::size_t n, int grain, const Body& body) {
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, std::size_t(grain)),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t i = range.begin(); i != range.end(); ++i) body(i);
                      });
  });
}

}  // namespace

double PointRayCost(const Eigen::Vector3d& lambda_e, const Eigen::Vector3d& unit_ray) {
  return std::exp(-lambda_e.cross(unit_ray).norm());
}

double VoxelRayCost(std::span<const Eigen::Vector3d> lambda_es, const Eigen::Vector3d& unit_ray) {
  if (lambda_es.empty()) return 1.0;
  double sum = 0;
  for (const Eigen::Vector3d& le : lambda_es) sum += PointRayCost(le, unit_ray);
  return sum / double(lambda_es.size());
}

double ViewCost(std::span<const double> ray_costs) {
  if (ray_costs.empty()) throw std::invalid_argument("ViewCost: no rays");
  double sum = 0;
  for (double c : ray_costs) sum += c;
  return sum / double(ray_costs.size());
}

void NbvCostOptions::Check() const {
  const OptionCheckFailure fail("NbvCostOptions");
  if (rays_x < 1 || rays_x > 4096) fail("rays_x", rays_x, "must be in [1, 4096]");
  if (rays_y < 1 || rays_y > 4096) fail("rays_y", rays_y, "must be in [1, 4096]");
  if (!(gamma >= 0 && gamma <= 1)) fail("gamma", gamma, "must be in [0, 1]");
  if (threads < 0) fail("threads", threads, "must be >= 0 (0 = all)");
  if (grain < 1) fail("grain", grain, "must be >= 1");
  if (!(look_through >= 0) || !std::isfinite(look_through)) fail("look_through", look_through, "must be finite and >= 0");
}

std::vector<Eigen::Vector3d> CameraRayGrid(const PinholeCamera& camera, int rays_x, int rays_y) {
  camera.Check();
  std::vector<Eigen::Vector3d> grid;
  grid.reserve(std::size_t(rays_x) * std::size_t(rays_y));
  for (int j = 0; j < rays_y; ++j) {
    const double v = (j + 0.5) * camera.height / rays_y - 0.5;
    for (int i = 0; i < rays_x; ++i) {
      const double u = (i + 0.5) * camera.width / rays_x - 0.5;
      grid.push_back(camera.PixelToRay(u, v));
    }
  }
  return grid;
}

NbvCostEvaluator::NbvCostEvaluator(const MapScene& scene, const PinholeCamera& camera,
                                   const NbvCostOptions& options)
    : scene_(scene), camera_(camera), options_(options) {
  options_.Check();
  grid_ = CameraRayGrid(camera_, options_.rays_x, options_.rays_y);
  for (const auto& d : grid_) grid_inverse_norm_.push_back(float(1.0 / d.norm()));
}

// The look-through rule (NbvCostOptions::look_through): each ray's cost at once, in ray order.
double NbvCostEvaluator::EvaluateOneLookingThrough(const Pose& pose) const {
  const Eigen::Matrix3f rotation = pose.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f origin = pose.position.cast<float>();
  MapIntersectContext context;
  InitMapIntersectContext(&context, scene_, /*prefetch_hit=*/false);
  double sum = 0;
  for (std::size_t i = 0; i < grid_.size(); ++i) sum += CastRay(&context, rotation, origin, i).cost;
  return sum / double(grid_.size());  // eq. 4
}

RayResult NbvCostEvaluator::CastRay(MapIntersectContext* context, const Eigen::Matrix3f& rotation,
                                    const Eigen::Vector3f& origin, std::size_t i) const {
  const Eigen::Vector3f d = rotation * grid_[i].cast<float>();
  std::optional<MapScene::HitBox> first;
  if (LooksThrough()) {
    first = FirstHitLookingThrough(scene_, context, origin, d, float(camera_.near), float(camera_.far),
                                   float(options_.look_through));
  } else {
    const RTCRayHit rh = CastMapRay(scene_, context, origin, d, float(camera_.near), float(camera_.far));
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) first = scene_.Resolve(rh.hit);
  }
  RayResult r;
  r.cost = options_.gamma;
  if (!first) return r;
  r.kind = HitKind(first->box->kind);
  r.key = first->box->key;
  if (r.kind == HitKind::kOccupied) {
    const float s = grid_inverse_norm_[i];
    r.cost = VoxelRayCostSoA(*first, d.x() * s, d.y() * s, d.z() * s);
  }
  return r;
}

double NbvCostEvaluator::EvaluateOne(const Pose& pose) const {
  if (LooksThrough()) return EvaluateOneLookingThrough(pose);
  const Eigen::Matrix3f rotation = pose.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f origin = pose.position.cast<float>();
  MapIntersectContext context;
  InitMapIntersectContext(&context, scene_, /*prefetch_hit=*/true);
  // Software pipelining, so that each load has whole traversals to arrive: the traversal of ray i
  // prefetches the record of its hit box (the callback); after ray i + kReadLag's traversal that
  // record is read and the box's points are prefetched; after ray i + kPsiLag's, ray i's psi is
  // computed from them. The costs are still summed in ray order, so the result is bit-identical to
  // computing each ray's cost at once.
  struct Pending {
    MapScene::HitBox hit{nullptr, nullptr};  // box null: the ray's cost is gamma
    float rx = 0, ry = 0, rz = 0;             // unit ray direction
  };
  // The lags as measured (bench_raycast, 5000 views, 2 threads, binaries alternated; traversal
  // alone / full cost, median of five rounds): record read after 1 and psi after 2 traversals (the
  // previous code) 0.75, 1 and 3 0.77, 2 and 4 0.78 (2 and 5: 0.71-0.74 in three runs). With 1 and
  // 2, perf put the evaluation's hottest load on the points' second cache line; with 1 and 3, on
  // the points' prefetch, which waits for the record.
  constexpr std::size_t kReadLag = 2, kPsiLag = 4;
  constexpr std::size_t kRing = 8;  // more slots than the last lag, a power of two: % is a mask
  static_assert(kReadLag >= 1 && kPsiLag > kReadLag && kPsiLag < kRing && (kRing & (kRing - 1)) == 0);
  Pending ring[kRing];  // ray j in ring[j % kRing]
  double sum = 0;
  const auto load = [](Pending* p) {  // the record is in cache: keep occupied boxes, prefetch points
    if (p->hit.box == nullptr) return;
    const MapScene::Box& box = *p->hit.box;
    if (box.kind != std::uint8_t(HitKind::kOccupied)) {
      p->hit.box = nullptr;
    } else if (box.point_count > 0) {
      const char* block = reinterpret_cast<const char*>(p->hit.blocks + box.first_block);
      __builtin_prefetch(block);
      __builtin_prefetch(block + 64);
    }
  };
  const auto finish = [&](const Pending& p) {
    sum += p.hit.box ? double(VoxelRayCostSoA(p.hit, p.rx, p.ry, p.rz)) : options_.gamma;
  };
  const std::size_t n = grid_.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f d = rotation * grid_[i].cast<float>();
    const RTCRayHit rh = CastMapRay(scene_, &context, origin, d, float(camera_.near), float(camera_.far));
    Pending& next = ring[i % kRing];  // ray i - kRing's slot, finished kRing - kPsiLag rays ago
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      const float s = grid_inverse_norm_[i];
      next = {scene_.Resolve(rh.hit), d.x() * s, d.y() * s, d.z() * s};  // the box is not read yet
    } else {
      next = {};
    }
    if (i >= kReadLag) load(&ring[(i - kReadLag) % kRing]);
    if (i >= kPsiLag) finish(ring[(i - kPsiLag) % kRing]);
  }
  // The last rays drain here, not in extra loop steps: a branch around the cast in the loop cost
  // 1-3 % of the full cost (bench_raycast, alternated).
  for (std::size_t j = n > kReadLag ? n - kReadLag : 0; j < n; ++j) load(&ring[j % kRing]);
  for (std::size_t j = n > kPsiLag ? n - kPsiLag : 0; j < n; ++j) finish(ring[j % kRing]);
  return sum / double(n);  // eq. 4
}

std::vector<double> NbvCostEvaluator::Evaluate(std::span<const Pose> poses) const {
  CheckPoses(poses);
  std::vector<double> costs(poses.size());
  ParallelOverPoses(options_.threads, poses.size(), options_.grain,
                    [&](std::size_t i) { costs[i] = EvaluateOne(poses[i]); });
  return costs;
}

std::uint64_t NbvCostEvaluator::CountHits(std::span<const Pose> poses) const {
  CheckPoses(poses);
  std::vector<std::uint32_t> hits(poses.size());
  ParallelOverPoses(options_.threads, poses.size(), options_.grain, [&](std::size_t p) {
    const Eigen::Matrix3f rotation = poses[p].rotation.toRotationMatrix().cast<float>();
    const Eigen::Vector3f origin = poses[p].position.cast<float>();
    MapIntersectContext context;
    InitMapIntersectContext(&context, scene_, /*prefetch_hit=*/false);  // traversal only
    std::uint32_t count = 0;
    for (const Eigen::Vector3d& g : grid_) {
      const Eigen::Vector3f d = rotation * g.cast<float>();
      const RTCRayHit rh = CastMapRay(scene_, &context, origin, d, float(camera_.near), float(camera_.far));
      count += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    hits[p] = count;
  });
  std::uint64_t total = 0;
  for (std::uint32_t h : hits) total += h;
  return total;
}

std::vector<RayResult> NbvCostEvaluator::CastView(const Pose& pose) const {
  CheckPoses(std::span<const Pose>(&pose, 1));
  const Eigen::Matrix3f rotation = pose.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f origin = pose.position.cast<float>();
  MapIntersectContext context;
  InitMapIntersectContext(&context, scene_, /*prefetch_hit=*/false);  // the record is read right after each cast
  std::vector<RayResult> results;
  results.reserve(grid_.size());
  for (std::size_t i = 0; i < grid_.size(); ++i) results.push_back(CastRay(&context, rotation, origin, i));
  return results;
}

ReferenceNbvCost::ReferenceNbvCost(const VoxelMap& map, const PinholeCamera& camera,
                                   const NbvCostOptions& options, const MapSceneOptions& scene_options)
    : map_(map), camera_(camera), options_(options) {
  options_.Check();
  scene_options.Check();
  lambda_unit_ = scene_options.lambda_unit > 0 ? scene_options.lambda_unit : map.resolution() * map.resolution();
  grid_ = CameraRayGrid(camera_, options_.rays_x, options_.rays_y);
}

std::vector<RayResult> ReferenceNbvCost::CastView(const Pose& pose) const {
  CheckPoses(std::span<const Pose>(&pose, 1));
  const Eigen::Matrix3d rotation = pose.rotation.toRotationMatrix();
  std::vector<RayResult> results;
  results.reserve(grid_.size());
  std::vector<Eigen::Vector3d> lambda_es;
  for (const Eigen::Vector3d& g : grid_) {
    const Eigen::Vector3d d = rotation * g;
    if (options_.look_through > camera_.near) {
      results.push_back(WalkLookingThrough(pose, d, &lambda_es));
      continue;
    }
    const double length = d.norm();
    const Eigen::Vector3d unit = d / length;
    const Eigen::Vector3d start = pose.position + camera_.near * d;
    octomap::point3d end;
    const bool occupied = map_.octree().castRay(octomap::point3d(float(start.x()), float(start.y()), float(start.z())),
                                                octomap::point3d(float(unit.x()), float(unit.y()), float(unit.z())),
                                                end, /*ignoreUnknownCells=*/false,
                                                (camera_.far - camera_.near) * length);
    RayResult r;
    r.cost = options_.gamma;
    const std::optional<VoxelKey> key = map_.KeyOf(Eigen::Vector3d(end.x(), end.y(), end.z()));
    if (occupied && key) {
      r = OccupiedHit(*key, unit, &lambda_es);
    } else if (key && map_.StateOf(*key) == VoxelState::kUnobserved) {
      r.kind = HitKind::kFrontier;  // castRay stopped at an unobserved voxel
      r.key = PackKey(*key);
    }
    results.push_back(r);
  }
  return results;
}

RayResult ReferenceNbvCost::OccupiedHit(const VoxelKey& key, const Eigen::Vector3d& unit_ray,
                                        std::vector<Eigen::Vector3d>* lambda_es) const {
  RayResult r;
  r.kind = HitKind::kOccupied;
  r.key = PackKey(key);
  lambda_es->clear();  // the caller's buffer, reused across rays
  for (const MapPoint& p : map_.PointsIn(key)) lambda_es->push_back(p.lambda_e.cast<double>() / lambda_unit_);
  r.cost = VoxelRayCost(*lambda_es, unit_ray);  // eqs. 2-3
  return r;
}

RayResult ReferenceNbvCost::WalkLookingThrough(const Pose& pose, const Eigen::Vector3d& d,
                                               std::vector<Eigen::Vector3d>* lambda_es) const {
  const Eigen::Vector3d start = pose.position + camera_.near * d, end = pose.position + camera_.far * d;
  octomap::KeyRay keys;
  const octomap::OcTree& tree = map_.octree();
  RayResult r;
  r.cost = options_.gamma;
  if (!tree.computeRayKeys(octomap::point3d(float(start.x()), float(start.y()), float(start.z())),
                           octomap::point3d(float(end.x()), float(end.y()), float(end.z())), keys))
    return r;  // out of the map's range
  const double h = map_.resolution();
  for (const VoxelKey& key : keys) {
    const VoxelState state = map_.StateOf(key);
    if (state == VoxelState::kEmpty) continue;
    // The depth at which the ray enters this voxel: the farthest of the three near slabs.
    const Eigen::Vector3d centre = map_.CentreOf(key);
    double entry = camera_.near;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0) continue;
      const double face = centre[a] - (d[a] > 0 ? 0.5 : -0.5) * h;
      entry = std::max(entry, (face - pose.position[a]) / d[a]);
    }
    if (state == VoxelState::kOccupied) return OccupiedHit(key, d.normalized(), lambda_es);
    if (entry >= options_.look_through && map_.IsFrontier(key)) {
      r.kind = HitKind::kFrontier;
      r.key = PackKey(key);
      return r;
    }
  }
  return r;
}

double ReferenceNbvCost::Evaluate(const Pose& pose) const {
  std::vector<double> costs;
  for (const RayResult& r : CastView(pose)) costs.push_back(r.cost);
  return ViewCost(costs);
}

std::vector<double> ReferenceNbvCost::Evaluate(std::span<const Pose> poses) const {
  CheckPoses(poses);
  std::vector<double> costs(poses.size());
  ParallelOverPoses(options_.threads, poses.size(), 1, [&](std::size_t i) { costs[i] = Evaluate(poses[i]); });
  return costs;
}

}  // namespace scenic
