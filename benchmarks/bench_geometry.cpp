// Micro-benchmarks of the geometry stage. Run with --benchmark_format=json for a machine-readable
// record. Scenes are generated here, deterministically (fixed seeds).
#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "geometry/metrics.h"
#include "geometry/navigability.h"
#include "geometry/scenes.h"
#include "geometry/voxel_map.h"

namespace scenic {
namespace {

// The 10 x 8 x 3 m box room of the benchmarks, as inward-facing slabs.
TriangleMesh BoxRoom() {
  TriangleMesh room;
  const double lx = 10, ly = 8, lz = 3, t = 0.05;
  room.Append(MakeBox({-t, -t, -t}, {lx + t, ly + t, 0}));
  room.Append(MakeBox({-t, -t, lz}, {lx + t, ly + t, lz + t}));
  room.Append(MakeBox({-t, -t, 0}, {0, ly + t, lz}));
  room.Append(MakeBox({lx, -t, 0}, {lx + t, ly + t, lz}));
  room.Append(MakeBox({0, -t, 0}, {lx, 0, lz}));
  room.Append(MakeBox({0, ly, 0}, {lx, ly + t, lz}));
  return room;
}

struct Observation {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
};

// 100 k points on the room's walls with 1 cm noise, as if seen from (5, 4, 1.5).
Observation RoomObservation(std::uint64_t seed, std::size_t count = 100000) {
  const TriangleMesh room = BoxRoom();
  std::vector<Eigen::Vector3d> samples = SampleSurface(room, 1.2 * count / room.SurfaceArea(), seed);
  std::mt19937_64 rng(seed);
  std::shuffle(samples.begin(), samples.end(), rng);
  Observation obs;
  for (const auto& p : samples) {
    // Keep only points on the inner faces (inside the room volume, up to the slab surface).
    if (p.x() < 0 || p.x() > 10 || p.y() < 0 || p.y() > 8 || p.z() < 0 || p.z() > 3) continue;
    obs.points.push_back(p);
    obs.covariances.push_back(Eigen::Matrix3d::Identity() * 1e-4);
    if (obs.points.size() == count) break;
  }
  return obs;
}

void BM_Integrate(benchmark::State& state) {
  const bool populated = state.range(0) == 1;
  const Observation obs = RoomObservation(1);
  const Observation earlier = RoomObservation(2);
  const Eigen::Vector3d origin[1] = {{5, 4, 1.5}};
  for (auto _ : state) {
    state.PauseTiming();
    auto map = std::make_unique<VoxelMap>();
    if (populated) map->Integrate(earlier.points, earlier.covariances, origin);
    state.ResumeTiming();
    const IntegrationReport report = map->Integrate(obs.points, obs.covariances, origin);
    benchmark::DoNotOptimize(report.voxels_updated);
    state.PauseTiming();
    state.counters["voxels_updated"] = double(report.voxels_updated);
    state.counters["state_changes"] = double(report.state_changes.size());
    map.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(obs.points.size()));
}
BENCHMARK(BM_Integrate)->ArgName("populated")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// The peer: OctoMap's own insertPointCloud (same points, origin, resolution; discretize off),
// which carves and occupies but keeps no points, frontier or indices.
void BM_OctomapInsertPointCloud(benchmark::State& state) {
  const bool populated = state.range(0) == 1;
  const Observation obs = RoomObservation(1);
  const Observation earlier = RoomObservation(2);
  octomap::Pointcloud cloud, earlier_cloud;
  for (const auto& p : obs.points) cloud.push_back(float(p.x()), float(p.y()), float(p.z()));
  for (const auto& p : earlier.points) earlier_cloud.push_back(float(p.x()), float(p.y()), float(p.z()));
  const octomap::point3d origin(5, 4, 1.5);
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = std::make_unique<octomap::OcTree>(0.05);
    if (populated) tree->insertPointCloud(earlier_cloud, origin);
    state.ResumeTiming();
    tree->insertPointCloud(cloud, origin);
    benchmark::DoNotOptimize(tree->size());
    state.PauseTiming();
    tree.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(obs.points.size()));
}
BENCHMARK(BM_OctomapInsertPointCloud)->ArgName("populated")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// A map with about 1 M occupied voxels: random voxels filling half of a 10 x 8 x 1.3 m block.
const VoxelMap& MillionVoxelMap() {
  static const std::unique_ptr<VoxelMap> map = [] {
    auto m = std::make_unique<VoxelMap>();
    std::mt19937_64 rng(42);
    std::vector<Eigen::Vector3d> cells;
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 160; ++j)
        for (int k = 0; k < 63; ++k)
          if (rng() % 2 == 0) cells.emplace_back(0.05 * i + 0.025, 0.05 * j + 0.025, 0.05 * k + 0.025);
    m->SetVoxelStates(cells, VoxelState::kOccupied);
    return m;
  }();
  return *map;
}

