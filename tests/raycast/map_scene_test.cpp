// The chunked, incremental MapScene against its oracles: a scene built from scratch and the
// one-scene layout (chunk_voxels = 0), ray for ray, after a sequence of random observations.
#include "raycast/map_scene.h"

#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "raycast/nbv_cost.h"

namespace scenic {
namespace {

constexpr double kResolution = 0.05;

// A 3 x 2.5 x 1.5 m room: walls occupied, the inside empty but for a block left unobserved (so
// that there is a frontier), as the map of a first few observations looks.
VoxelMap MakeRoom() {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, walls, unknown;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 50; ++j)
      for (int k = 0; k < 30; ++k) {
        const Eigen::Vector3d c = kResolution * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
        const bool wall = i == 0 || j == 0 || k == 0 || i == 59 || j == 49 || k == 29;
        (wall ? walls : empty).push_back(c);
        if (i > 35 && j > 25 && k > 8 && !wall) unknown.push_back(c);
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(unknown, VoxelState::kUnobserved);
  map.SetVoxelStates(walls, VoxelState::kOccupied);
  return map;
}

// An observation from a random origin inside the room: points with random anisotropic
// covariances on a random patch, either of a wall (new points in occupied voxels) or in the
// unobserved block (new occupied voxels, free space and frontier carved towards them).
IntegrationReport Observe(VoxelMap* map, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0, 1), c(-0.5, 0.5), sigma(0.004, 0.05);
  const Eigen::Vector3d origin(0.3 + 1.4 * u(*rng), 0.3 + 1.0 * u(*rng), 0.3 + 0.9 * u(*rng));
  const double extent = 0.1 + 0.5 * u(*rng);
  Eigen::Vector3d centre, spread;
  if (u(*rng) < 0.5) {  // a wall: x = 0 or 3 m, or the floor
    const int wall = int(u(*rng) * 3);
    centre = Eigen::Vector3d(0.3 + 2.4 * u(*rng), 0.3 + 1.9 * u(*rng), 0.2 + 1.1 * u(*rng));
    spread = Eigen::Vector3d(extent, extent, extent);
    const int axis = wall == 2 ? 2 : 0;
    centre(axis) = wall == 1 ? 2.975 : 0.025;
    spread(axis) = 0.0;
  } else {  // the unobserved block x > 1.8, y > 1.3, z > 0.45
    centre = Eigen::Vector3d(1.9 + 1.0 * u(*rng), 1.4 + 1.0 * u(*rng), 0.5 + 0.9 * u(*rng));
    spread = Eigen::Vector3d(extent, extent, 0.2 * extent);
  }
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
  for (int p = 0; p < 400; ++p) {
    points.push_back(centre + spread.cwiseProduct(Eigen::Vector3d(c(*rng), c(*rng), c(*rng))));
    const Eigen::Matrix3d rotation =
        Eigen::Quaterniond(Eigen::Vector4d(c(*rng), c(*rng), c(*rng), c(*rng)).normalized()).toRotationMatrix();
    const Eigen::Vector3d s(sigma(*rng), sigma(*rng), sigma(*rng));
    covariances.push_back(rotation * s.cwiseAbs2().asDiagonal() * rotation.transpose());
  }
  return map->Integrate(points, covariances, std::vector<Eigen::Vector3d>{origin});
}

std::vector<Pose> RandomPoses(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> px(0.2, 2.8), py(0.2, 2.3), pz(0.2, 1.3), angle(-M_PI, M_PI),
      pitch(-0.8, 0.8);
  std::vector<Pose> poses;
  for (int i = 0; i < 30; ++i) poses.push_back(Pose::FromPositionYawPitch({px(rng), py(rng), pz(rng)}, angle(rng), pitch(rng)));
  return poses;
}

// Every ray's first hit and cost, bit for bit.
std::vector<RayResult> CastAll(const MapScene& scene, const std::vector<Pose>& poses) {
  PinholeCamera camera;
  camera.far = 4.0;
  const NbvCostEvaluator evaluator(scene, camera);
  std::vector<RayResult> all;
  for (const Pose& pose : poses) {
    const std::vector<RayResult> rays = evaluator.CastView(pose);
    all.insert(all.end(), rays.begin(), rays.end());
  }
  return all;
}

void ExpectSameRays(const std::vector<RayResult>& a, const std::vector<RayResult>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  std::size_t different = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    different += a[i].kind != b[i].kind || a[i].key != b[i].key || a[i].cost != b[i].cost;
  EXPECT_EQ(different, 0u) << what << ": " << different << " of " << a.size() << " rays differ";
}

MapSceneOptions Chunked(int voxels) {
  MapSceneOptions options;
  options.chunk_voxels = voxels;
  return options;
}

TEST(MapSceneTest, IncrementalUpdatesEqualFreshScenesRayForRay) {
  const EmbreeDevice device;
  VoxelMap map = MakeRoom();
  std::mt19937_64 rng(7);
  const std::vector<Pose> poses = RandomPoses(11);
  MapScene scene(device, map, Chunked(4));
  std::size_t kept_somewhere = 0;
  for (int step = 0; step < 12; ++step) {
    IntegrationReport changes = Observe(&map, &rng);
    if (step % 4 == 3) AppendChanges(Observe(&map, &rng), &changes);  // two observations, one update
    if (step == 6) {  // a forced state (a prior), with voxels leaving the map: the octree is rebuilt
      const std::vector<Eigen::Vector3d> cleared = {{0.025, 1.0, 0.5}, {1.5, 1.2, 0.025}, {2.9, 2.4, 1.4}};
      AppendChanges(map.SetVoxelStates(cleared, VoxelState::kUnobserved), &changes);
    }
    const SceneUpdateReport report = scene.Update(map, changes);
    EXPECT_FALSE(report.full);
    EXPECT_GT(report.chunks_rebuilt, 0u);
    kept_somewhere += report.chunks_rebuilt < report.chunks;
    const MapScene fresh(device, map, Chunked(4));
    const MapScene single(device, map, Chunked(0));
    EXPECT_EQ(scene.num_boxes(), fresh.num_boxes());
    EXPECT_EQ(scene.num_boxes(), single.num_boxes());
    EXPECT_EQ(scene.num_chunks(), fresh.num_chunks());
    const std::vector<RayResult> rays = CastAll(scene, poses);
    ExpectSameRays(rays, CastAll(fresh, poses), "step " + std::to_string(step) + " vs a fresh chunked scene");
    ExpectSameRays(rays, CastAll(single, poses), "step " + std::to_string(step) + " vs the one-scene layout");
  }
  EXPECT_GT(kept_somewhere, 6u);  // local observations leave most chunks alone
}

// One ray through the scene: the box it first hits (kind, key) and where, or kind kNone.
struct FirstHit {
  HitKind kind = HitKind::kNone;
  std::uint64_t key = 0;
  float t = 0;
  bool operator==(const FirstHit&) const = default;
};
FirstHit Cast(const MapScene& scene, const Eigen::Vector3f& origin, const Eigen::Vector3f& direction) {
  MapIntersectContext context;
  InitMapIntersectContext(&context, scene, /*prefetch_hit=*/false);
  const RTCRayHit rh = CastMapRay(scene, &context, origin, direction, 0.0f, 10.0f);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return {};
  const MapScene::HitBox hit = scene.Resolve(rh.hit);
  return {HitKind(hit.box->kind), hit.box->key, rh.ray.tfar};
}

// The runs' shortcut (test the boxes around the entry point only) against the one-scene layout,
// where every box is its own primitive, on the rays where it could go wrong: along a run's axis,
// grazing a wall's face, from inside a wall, from origins on voxel faces, edges and corners, and
// through the edges shared by neighbouring boxes of a run.
TEST(MapSceneTest, RunsGiveTheBoxesFirstHitsOnAdversarialRays) {
  const EmbreeDevice device;
  VoxelMap map = MakeRoom();
  std::mt19937_64 rng(5);
  for (int i = 0; i < 4; ++i) Observe(&map, &rng);  // ragged surfaces and frontier, not only walls
  const MapScene boxes(device, map, Chunked(0));
  const MapScene runs(device, map, Chunked(16));
  ASSERT_LT(runs.num_runs() * 4, runs.num_boxes());  // the walls did merge into runs
  EXPECT_EQ(boxes.num_runs(), boxes.num_boxes());
  const float h = float(kResolution);
  std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> rays;
  const std::vector<Eigen::Vector3f> axes = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::uniform_int_distribution<int> cell(0, 59);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int n = 0; n < 3000; ++n) {
    // An origin on the voxel lattice: a centre, a face, an edge or a corner, in any mix per axis.
    Eigen::Vector3f origin;
    for (int a = 0; a < 3; ++a) {
      const int limit = a == 0 ? 60 : a == 1 ? 50 : 30;
      const int i = cell(rng) % limit;
      origin(a) = (rng() % 2 ? float(i) + 0.5f : float(i)) * h;
    }
    Eigen::Vector3f direction;
    switch (n % 4) {
      case 0: direction = axes[rng() % 6]; break;  // along a run, or across walls
      case 1: direction = (axes[rng() % 6] + 1e-3f * Eigen::Vector3f(u(rng), u(rng), u(rng))).normalized(); break;
      case 2: direction = (axes[rng() % 6] + axes[rng() % 6] + axes[rng() % 6]); break;  // through edges and corners
      default: direction = Eigen::Vector3f(u(rng), u(rng), u(rng)); break;
    }
    if (direction.norm() < 1e-3f) continue;
    rays.emplace_back(origin, direction.normalized());
  }
  std::size_t different = 0, hits = 0, inside_walls = 0;
  for (const auto& [origin, direction] : rays) {
    const FirstHit a = Cast(runs, origin, direction), b = Cast(boxes, origin, direction);
    if (!(a == b) && ++different <= 5)
      ADD_FAILURE() << "origin " << origin.transpose() << " direction " << direction.transpose() << ": runs hit kind "
                    << int(a.kind) << " key " << a.key << " at " << a.t << ", boxes kind " << int(b.kind) << " key " << b.key
                    << " at " << b.t;
    hits += b.kind != HitKind::kNone;
    inside_walls += b.kind != HitKind::kNone && b.t == 0.0f;
  }
  EXPECT_EQ(different, 0u) << different << " of " << rays.size() << " rays differ";
  EXPECT_GT(hits, rays.size() * 9 / 10);
  EXPECT_GT(inside_walls, 50u);  // origins in or on a wall, hit at tnear
}

