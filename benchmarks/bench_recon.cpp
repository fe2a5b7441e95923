// One 640 x 480 pair of the built-in room end to end: matching, triangulation with covariances,
// and integration of the points into a map. BM_ReconstructPair runs the default (automatic)
// matcher; BM_PairByMatcher each matcher on the same pair, including DIS without the photometric
// check (the DIS path as it was before issue 13). Targets: the rectified path under 200 ms end to
// end on 2 cores; DIS no slower than before (ratio on stderr, time of the old path over the new).
#include <algorithm>
#include <cmath>
#include <chrono>

#include "benchmarks/ratio_summary.h"

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/scenes.h"
#include "raycast/renderer.h"
#include "recon/opencv_image.h"
#include "recon/pair_reconstruction.h"
#include "recon/perspective_warp.h"
#include "recon/photometric.h"
#include "recon/rectified_stereo.h"
#include "recon/synthetic_sensor.h"

namespace scenic {
namespace {

struct RoomPair {
  GrayImage left, right;
  DepthImage left_depth, right_depth;
  Pose left_pose = Pose::FromPositionYawPitch({1.2, 1.0, 1.4}, 0.6, -0.15);
  Pose right_pose = Pose::FromPositionYawPitch({1.35, 0.8, 1.4}, 0.62, -0.15);  // 0.25 m baseline
  PinholeCamera camera;
  RoomPair() {
    const EmbreeDevice device;
    const MeshScene scene(device, MakeDefaultRoom());
    const RenderedImage l = Render(scene, left_pose, camera), r = Render(scene, right_pose, camera);
    left = {l.width, l.height, l.gray};
    right = {r.width, r.height, r.gray};
    left_depth = {l.width, l.height, l.depth};
    right_depth = {r.width, r.height, r.depth};
  }
};

const RoomPair& Pair() {
  static const RoomPair pair;
  return pair;
}

// A wide pair of the same room: the right camera 1 m to the left camera's right, turned to the
// point 2 m ahead of it (vergence 29 degrees), where fronto-parallel windows leave most of the
// point budget unused and the sweep tries more families.
const RoomPair& WidePair() {
  static const RoomPair pair = [] {
    RoomPair p;
    p.right_pose = Pose::FromPositionYawPitch({1.765, 0.175, 1.4}, 1.064, -0.15);
    const EmbreeDevice device;
    const MeshScene scene(device, MakeDefaultRoom());
    const RenderedImage r = Render(scene, p.right_pose, p.camera);
    p.right = {r.width, r.height, r.gray};
    p.right_depth = {r.width, r.height, r.depth};
    return p;
  }();
  return pair;
}

// populated:0 integrates into an empty map (the first pair of a run: every carved voxel is new);
// populated:1 into a map that already holds an earlier pair from nearby (the steady state).
void BM_ReconstructPair(benchmark::State& state) {
  const RoomPair& p = Pair();
  const bool populated = state.range(0) == 1;
  VoxelMap earlier;
  if (populated) {
    const ReconstructionResult first = SimulatePair(p.left_depth, p.right_depth, p.left_pose, p.right_pose, p.camera,
                                                    ReconstructionOptions{}, 3);
    IntegrateReconstruction(&earlier, first, p.left_pose, p.right_pose);
  }
  const std::string earlier_bytes = earlier.Serialize();
  ReconstructionReport report;
  double integrate_seconds = 0;
  for (auto _ : state) {
    state.PauseTiming();
    VoxelMap map = VoxelMap::Deserialize(earlier_bytes);
    state.ResumeTiming();
    const ReconstructionResult result = ReconstructPair(p.left, p.right, p.left_pose, p.right_pose, p.camera);
    const auto start = std::chrono::steady_clock::now();
    IntegrateReconstruction(&map, result, p.left_pose, p.right_pose);
    integrate_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    report = result.report;
    state.PauseTiming();
    map = VoxelMap();  // free outside the timed region
    state.ResumeTiming();
  }
  state.counters["points"] = double(report.kept);
  state.counters["matched"] = double(report.matched);
  state.counters["matching_ms"] = report.seconds_matching * 1000;
  state.counters["triangulation_ms"] = report.seconds_triangulation * 1000;
  state.counters["integration_ms"] = integrate_seconds * 1000;
}
BENCHMARK(BM_ReconstructPair)->ArgName("populated")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// matcher: 0 = DIS without the photometric check, 1 = DIS, 2 = rectified, 3 = both, 4 = rectified
// without the uniqueness check and the occlusion-boundary rule (the rectified path before them),
// 5 = DIS without the uniqueness check, 6 = the plane sweep, 7 = the plane sweep over the depths
// the map would know (the rendered left depth's range: the experiment's case after the first
// pairs), 8 = the plane sweep without its left-right check, 9 = the plane sweep without slanted
// windows. Integrated into a map holding an earlier pair (the steady state).
void BM_PairByMatcher(benchmark::State& state) {
  const RoomPair& p = Pair();
  ReconstructionOptions options;
  using Matcher = ReconstructionOptions::Matcher;
  const Matcher matchers[10] = {Matcher::kDis, Matcher::kDis,   Matcher::kSgbm,  Matcher::kBoth,  Matcher::kSgbm,
                                Matcher::kDis, Matcher::kSweep, Matcher::kSweep, Matcher::kSweep, Matcher::kSweep};
  const int variant = int(state.range(0));
  options.matcher = matchers[variant];
  if (variant == 0) options.min_zncc = -1;
  if (variant == 4 || variant == 5) options.require_unique_match = false;
  if (variant == 4) options.occlusion_edge_radius = 0;
  if (variant == 7) {
    options.known_min_depth = INFINITY;
    for (const float d : p.left_depth.depth) {
      if (!(d > 0)) continue;
      options.known_min_depth = std::min(options.known_min_depth, double(d));
      options.known_max_depth = std::max(options.known_max_depth, double(d));
    }
  }
  if (variant == 8) options.sweep.left_right_max_diff = 0;
  if (variant == 9) options.sweep.slant_radius = 0;
  VoxelMap earlier;
  IntegrateReconstruction(&earlier, SimulatePair(p.left_depth, p.right_depth, p.left_pose, p.right_pose, p.camera, options, 3),
                          p.left_pose, p.right_pose);
  const std::string earlier_bytes = earlier.Serialize();
  ReconstructionReport report;
  for (auto _ : state) {
    state.PauseTiming();
    VoxelMap map = VoxelMap::Deserialize(earlier_bytes);
    state.ResumeTiming();
    const ReconstructionResult result = ReconstructPair(p.left, p.right, p.left_pose, p.right_pose, p.camera, options);
    IntegrateReconstruction(&map, result, p.left_pose, p.right_pose);
    report = result.report;
    state.PauseTiming();
    map = VoxelMap();
    state.ResumeTiming();
  }
  state.counters["points"] = double(report.kept);
  state.counters["matching_ms"] = report.seconds_matching * 1000;
}
BENCHMARK(BM_PairByMatcher)->ArgName("matcher")->DenseRange(0, 9)->Unit(benchmark::kMillisecond)->UseRealTime();

// The plane sweep's families on the wide pair (the sweep alone, no map): 0 = the fronto-parallel
// family alone (as before multiple sweeping directions), 1 = and the horizontal planes below and
// above the cameras, 2 = and the families estimated from the pair (the default).
void BM_SweepFamilies(benchmark::State& state) {
  const RoomPair& p = WidePair();
  ReconstructionOptions options;
  options.matcher = ReconstructionOptions::Matcher::kSweep;
  if (state.range(0) == 0) options.sweep.world_normals = {};
  if (state.range(0) <= 1) options.sweep.estimated_families = 0;
  ReconstructionReport report;
  for (auto _ : state) report = ReconstructPair(p.left, p.right, p.left_pose, p.right_pose, p.camera, options).report;
  state.counters["points"] = double(report.kept);
  state.counters["families"] = double(report.sweep_families);
  state.counters["planes"] = double(report.sweep_planes);
  // The sweep's matching time per plane it swept (every family's planes together).
  state.counters["matching_ms_per_plane"] = report.sweep_planes > 0 ? 1000 * report.seconds_matching / report.sweep_planes : 0;
}
BENCHMARK(BM_SweepFamilies)->ArgName("families")->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The peer of the rectified path's matcher: OpenCV's StereoSGBM alone (3-way, the same block,
// penalties, uniqueness and speckle settings) on the same pair, rectified, over the disparities
// the rectified path searched there: the floor of semi-global matching on this machine's cores.
// variant 0 = SGBM alone; 1 = the rectified path's disparity step (ComputeRectifiedDisparity:
// rectification, SGBM on its canvas, the saturation rule); the rectified path end to end (its
// checks, triangulation, integration) is BM_PairByMatcher/matcher:2.
void BM_SgbmPeer(benchmark::State& state) {
  const RoomPair& p = Pair();
  ReconstructionOptions options;
  options.matcher = ReconstructionOptions::Matcher::kSgbm;
  const ReconstructionReport searched = ReconstructPair(p.left, p.right, p.left_pose, p.right_pose, p.camera, options).report;
  std::string why;
  const std::optional<StereoRectification> rectification = RectifyPair(p.left_pose, p.right_pose, p.camera, &why);
  if (!rectification) {
    state.SkipWithError(("the benchmark pair cannot be rectified: " + why).c_str());
    return;
  }
  const SgbmOptions& sgbm = options.sgbm;
  const int min_disparity = int(std::floor(searched.min_disparity));
  const int span = std::max(16, 16 * int(std::ceil((searched.max_disparity - min_disparity + 1) / 16.0)));
  const int block = sgbm.block_size;
  for (auto _ : state) {
    if (state.range(0) == 0) {
      const auto [ra, rb] = RectifyImages(p.left, p.right, *rectification, p.camera);
      cv::Ptr<cv::StereoSGBM> matcher = cv::StereoSGBM::create(min_disparity, span, block, 8 * block * block, 32 * block * block,
                                                               sgbm.left_right_max_diff, 0, sgbm.uniqueness_ratio,
                                                               sgbm.speckle_window, sgbm.speckle_range,
                                                               cv::StereoSGBM::MODE_SGBM_3WAY);
      cv::Mat disparity;
      matcher->compute(opencv::AsMat(ra), opencv::AsMat(rb), disparity);
      benchmark::DoNotOptimize(disparity.data);
    } else {
      // The camera's whole depth range, as the rectified path searches it without the map's depths.
      benchmark::DoNotOptimize(ComputeRectifiedDisparity(p.left, p.right, *rectification, p.camera, p.camera.near,
                                                         p.camera.far, sgbm));
    }
  }
  state.counters["disparities"] = span;
}
BENCHMARK(BM_SgbmPeer)->ArgName("variant")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// The uniqueness check alone (UniqueAlongRow, one thread) on the rectified path's matches of the
// benchmark pair at the pipeline's sampling grid: the cost of one check (the budget runs it on
// each of the ~20 k points it picks).
struct CheckInputs {
  GrayImage left, right;
  double min_disparity = 0, max_disparity = 0;
  std::vector<std::pair<Eigen::Vector2d, double>> matches;  // rectified left pixel, disparity
};

const CheckInputs& Inputs() {
  static const CheckInputs inputs = [] {
    const RoomPair& p = Pair();
    std::string why;
    const auto rectification = RectifyPair(p.left_pose, p.right_pose, p.camera, &why);
    if (!rectification) throw std::runtime_error("benchmark pair cannot be rectified: " + why);
    const ReconstructionOptions options;
    const DisparityImage d = ComputeRectifiedDisparity(p.left, p.right, *rectification, p.camera, p.camera.near,
                                                       p.camera.far, options.sgbm);
    CheckInputs in{d.rectified_left, d.rectified_right, d.min_disparity, d.max_disparity, {}};
    const int stride = SamplingStride(p.camera, options.point_budget);
    for (int v = stride / 2; v < d.height; v += stride)
      for (int u = stride / 2; u < d.width; u += stride)
        if (const float disparity = d.disparity[std::size_t(v) * std::size_t(d.width) + std::size_t(u)]; std::isfinite(disparity))
          in.matches.push_back({Eigen::Vector2d(u, v), double(disparity)});
    return in;
  }();
  return inputs;
}

void BM_UniqueAlongRow(benchmark::State& state) {
  const CheckInputs& in = Inputs();
  const ReconstructionOptions options;
  std::size_t unique = 0;
  for (auto _ : state) {
    unique = 0;
    for (const auto& [p, disparity] : in.matches) {
      unique += UniqueAlongRow(in.left, in.right, p, disparity, in.min_disparity, in.max_disparity, options.zncc_radius,
                               options.min_zncc);
    }
  }
  state.counters["checks"] = double(in.matches.size());
  state.counters["unique"] = double(unique);
}
BENCHMARK(BM_UniqueAlongRow)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimulatePair(benchmark::State& state) {
  const RoomPair& p = Pair();
  std::size_t points = 0;
  for (auto _ : state) {
    const ReconstructionResult result =
        SimulatePair(p.left_depth, p.right_depth, p.left_pose, p.right_pose, p.camera, ReconstructionOptions{}, 1);
    points = result.points.size();
    benchmark::DoNotOptimize(result.points.data());
  }
  state.counters["points"] = double(points);
}
BENCHMARK(BM_SimulatePair)->Unit(benchmark::kMillisecond)->UseRealTime();

// The sweep's work for one tile (203 x 203 pixels: 48 x 48 windows of 15 x 15 at stride 4) and
// one plane, on the benchmark pair's images under a homography of the wide pair's kind (a shift,
// a slight rotation, perspective): impl 0 = as the sweep did it before (OpenCV's warpPerspective
// of the float image, multiply, two integral images), impl 1 = WarpedWindowSums (the same bits).
void BM_SweepPlaneTile(benchmark::State& state) {
  const RoomPair& p = Pair();
  const cv::Mat left8 = opencv::AsMat(p.left), right8 = opencv::AsMat(p.right);
  cv::Mat left, right;
  left8.convertTo(left, CV_32F);
  right8.convertTo(right, CV_32F);
  const double h[9] = {0.98, 0.02, 30, -0.01, 1.01, 5, 1e-5, 2e-5, 1};
  const WindowGrid grid{cv::Rect(200, 120, 203, 203), 207, 127, 4, 48, 48, 7};
  std::vector<WindowPairSums3> sums(48 * 48);
  cv::Mat warped, product, sum, sq, cross;
  for (auto _ : state) {
    if (state.range(0) == 0) {
      cv::warpPerspective(right, warped, cv::Mat(3, 3, CV_64F, const_cast<double*>(h)), grid.rect.size(),
                          cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
      cv::multiply(left(grid.rect), warped, product);
      cv::integral(warped, sum, sq, CV_64F, CV_64F);
      cv::integral(product, cross, CV_64F);
      benchmark::DoNotOptimize(cross.ptr<double>(100)[100]);
    } else {
      WarpedWindowSums(left8, PerspectiveWarp(right8, h, grid.rect.size()), grid, sums.data());
      benchmark::DoNotOptimize(sums[100].ab);
    }
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * grid.rect.area());
}
BENCHMARK(BM_SweepPlaneTile)->ArgName("impl")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace scenic

int main(int argc, char** argv) {
  using scenic::bench::Ratio;
  return scenic::bench::RunWithRatios(
      argc, argv,
      {Ratio{"dis_before_over_dis_now_time", "BM_PairByMatcher/matcher:0/real_time", "BM_PairByMatcher/matcher:1/real_time",
             "real_time", 0.0},
       Ratio{"rectified_over_dis_time", "BM_PairByMatcher/matcher:2/real_time", "BM_PairByMatcher/matcher:1/real_time",
             "real_time", 0.0},
       Ratio{"both_over_dis_time", "BM_PairByMatcher/matcher:3/real_time", "BM_PairByMatcher/matcher:1/real_time",
             "real_time", 0.0},
       Ratio{"rectified_before_rules_over_now_time", "BM_PairByMatcher/matcher:4/real_time",
             "BM_PairByMatcher/matcher:2/real_time", "real_time", 0.0},
       Ratio{"dis_without_uniqueness_over_now_time", "BM_PairByMatcher/matcher:5/real_time",
             "BM_PairByMatcher/matcher:1/real_time", "real_time", 0.0},
       Ratio{"sweep_over_rectified_time", "BM_PairByMatcher/matcher:6/real_time", "BM_PairByMatcher/matcher:2/real_time",
             "real_time", 0.0},
       Ratio{"sweep_known_depths_over_sweep_time", "BM_PairByMatcher/matcher:7/real_time",
             "BM_PairByMatcher/matcher:6/real_time", "real_time", 0.0},
       Ratio{"sweep_one_way_over_sweep_time", "BM_PairByMatcher/matcher:8/real_time",
             "BM_PairByMatcher/matcher:6/real_time", "real_time", 0.0},
       Ratio{"sweep_fronto_parallel_over_sweep_time", "BM_PairByMatcher/matcher:9/real_time",
             "BM_PairByMatcher/matcher:6/real_time", "real_time", 0.0},
       Ratio{"sweep_tile_opencv_over_ours_time", "BM_SweepPlaneTile/impl:0/real_time", "BM_SweepPlaneTile/impl:1/real_time",
             "real_time", 0.0},
       Ratio{"wide_pair_families_over_fronto_parallel_time", "BM_SweepFamilies/families:2/real_time",
             "BM_SweepFamilies/families:0/real_time", "real_time", 0.0}});
}