void BM_ClosestOccupiedVoxel(benchmark::State& state) {
  const VoxelMap& map = MillionVoxelMap();
  std::mt19937_64 rng(7);
  // Queries in and around the block, some far from any voxel.
  std::uniform_real_distribution<double> ux(-1, 11), uy(-1, 9), uz(-1, 4);
  std::vector<Eigen::Vector3d> queries(4096);
  for (auto& q : queries) q = {ux(rng), uy(rng), uz(rng)};
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(map.occupied_index().FindNearest(queries[i++ & 4095]));
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["occupied_voxels"] = double(map.NumOccupied());
}
BENCHMARK(BM_ClosestOccupiedVoxel);

void BM_OccupiedWithinRadius(benchmark::State& state) {
  const VoxelMap& map = MillionVoxelMap();
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> ux(0, 10), uy(0, 8), uz(0, 3);
  std::vector<Eigen::Vector3d> queries(4096);
  for (auto& q : queries) q = {ux(rng), uy(rng), uz(rng)};
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(map.occupied_index().FindWithinRadius(queries[i++ & 4095], 0.2));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_OccupiedWithinRadius);

// The index's two update paths at 1 M voxels. BM_IndexIncrementalUpdate: steady state, each
// update adds `changes / 2` voxels and removes as many (those added two updates before);
// BM_IndexFullRebuild: what rebuilding the whole index costs.
std::vector<VoxelIndex::Entry> MillionIndexEntries() {
  std::mt19937_64 rng(9);
  std::vector<VoxelIndex::Entry> base;
  for (int i = 0; i < 1000000; ++i) {
    const VoxelKey key(std::uint16_t(rng() % 1000), std::uint16_t(rng() % 1000), std::uint16_t(i % 60000));
    base.push_back({Eigen::Vector3d(0.05 * key[0], 0.05 * key[1], 0.05 * key[2]), PackKey(key)});
  }
  std::sort(base.begin(), base.end(), [](const auto& a, const auto& b) { return a.key < b.key; });
  base.erase(std::unique(base.begin(), base.end(), [](const auto& a, const auto& b) { return a.key == b.key; }), base.end());
  return base;
}

void BM_IndexIncrementalUpdate(benchmark::State& state) {
  const auto half = std::size_t(state.range(0) / 2);
  VoxelIndex index;
  index.Update(MillionIndexEntries(), {});
  const std::size_t rebuilds_before = index.rebuild_count();
  std::deque<std::vector<VoxelIndex::Entry>> recent;
  std::uint32_t next = 0;
  auto batch = [&]() {
    std::vector<VoxelIndex::Entry> added;
    for (std::size_t i = 0; i < half; ++i, ++next) {
      const VoxelKey key(std::uint16_t(2000 + next % 1000), std::uint16_t((next / 1000) % 1000), std::uint16_t(next / 1000000));
      added.push_back({Eigen::Vector3d(0.05 * key[0], 0.05 * key[1], 0.05 * key[2]), PackKey(key)});
    }
    return added;
  };
  // Warm up: two batches in, so that every timed update both adds and removes.
  for (int i = 0; i < 2; ++i) {
    recent.push_back(batch());
    index.Update(recent.back(), {});
  }
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<VoxelIndex::Entry> added = batch();
    std::vector<std::uint64_t> removed;
    for (const auto& e : recent.front()) removed.push_back(e.key);
    recent.pop_front();
    state.ResumeTiming();
    index.Update(added, removed);
    state.PauseTiming();
    recent.push_back(std::move(added));
    state.ResumeTiming();
  }
  state.counters["indexed_voxels"] = double(index.size());
  state.counters["full_rebuilds"] = double(index.rebuild_count() - rebuilds_before);
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_IndexIncrementalUpdate)->ArgName("changes")->Arg(2000)->Arg(20000)->Unit(benchmark::kMillisecond);