TEST(MapSceneTest, TheLayoutDoesNotChangeAnyFirstHit) {
  const EmbreeDevice device;
  VoxelMap map = MakeRoom();
  std::mt19937_64 rng(3);
  for (int i = 0; i < 5; ++i) Observe(&map, &rng);
  const std::vector<Pose> poses = RandomPoses(5);
  const std::vector<RayResult> single = CastAll(MapScene(device, map, Chunked(0)), poses);
  std::size_t hits = 0;
  for (const RayResult& r : single) hits += r.kind != HitKind::kNone;
  EXPECT_GT(hits, single.size() / 2);
  for (int voxels : {2, 8, 16, 64, 1024})
    ExpectSameRays(CastAll(MapScene(device, map, Chunked(voxels)), poses), single, std::to_string(voxels) + "-voxel chunks");
}

// The longest run a chunk can hold (1024 boxes, chunk_voxels = 1024, the Run record's bitfields
// at their limits): a row of 1024 voxels along x in one chunk is one run, and rays down onto it
// anywhere, and along it from both ends, hit the boxes the one-scene layout hits.
TEST(MapSceneTest, ARunAsLongAsTheLargestChunkGivesTheBoxesFirstHits) {
  const EmbreeDevice device;
  VoxelMap map;
  std::vector<Eigen::Vector3d> row;
  for (int i = 0; i < 1024; ++i) row.push_back(kResolution * Eigen::Vector3d(i + 0.5, 0.5, 0.5));  // keys 32768 + i: one chunk
  map.SetVoxelStates(row, VoxelState::kOccupied);
  const MapScene boxes(device, map, Chunked(0));
  const MapScene runs(device, map, Chunked(1024));
  ASSERT_EQ(runs.num_boxes(), 1024u);
  ASSERT_EQ(runs.num_runs(), 1u);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> along(-0.1f, 1024 * float(kResolution) + 0.1f), tilt(-0.2f, 0.2f);
  std::size_t different = 0, hits = 0;
  auto check = [&](const Eigen::Vector3f& origin, const Eigen::Vector3f& direction) {
    const FirstHit a = Cast(runs, origin, direction.normalized()), b = Cast(boxes, origin, direction.normalized());
    different += !(a == b);
    hits += b.kind != HitKind::kNone;
  };
  for (int n = 0; n < 2000; ++n) check({along(rng), 0.025f + 0.01f * tilt(rng), 1.0f}, {tilt(rng), 0.0f, -1.0f});
  for (int i : {0, 1, 511, 1022, 1023}) check({(float(i) + 0.5f) * float(kResolution), 0.025f, 0.5f}, {0, 0, -1});
  check({-1.0f, 0.025f, 0.025f}, {1, 0, 0});
  check({60.0f, 0.025f, 0.025f}, {-1, 0, 0});
  EXPECT_EQ(different, 0u) << different << " rays differ";
  EXPECT_GT(hits, 1500u);
}

