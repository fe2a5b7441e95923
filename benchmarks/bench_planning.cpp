// Benchmarks of the planning stage on the benchmark room of bench_raycast (bench_room.h):
// 10 x 8 x 3 m, 20 boxes, 144 k occupied voxels with 8 points each; 768 rays per view, 8 m range,
// NBV cost on 2 threads.
#include <memory>
#include <random>

#include <benchmark/benchmark.h>

#include "benchmarks/bench_room.h"
#include "geometry/navigability.h"
#include "planning/ompl_planners.h"
#include "planning/scenic_planner.h"
#include "planning/smc_goal.h"

namespace scenic {
namespace {

struct Fixture {
  BenchRoom room = MakeBenchRoom();
  IntegrationReport observation;  // a typical observation: 20 k points on one wall
  EmbreeDevice device;
  std::unique_ptr<MapScene> scene;
  std::unique_ptr<NbvCostEvaluator> evaluator;
  Eigen::Vector3d agent;
  Fixture() {
    const Eigen::Vector3d origins[2] = {{6.0, 4.0, 1.5}, {6.0, 3.7, 1.5}};
    observation = IntegrateWallObservation(&room.map, 20000, 0.005, 2.0, 6.0, 0.3, 2.5, origins);
    scene = std::make_unique<MapScene>(device, room.map);
    PinholeCamera camera;
    camera.far = 8.0;
    NbvCostOptions options;
    options.threads = 2;
    evaluator = std::make_unique<NbvCostEvaluator>(*scene, camera, options);
    agent = {5.0, 4.0, 1.5};
  }
};

Fixture& Get() {
  static Fixture fixture;
  return fixture;
}

// mode 0 (steady): the map did not change: resampling, scoring of the ~95 % new particles, goal.
// mode 1 (full): the map changed, every particle re-scored (and reachable space recomputed),
//                then as mode 0: the "full re-scoring" iteration.
// mode 2 (incremental): the map changed by the typical observation: only particles whose
//                frustum touches a changed voxel are re-scored.
void BM_SmcIteration(benchmark::State& state) {
  Fixture& f = Get();
  SmcOptions options;
  options.particles = int(state.range(0));
  const int mode = int(state.range(1));
  SmcGoalEstimator smc(options);
  smc.Iterate(f.room.map, *f.evaluator, f.agent, true);
  SmcIterationReport report;
  for (auto _ : state) {
    report = smc.Iterate(f.room.map, *f.evaluator, f.agent, mode != 0, mode == 2 ? &f.observation : nullptr);
  }
  state.counters["rays_cast"] = double(report.rays_cast);
  state.counters["rays_saved"] = double(report.rays_saved);
  state.counters["rescored"] = double(report.rescored_particles);
  state.counters["spread_m"] = report.spread;
  state.counters["near_goal"] = report.fraction_near_goal;
  state.counters["goal_cost"] = smc.goal()->cost;
}
BENCHMARK(BM_SmcIteration)
    ->ArgNames({"particles", "mode"})
    ->ArgsProduct({{1000, 2000, 5000}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The full re-scoring on its own, the same work in every repetition: each starts from a copy of
// one estimator after its first iteration (copied outside the timing), so runs of different
// binaries compare iteration for iteration.
void BM_SmcFullRescoring(benchmark::State& state) {
  Fixture& f = Get();
  SmcOptions options;
  options.particles = int(state.range(0));
  SmcGoalEstimator first(options);
  first.Iterate(f.room.map, *f.evaluator, f.agent, true);
  SmcIterationReport report;
  for (auto _ : state) {
    state.PauseTiming();
    SmcGoalEstimator smc = first;
    state.ResumeTiming();
    report = smc.Iterate(f.room.map, *f.evaluator, f.agent, true);
    state.PauseTiming();
    benchmark::DoNotOptimize(smc.goal());
    state.ResumeTiming();
  }
  state.counters["rays_cast"] = double(report.rays_cast);
  state.counters["reachable_voxels"] = double(report.reachable_voxels);
}
BENCHMARK(BM_SmcFullRescoring)->Arg(2000)->ArgName("particles")->Unit(benchmark::kMillisecond)->UseRealTime();

// The reachable-space part of an iteration after a map change, on its own.
void BM_SmcReachability(benchmark::State& state) {
  Fixture& f = Get();
  const Navigability navigability(f.room.map, NavigabilityOptions{});
  std::size_t voxels = 0;
  for (auto _ : state) {
    voxels = navigability.ReachableFrom(f.agent).voxels.size();
    benchmark::DoNotOptimize(voxels);
  }
  state.counters["reachable_voxels"] = double(voxels);
}
BENCHMARK(BM_SmcReachability)->Unit(benchmark::kMillisecond)->UseRealTime();

// What a second agent pays for its reachable space on the same map version when the first one's
// free grid (the distance transform) is shared (Mission's SharedFreeGrid): the search alone.
void BM_SmcReachability_SharedGrid(benchmark::State& state) {
  Fixture& f = Get();
  const Navigability navigability(f.room.map, NavigabilityOptions{});
  const Navigability::FreeGrid grid = navigability.ComputeFreeGrid();
  std::size_t voxels = 0;
  for (auto _ : state) {
    voxels = navigability.ReachableFrom(grid, f.agent).voxels.size();
    benchmark::DoNotOptimize(voxels);
  }
  state.counters["reachable_voxels"] = double(voxels);
}
BENCHMARK(BM_SmcReachability_SharedGrid)->Unit(benchmark::kMillisecond)->UseRealTime();

// A planning problem with the goal 5 m away in the benchmark room and the SMC set of 2000
// particles as the scenic planner's sampler.
struct PlanProblem {
  SmcGoalEstimator smc{[] {
    SmcOptions options;
    options.particles = 2000;
    return options;
  }()};
  PlanRequest request;
  PlanProblem() {
    Fixture& f = Get();
    smc.Iterate(f.room.map, *f.evaluator, f.agent, true);
    const Navigability navigability(f.room.map, NavigabilityOptions{});
    std::vector<Pose> candidates = RandomFreePoses(f.room.map, 400, 9);
    request.start = Pose::FromPositionYawPitch(f.agent, 0.0);
    for (const Pose& p : candidates) {
      if (std::abs((p.position - f.agent).norm() - 5.0) < 0.3) {
        request.goal = p;
        break;
      }
    }
    request.goal_tolerance = 0.3;
    request.max_iterations = 20000;
    request.time_budget = 2.0;
  }
};

PlanProblem& Problem() {
  static PlanProblem problem;
  return problem;
}

void RunPlanner(benchmark::State& state, Planner* planner, const PlanRequest& request) {
  PlanResult result;
  int solved = 0, runs = 0;
  for (auto _ : state) {
    result = planner->Solve(request);
    solved += result.Solved();
    ++runs;
  }
  state.counters["solved_fraction"] = double(solved) / runs;
  state.counters["iterations"] = result.iterations;
  state.counters["length_m"] = result.length;
  state.counters["straight_m"] = (request.goal.position - request.start.position).norm();
}

void BM_ScenicPlan(benchmark::State& state) {
  PlanProblem& problem = Problem();
  ScenicPlanner planner(Get().room.map, [&](std::mt19937_64* rng) { return problem.smc.SampleForPlanner(rng); },
                        ScenicPlannerOptions{});
  RunPlanner(state, &planner, problem.request);
}
BENCHMARK(BM_ScenicPlan)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_OmplRrtStarFirstSolution(benchmark::State& state) {
  OmplPlanner planner(Get().room.map, OmplPlannerOptions{});
  RunPlanner(state, &planner, Problem().request);
}
BENCHMARK(BM_OmplRrtStarFirstSolution)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace scenic

BENCHMARK_MAIN();