void BM_IndexFullRebuild(benchmark::State& state) {
  const std::vector<VoxelIndex::Entry> entries = MillionIndexEntries();
  for (auto _ : state) {
    state.PauseTiming();
    auto index = std::make_unique<VoxelIndex>();
    state.ResumeTiming();
    index->Update(entries, {});
    state.PauseTiming();
    index.reset();
    state.ResumeTiming();
  }
  state.counters["indexed_voxels"] = double(entries.size());
}
BENCHMARK(BM_IndexFullRebuild)->Unit(benchmark::kMillisecond)->Iterations(2);

// Reachability for a 0.2 m robot in the 10 x 8 x 3 m room after one 100 k-point observation.
void BM_Reachability(benchmark::State& state) {
  static const std::unique_ptr<VoxelMap> map = [] {
    auto m = std::make_unique<VoxelMap>();
    const Observation obs = RoomObservation(3, 300000);
    const Eigen::Vector3d origin[1] = {{5, 4, 1.5}};
    m->Integrate(obs.points, obs.covariances, origin);
    return m;
  }();
  const Navigability navigability(*map, NavigabilityOptions{});
  std::size_t reachable = 0;
  for (auto _ : state) {
    reachable = navigability.ReachableFrom({5, 4, 1.5}).voxels.size();
    benchmark::DoNotOptimize(reachable);
  }
  state.counters["reachable_voxels"] = double(reachable);
  state.counters["empty_voxels"] = double(map->NumEmpty());
}
BENCHMARK(BM_Reachability)->Unit(benchmark::kMillisecond);

// A wavy height field of about 1 M triangles over 10 x 10 m.
TriangleMesh MillionTriangleSurface() {
  const int n = 708;  // (n - 1)^2 * 2 = 1.0 M triangles
  TriangleMesh mesh;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = 10.0 * i / (n - 1), y = 10.0 * j / (n - 1);
      mesh.vertices.emplace_back(float(x), float(y), float(0.3 * std::sin(x) * std::cos(1.3 * y)));
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto a = std::uint32_t(j * n + i);
      mesh.triangles.push_back({a, a + 1, a + std::uint32_t(n) + 1});
      mesh.triangles.push_back({a, a + std::uint32_t(n) + 1, a + std::uint32_t(n)});
    }
  return mesh;
}

struct MetricsFixture {
  TriangleMesh mesh = MillionTriangleSurface();
  std::vector<Eigen::Vector3d> reconstructed;
  std::vector<Eigen::Vector3d> truth;
  MetricsFixture() {
    truth = SampleSurface(mesh, 1e6 / mesh.SurfaceArea(), 1);
    reconstructed = SampleSurface(mesh, 1e6 / mesh.SurfaceArea(), 2);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0.0, 0.03);
    for (auto& p : reconstructed) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
};

void BM_MeshSurfaceBuild(benchmark::State& state) {
  static const MetricsFixture fixture;
  for (auto _ : state) {
    MeshSurface surface(fixture.mesh);
    benchmark::DoNotOptimize(&surface);
  }
  state.counters["triangles"] = double(fixture.mesh.triangles.size());
}
BENCHMARK(BM_MeshSurfaceBuild)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

void BM_Metrics(benchmark::State& state) {
  static const MetricsFixture fixture;
  static const MeshSurface surface(fixture.mesh);
  ReconstructionMetrics metrics;
  for (auto _ : state) {
    metrics = ComputeMetrics(fixture.reconstructed, surface, fixture.truth);
    // A const reference: benchmark 1.7.1's non-const DoNotOptimize ("+m,r") corrupts doubles
    // under GCC 12 (seen here: garbage coverage counters).
    const double coverage = metrics.coverage;
    benchmark::DoNotOptimize(coverage);
  }
  state.counters["points"] = double(fixture.reconstructed.size());
  state.counters["ground_truth_samples"] = double(fixture.truth.size());
  state.counters["triangles"] = double(fixture.mesh.triangles.size());
  state.counters["outlier_ratio"] = metrics.outlier_ratio;
  state.counters["coverage"] = metrics.coverage;
}
BENCHMARK(BM_Metrics)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

}  // namespace
}  // namespace scenic

BENCHMARK_MAIN();