TEST(MapSceneTest, AnUpdateRebuildsOnlyTheChunksItsChangesTouch) {
  const EmbreeDevice device;
  VoxelMap map = MakeRoom();
  MapScene scene(device, map, Chunked(8));
  const std::size_t chunks = scene.num_chunks();
  EXPECT_EQ(scene.Update(map, IntegrationReport{}).chunks_rebuilt, 0u);
  // One point into a wall voxel, no origin (nothing carved): its points change, no state does,
  // so exactly its chunk is filled anew.
  const std::vector<Eigen::Vector3d> point = {{0.025, 1.02, 0.51}};
  const std::vector<Eigen::Matrix3d> covariance = {1e-4 * Eigen::Matrix3d::Identity()};
  const IntegrationReport points_only = map.Integrate(point, covariance, {});
  ASSERT_TRUE(points_only.state_changes.empty());
  ASSERT_EQ(points_only.points_changed.size(), 1u);
  const SceneUpdateReport report = scene.Update(map, points_only);
  EXPECT_FALSE(report.full);
  EXPECT_EQ(report.chunks_rebuilt, 1u);
  EXPECT_EQ(report.chunks, chunks);
  const std::vector<Pose> poses = RandomPoses(4);
  ExpectSameRays(CastAll(scene, poses), CastAll(MapScene(device, map, Chunked(8)), poses), "after the points-only update");
  // The one-scene layout rebuilds whole.
  MapScene single(device, map, Chunked(0));
  EXPECT_TRUE(single.Update(map, points_only).full);
}

