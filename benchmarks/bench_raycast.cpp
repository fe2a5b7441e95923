// Benchmarks of the ray-casting core on the benchmark room: a 10 x 8 x 3 m box room (floor,
// walls, ceiling) with 20 random boxes (seed 42), voxelised at 0.05 m, surfaces only (~136 k
// occupied voxels), 8 points with random covariances per voxel; poses with random yaw in free
// space (0.2 m clearance), pitch 0; 60 degree FOV, 32 x 24 = 768 rays per pose, 8 m range.
// items_per_second = rays per second. Ratios of the same run go to stderr (ratio_summary.h).
#include <algorithm>
#include <functional>
#include <map>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "benchmarks/bench_room.h"
#include "benchmarks/ratio_summary.h"
#include "geometry/navigability.h"
#include "raycast/nbv_cost.h"
#include "raycast/ray_march.h"
#include "raycast/renderer.h"

namespace scenic {
namespace {

struct Fixture {
  BenchRoom room = MakeBenchRoom();
  EmbreeDevice device;
  std::unique_ptr<MapScene> scene;
  std::vector<Pose> poses;
  PinholeCamera camera;
  Fixture() {
    scene = std::make_unique<MapScene>(device, room.map);
    camera.far = 8.0;
    poses = RandomFreePoses(room.map, 5000, 42);
  }
};

Fixture& Get() {
  static Fixture fixture;
  return fixture;
}

NbvCostOptions Options(int threads) {
  NbvCostOptions options;
  options.threads = threads;
  return options;
}

// The timed loop of every full-cost benchmark: Evaluate(poses), items = rays. Returns the last
// costs (for checksum counters).
std::vector<double> TimeFullCost(benchmark::State& state, const NbvCostEvaluator& evaluator, std::span<const Pose> poses) {
  std::vector<double> costs;
  for (auto _ : state) {
    costs = evaluator.Evaluate(poses);
    benchmark::DoNotOptimize(costs.data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(poses.size() * evaluator.rays_per_view()));
  return costs;
}

void BM_NbvCost_Embree(benchmark::State& state) {
  Fixture& f = Get();
  const std::span<const Pose> poses(f.poses.data(), std::size_t(state.range(0)));
  const NbvCostEvaluator evaluator(*f.scene, f.camera, Options(int(state.range(1))));
  const double checksum = TimeFullCost(state, evaluator, poses)[0];
  state.counters["first_cost"] = checksum;
  state.counters["occupied_voxels"] = double(f.room.map.NumOccupied());
}
BENCHMARK(BM_NbvCost_Embree)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{1000, 2000, 5000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_FirstHit_Embree(benchmark::State& state) {
  Fixture& f = Get();
  const std::span<const Pose> poses(f.poses.data(), std::size_t(state.range(0)));
  const NbvCostEvaluator evaluator(*f.scene, f.camera, Options(int(state.range(1))));
  std::uint64_t hits = 0;
  for (auto _ : state) {
    hits = evaluator.CountHits(poses);
    benchmark::DoNotOptimize(hits);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(poses.size() * evaluator.rays_per_view()));
  state.counters["hit_fraction"] = double(hits) / double(poses.size() * evaluator.rays_per_view());
}
BENCHMARK(BM_FirstHit_Embree)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{5000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_NbvCost_OctoMap(benchmark::State& state) {
  Fixture& f = Get();
  const std::span<const Pose> poses(f.poses.data(), std::size_t(state.range(0)));
  const ReferenceNbvCost reference(f.room.map, f.camera, Options(int(state.range(1))));
  for (auto _ : state) {
    const std::vector<double> costs = reference.Evaluate(poses);
    benchmark::DoNotOptimize(costs.data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(poses.size() * 768));
}
BENCHMARK(BM_NbvCost_OctoMap)
    ->ArgNames({"particles", "threads"})
    ->ArgsProduct({{1000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

// The TBB grain (poses per task) at 2 threads: the measurement behind NbvCostOptions::grain.
void BM_NbvCost_Grain(benchmark::State& state) {
  Fixture& f = Get();
  const std::span<const Pose> poses(f.poses.data(), 2000);
  NbvCostOptions options = Options(2);
  options.grain = int(state.range(0));
  const NbvCostEvaluator evaluator(*f.scene, f.camera, options);
  TimeFullCost(state, evaluator, poses);
}
BENCHMARK(BM_NbvCost_Grain)->ArgName("grain")->Arg(1)->Arg(8)->Arg(64)->Arg(500)->Unit(benchmark::kMillisecond)->UseRealTime();

// The full cost (eq. 4) per scene layout: chunk edge in voxels, 0 for one scene of every box
// (the first round's layout, the baseline the chunked scene may lose at most 10 % to).
MapSceneOptions Layout(int chunk_voxels) {
  MapSceneOptions options;
  options.chunk_voxels = chunk_voxels;
  return options;
}

void BM_NbvCost_Layout(benchmark::State& state) {
  Fixture& f = Get();
  static std::map<int, std::unique_ptr<MapScene>> scenes;
  std::unique_ptr<MapScene>& scene = scenes[int(state.range(0))];
  if (!scene) scene = std::make_unique<MapScene>(f.device, f.room.map, Layout(int(state.range(0))));
  const std::span<const Pose> poses(f.poses.data(), 2000);
  const NbvCostEvaluator evaluator(*scene, f.camera, Options(int(state.range(1))));
  TimeFullCost(state, evaluator, poses);
  state.counters["chunks"] = double(scene->num_chunks());
}
BENCHMARK(BM_NbvCost_Layout)
    ->ArgNames({"chunk", "threads"})
    ->ArgsProduct({{0, 8, 16, 32}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Whether incremental updates keep the BVH as good as a fresh build: the full cost on a room map
// after 60 streamed observations (1,000 points on random 1 x 1 m patches of the x = 10 m wall,
// the scene updated after each), with the scene as the updates left it (updated:1) and rebuilt
// from scratch (updated:0). Chunked layout (the default).
void BM_NbvCost_AfterUpdates(benchmark::State& state) {
  Fixture& f = Get();
  static BenchRoom room = MakeBenchRoom();
  static std::unique_ptr<MapScene> updated, fresh;
  if (!updated) {
    updated = std::make_unique<MapScene>(f.device, room.map);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> y(0.5, 6.5), z(0.2, 1.8);
    const Eigen::Vector3d origin[1] = {{5.0, 4.0, 1.5}};
    for (int i = 0; i < 60; ++i) {
      const double y0 = y(rng), z0 = z(rng);
      updated->Update(room.map, IntegrateWallObservation(&room.map, 1000, 0.01, y0, y0 + 1, z0, z0 + 1, origin, 100 + i));
    }
    fresh = std::make_unique<MapScene>(f.device, room.map);
  }
  const MapScene& scene = state.range(0) ? *updated : *fresh;
  const std::span<const Pose> poses(f.poses.data(), 2000);
  const NbvCostEvaluator evaluator(scene, f.camera, Options(1));
  const double checksum = TimeFullCost(state, evaluator, poses)[7];
  state.counters["cost_7"] = checksum;
}
BENCHMARK(BM_NbvCost_AfterUpdates)->ArgName("updated")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Following the map after a 20 k-point observation of one wall (y 0.5-7.5 m, z 0.2-2.8 m of the
// x = 10 m wall, from the room's centre): Update with the observation's change report. A scene
// in use follows the map one observation at a time, so before every iteration (untimed) the
// scene is rebuilt for the map before an earlier observation (10 k points, y 0.5-4 m, z 0.2-1.5
// m of the same wall) and updated with that one; then the timed Update brings it to the map
// after both. Chunk 0 is the one-scene layout, which rebuilds whole (the first round's 87 ms).
// The integration is the map's cost, in bench_geometry.
void BM_SceneUpdate(benchmark::State& state) {
  static BenchRoom first = MakeBenchRoom(), second = MakeBenchRoom(), third = MakeBenchRoom();
  static const Eigen::Vector3d origin[1] = {{5.0, 4.0, 1.5}};
  static const IntegrationReport earlier = [] {
    IntegrateWallObservation(&third.map, 10000, 0.01, 0.5, 4.0, 0.2, 1.5, origin, 9);
    return IntegrateWallObservation(&second.map, 10000, 0.01, 0.5, 4.0, 0.2, 1.5, origin, 9);
  }();
  static const IntegrationReport observation = IntegrateWallObservation(&third.map, 20000, 0.01, 0.5, 7.5, 0.2, 2.8, origin);
  const EmbreeDevice device;
  MapScene scene(device, first.map, Layout(int(state.range(0))));
  SceneUpdateReport update;
  for (auto _ : state) {
    state.PauseTiming();
    scene.Rebuild(first.map);
    scene.Update(second.map, earlier);
    state.ResumeTiming();
    update = scene.Update(third.map, observation);
  }
  state.counters["boxes"] = double(scene.num_boxes());
  state.counters["primitives"] = double(scene.num_runs());
  state.counters["chunks"] = double(update.chunks);
  state.counters["chunks_rebuilt"] = double(update.chunks_rebuilt);
  state.counters["boxes_rebuilt"] = double(update.boxes_rebuilt);
}
BENCHMARK(BM_SceneUpdate)->ArgName("chunk")->Arg(0)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime();

// Rays that may cross unobserved space (exploration gains): every ray walks voxel by voxel until
// it meets a wall (the room's interior is empty here, so the counts are 0; the work per voxel
// does not depend on its state). Ours: the dense state grid and the voxel march, counting the
// unobserved voxels; the peer: OctoMap's castRay with ignoreUnknownCells = true (which only finds
// the first occupied voxel). The same 768 rays per pose, 8 m range, in parallel over poses.
void RunOverPoses(int threads, std::size_t poses, const std::function<void(std::size_t)>& one) {
  tbb::task_arena arena(threads);
  arena.execute([&] { tbb::parallel_for(std::size_t(0), poses, one); });
}

void BM_UnobservedMarch(benchmark::State& state) {
  Fixture& f = Get();
  static const DenseStateGrid grid(f.room.map);
  const std::vector<Eigen::Vector3d> rays = CameraRayGrid(f.camera, 32, 24);
  const std::size_t n = std::size_t(state.range(0));
  std::vector<std::uint32_t> counts(n);
  for (auto _ : state) {
    RunOverPoses(int(state.range(1)), n, [&](std::size_t i) {
      const Eigen::Matrix3d rotation = f.poses[i].rotation.toRotationMatrix();
      std::uint32_t unobserved = 0;
      for (const Eigen::Vector3d& g : rays) unobserved += MarchRay(grid, f.poses[i].position, rotation * g, 8.0).unobserved;
      counts[i] = unobserved;
    });
    benchmark::DoNotOptimize(counts.data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(n * rays.size()));
  state.counters["unobserved_per_ray"] = double(counts[0]) / double(rays.size());
}
BENCHMARK(BM_UnobservedMarch)
    ->ArgNames({"poses", "threads"})
    ->ArgsProduct({{1000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_CastRayIgnoreUnknown_OctoMap(benchmark::State& state) {
  Fixture& f = Get();
  const std::vector<Eigen::Vector3d> rays = CameraRayGrid(f.camera, 32, 24);
  const std::size_t n = std::size_t(state.range(0));
  const octomap::OcTree& tree = f.room.map.octree();
  std::vector<std::uint32_t> hits(n);
  for (auto _ : state) {
    RunOverPoses(int(state.range(1)), n, [&](std::size_t i) {
      const Eigen::Matrix3d rotation = f.poses[i].rotation.toRotationMatrix();
      const Eigen::Vector3d& o = f.poses[i].position;
      std::uint32_t count = 0;
      for (const Eigen::Vector3d& g : rays) {
        const Eigen::Vector3d d = (rotation * g).normalized();
        octomap::point3d end;
        count += tree.castRay(octomap::point3d(float(o.x()), float(o.y()), float(o.z())),
                              octomap::point3d(float(d.x()), float(d.y()), float(d.z())), end,
                              /*ignoreUnknownCells=*/true, 8.0);
      }
      hits[i] = count;
    });
    benchmark::DoNotOptimize(hits.data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(n * rays.size()));
}
BENCHMARK(BM_CastRayIgnoreUnknown_OctoMap)
    ->ArgNames({"poses", "threads"})
    ->ArgsProduct({{200}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_DenseStateGrid(benchmark::State& state) {
  Fixture& f = Get();
  for (auto _ : state) {
    const DenseStateGrid grid(f.room.map);
    benchmark::DoNotOptimize(&grid);
  }
}
BENCHMARK(BM_DenseStateGrid)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Render(benchmark::State& state) {
  static const EmbreeDevice device;
  static const MeshScene scene(device, BenchRoomMesh());
  const PinholeCamera camera;  // 640 x 480
  const Pose pose = Pose::FromPositionYawPitch({2.0, 2.0, 1.5}, 0.7, -0.1);
  std::size_t hit = 0;
  for (auto _ : state) {
    const RenderedImage image = Render(scene, pose, camera);
    hit = std::size_t(std::count_if(image.depth.begin(), image.depth.end(), [](float d) { return d > 0; }));
    benchmark::DoNotOptimize(hit);
  }
  state.counters["hit_pixels"] = double(hit);
}
BENCHMARK(BM_Render)->Name("BM_Render/640x480")->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace scenic

int main(int argc, char** argv) {
  using scenic::bench::Ratio;
  const std::string e2 = "BM_NbvCost_Embree/particles:1000/threads:2/real_time";
  return scenic::bench::RunWithRatios(
      argc, argv,
      {Ratio{"embree_vs_octomap_2_threads", e2, "BM_NbvCost_OctoMap/particles:1000/threads:2/iterations:2/real_time", "items_per_second", 12.0},
       Ratio{"embree_vs_octomap_1_thread", "BM_NbvCost_Embree/particles:1000/threads:1/real_time",
             "BM_NbvCost_OctoMap/particles:1000/threads:1/iterations:2/real_time"},
       Ratio{"embree_2_vs_1_thread_5000", "BM_NbvCost_Embree/particles:5000/threads:2/real_time",
             "BM_NbvCost_Embree/particles:5000/threads:1/real_time", "items_per_second", 1.8},
       Ratio{"embree_2_vs_1_thread_2000", "BM_NbvCost_Embree/particles:2000/threads:2/real_time",
             "BM_NbvCost_Embree/particles:2000/threads:1/real_time", "items_per_second", 1.8},
       Ratio{"full_cost_vs_first_hit_2_threads", "BM_NbvCost_Embree/particles:5000/threads:2/real_time",
             "BM_FirstHit_Embree/particles:5000/threads:2/real_time", "items_per_second", 0.8},
       Ratio{"full_cost_vs_first_hit_1_thread", "BM_NbvCost_Embree/particles:5000/threads:1/real_time",
             "BM_FirstHit_Embree/particles:5000/threads:1/real_time", "items_per_second", 0.8},
       Ratio{"chunked_vs_single_scene_cost_2_threads", "BM_NbvCost_Layout/chunk:16/threads:2/real_time",
             "BM_NbvCost_Layout/chunk:0/threads:2/real_time", "items_per_second", 0.9},
       Ratio{"chunked_vs_single_scene_cost_1_thread", "BM_NbvCost_Layout/chunk:16/threads:1/real_time",
             "BM_NbvCost_Layout/chunk:0/threads:1/real_time", "items_per_second", 0.9},
       Ratio{"cost_after_60_updates_vs_fresh_scene_1_thread", "BM_NbvCost_AfterUpdates/updated:1/real_time",
             "BM_NbvCost_AfterUpdates/updated:0/real_time", "items_per_second", 0.9},
       Ratio{"scene_update_full_over_incremental_time", "BM_SceneUpdate/chunk:0/real_time",
             "BM_SceneUpdate/chunk:16/real_time", "real_time"},
       Ratio{"unobserved_march_vs_octomap_castray_2_threads", "BM_UnobservedMarch/poses:1000/threads:2/real_time",
             "BM_CastRayIgnoreUnknown_OctoMap/poses:200/threads:2/real_time"},
       Ratio{"unobserved_march_vs_octomap_castray_1_thread", "BM_UnobservedMarch/poses:1000/threads:1/real_time",
             "BM_CastRayIgnoreUnknown_OctoMap/poses:200/threads:1/real_time"},
       Ratio{"unobserved_march_2_vs_1_thread", "BM_UnobservedMarch/poses:1000/threads:2/real_time",
             "BM_UnobservedMarch/poses:1000/threads:1/real_time"}});
}
