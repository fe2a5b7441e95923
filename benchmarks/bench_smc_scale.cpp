// How the SMC goal's iteration grows with the map and the particles, on maps the experiment wrote
// (<label>_map.scmap): for each map and each particle count, one full re-scoring iteration (the
// map changed everywhere: reachable space again and every particle scored; the costliest
// iteration) from a copy of an estimator after its first, so repetitions do the same work.
//
// usage: bench_smc_scale --maps A.scmap[,B.scmap...] [--particles 1000,2000] [benchmark flags]
// The agent stands at the navigable empty voxel nearest the centre of each map's known bounds.
// Counters: the map's voxels (occupied + empty + frontier), the reachable voxels, rays cast.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "geometry/navigability.h"
#include "mission/mission_options.h"
#include "planning/smc_goal.h"
#include "raycast/embree_device.h"
#include "raycast/map_scene.h"
#include "raycast/nbv_cost.h"

namespace scenic {
namespace {

struct LoadedMap {
  std::string name;
  VoxelMap map;
  std::unique_ptr<MapScene> scene;
  std::unique_ptr<NbvCostEvaluator> evaluator;
  Eigen::Vector3d agent = Eigen::Vector3d::Zero();
  std::size_t voxels = 0;
};

EmbreeDevice& Device() {
  static EmbreeDevice device;
  return device;
}

// The navigable empty voxel nearest the centre of the known bounds (the robot of the mission's
// default radius), nearest first among the empty voxels.
Eigen::Vector3d CentralFreePosition(const VoxelMap& map) {
  const std::optional<AlignedBox> bounds = map.KnownBounds();
  if (!bounds) throw std::runtime_error("the map knows no voxel");
  const Eigen::Vector3d centre = 0.5 * (bounds->min + bounds->max);
  std::vector<std::pair<double, Eigen::Vector3d>> empty;
  map.ForEachVoxel(VoxelState::kEmpty, [&](const VoxelKey& key) {
    const Eigen::Vector3d p = map.CentreOf(key);
    empty.emplace_back((p - centre).squaredNorm(), p);
  });
  std::sort(empty.begin(), empty.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const Navigability navigability(map, MissionOptions{}.Body());
  for (const auto& [d, p] : empty)
    if (navigability.IsPositionFree(p)) return p;
  throw std::runtime_error("the map has no navigable empty voxel");
}

std::vector<std::unique_ptr<LoadedMap>>& Maps() {
  static std::vector<std::unique_ptr<LoadedMap>> maps;
  return maps;
}

void BM_SmcFullRescoring(benchmark::State& state, const LoadedMap* m, int particles) {
  SmcOptions options = MissionOptions{}.Smc(0);
  options.particles = particles;
  SmcGoalEstimator first(options);
  first.Iterate(m->map, *m->evaluator, m->agent, true);
  SmcIterationReport report;
  for (auto _ : state) {
    state.PauseTiming();
    SmcGoalEstimator smc = first;
    state.ResumeTiming();
    report = smc.Iterate(m->map, *m->evaluator, m->agent, true);
    state.PauseTiming();
    benchmark::DoNotOptimize(smc.goal());
    state.ResumeTiming();
  }
  state.counters["map_voxels"] = double(m->voxels);
  state.counters["occupied_voxels"] = double(m->map.NumOccupied());
  state.counters["reachable_voxels"] = double(report.reachable_voxels);
  state.counters["rays_cast"] = double(report.rays_cast);
  state.counters["particles"] = particles;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}

}  // namespace
}  // namespace scenic

int main(int argc, char** argv) {
  using namespace scenic;
  std::vector<std::string> maps;
  std::vector<int> particles = {1000, 2000};
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--maps" || a == "--particles") && i + 1 < argc) {
      const std::vector<std::string> items = SplitList(argv[++i]);
      if (a == "--maps") maps = items;
      else {
        particles.clear();
        for (const std::string& p : items) particles.push_back(std::stoi(p));
      }
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (maps.empty()) {
    std::cerr << "usage: bench_smc_scale --maps A.scmap[,B.scmap...] [--particles 1000,2000] [benchmark flags]\n";
    return 2;
  }
  try {
    for (const std::string& path : maps) {
      auto m = std::make_unique<LoadedMap>();
      // The folder and the file (runs write <label>_map.scmap, the same name in every folder).
      const std::filesystem::path file(path);
      m->name = (file.parent_path().filename() / file.filename()).string();
      m->map.Load(path);
      m->voxels = m->map.NumOccupied() + m->map.NumEmpty() + m->map.NumFrontier();
      // The mission's defaults (the experiment's camera reaches 8 m): what a run's iteration costs.
      const MissionOptions mission;
      m->scene = std::make_unique<MapScene>(Device(), m->map, mission.Scene());
      PinholeCamera camera = mission.camera;
      camera.far = 8.0;
      m->evaluator = std::make_unique<NbvCostEvaluator>(*m->scene, camera, mission.Cost());
      m->agent = CentralFreePosition(m->map);
      std::cerr << m->name << ": " << m->voxels << " voxels, agent at " << m->agent.transpose() << "\n";
      Maps().push_back(std::move(m));
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_smc_scale: " << e.what() << "\n";
    return 1;
  }
  for (const auto& m : Maps())
    for (int n : particles)
      benchmark::RegisterBenchmark(("BM_SmcFullRescoring/" + m->name + "/particles:" + std::to_string(n)).c_str(),
                                   BM_SmcFullRescoring, m.get(), n)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  int count = int(rest.size());
  benchmark::Initialize(&count, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