TEST(MapSceneTest, ImpossibleChunkSizesAreRejected) {
  for (int voxels : {-1, 1, 3, 12, 2048}) EXPECT_THROW(Chunked(voxels).Check(), std::invalid_argument) << voxels;
  for (int voxels : {0, 2, 16, 1024}) EXPECT_NO_THROW(Chunked(voxels).Check()) << voxels;
  const EmbreeDevice device;
  EXPECT_THROW(MapScene(device, VoxelMap{}, Chunked(5)), std::invalid_argument);
}

// Embree's allocations fail while this monitor is installed: a real out-of-memory during a build.
bool RefuseAllocations(void*, ssize_t bytes, bool) { return bytes <= 0; }

TEST(MapSceneTest, AFailingUpdateLeavesTheOldSceneAnsweringAsBefore) {
  const EmbreeDevice device;
  VoxelMap map = MakeRoom();
  std::mt19937_64 rng(9);
  MapScene scene(device, map, Chunked(4));
  const std::vector<Pose> poses = RandomPoses(2);
  const std::vector<RayResult> before = CastAll(scene, poses);
  const std::size_t boxes = scene.num_boxes(), chunks = scene.num_chunks();
  IntegrationReport changes = Observe(&map, &rng);
  AppendChanges(Observe(&map, &rng), &changes);
  rtcSetDeviceMemoryMonitorFunction(device.get(), RefuseAllocations, nullptr);
  EXPECT_THROW(scene.Update(map, changes), std::runtime_error);
  rtcSetDeviceMemoryMonitorFunction(device.get(), nullptr, nullptr);
  EXPECT_EQ(scene.num_boxes(), boxes);
  EXPECT_EQ(scene.num_chunks(), chunks);
  ExpectSameRays(CastAll(scene, poses), before, "after the failed update");
  // A failing rebuild for a map of another resolution keeps the old resolution too.
  VoxelMapOptions coarse;
  coarse.resolution = 0.1;
  VoxelMap other(coarse);
  other.SetVoxelStates(std::vector<Eigen::Vector3d>{{0.5, 0.5, 0.5}, {1.5, 0.5, 0.5}}, VoxelState::kOccupied);
  rtcSetDeviceMemoryMonitorFunction(device.get(), RefuseAllocations, nullptr);
  EXPECT_THROW(scene.Rebuild(other), std::runtime_error);
  rtcSetDeviceMemoryMonitorFunction(device.get(), nullptr, nullptr);
  EXPECT_EQ(scene.resolution(), kResolution);
  ExpectSameRays(CastAll(scene, poses), before, "after the failed rebuild");
  // The same changes applied again once the device can allocate.
  scene.Update(map, changes);
  ExpectSameRays(CastAll(scene, poses), CastAll(MapScene(device, map, Chunked(4)), poses), "after the retry");
}

}  // namespace
}  // namespace scenic
