// `scenic demo`: scans the built-in room from a few positions with a simulated depth sensor
// (ray casting against the mesh), integrates the points into a VoxelMap and prints what the map
// holds, its reconstruction metrics and a save/load round trip. It is the main job of
// scripts/run until the offline experiment exists.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "cli/args.h"
#include "cli/commands.h"
#include "geometry/metrics.h"
#include "geometry/navigability.h"
#include "geometry/scenes.h"
#include "geometry/voxel_map.h"

namespace scenic::cli {
namespace {

struct DemoOptions {
  std::filesystem::path out = "results";
  int scans = 6;
  int rays_per_scan = 40000;
  std::uint64_t seed = 1;
};

DemoOptions ParseDemoArgs(const std::vector<std::string>& args) {
  DemoOptions options;
  std::vector<Option> table = {
      {"out", "DIR", "output folder", SetPath(&options.out), [&options] { return options.out.string(); }},
      {"scans", "N", "depth scans of the room", SetInteger(&options.scans, OptionRange::Closed(1, 1000)), Show(&options.scans)},
      {"rays", "N", "rays per scan", SetInteger(&options.rays_per_scan, OptionRange::Closed(1, 1e7)), Show(&options.rays_per_scan)},
      {"seed", "S", "random seed", SetCount(&options.seed), Show(&options.seed)},
  };
  if (!ParseArguments(table, "demo", args)) {
    std::cout << "usage: scenic demo [--out DIR] [--scans N] [--rays N] [--seed S]\n";
    PrintOptions(std::cout, table);
    std::exit(0);
  }
  return options;
}

// A simulated spherical depth scan: unit directions on a Fibonacci sphere, first hit on the
// mesh, then the hit perturbed with a covariance that grows with range along the ray
// (sigma_r = 2 mm + 0.5 % of range, lateral 1 mm).
struct Scan {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix3d> covariances;
};

Scan SimulateScan(const MeshSurface& surface, const Eigen::Vector3d& origin, int rays,
                  std::uint64_t seed, double max_range) {
  const auto count = std::size_t(rays);
  std::vector<std::optional<double>> ranges(count);
  std::vector<Eigen::Vector3d> directions(count);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < rays; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / rays;
    const double r = std::sqrt(1.0 - z * z);
    directions[std::size_t(i)] = {r * std::cos(golden * i), r * std::sin(golden * i), z};
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, rays, 512), [&](const tbb::blocked_range<int>& range) {
    for (int i = range.begin(); i != range.end(); ++i)
      ranges[std::size_t(i)] = surface.CastRay(origin, directions[std::size_t(i)], max_range);
  });
  Scan scan;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < rays; ++i) {
    if (!ranges[std::size_t(i)]) continue;
    const Eigen::Vector3d& d = directions[std::size_t(i)];
    const double range = *ranges[std::size_t(i)];
    const double sigma_range = 0.002 + 0.005 * range, sigma_lateral = 0.001;
    const Eigen::Vector3d u = d.unitOrthogonal(), v = d.cross(u);
    Eigen::Matrix3d covariance = sigma_range * sigma_range * d * d.transpose() +
                                 sigma_lateral * sigma_lateral * (u * u.transpose() + v * v.transpose());
    const Eigen::Vector3d noise = sigma_range * normal(rng) * d + sigma_lateral * normal(rng) * u +
                                  sigma_lateral * normal(rng) * v;
    scan.points.push_back(origin + range * d + noise);
    scan.covariances.push_back(covariance);
  }
  return scan;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

int RunDemo(const std::vector<std::string>& args) {
  const DemoOptions options = ParseDemoArgs(args);
  std::cout << std::fixed << std::setprecision(3);
  const TriangleMesh room = MakeDefaultRoom();
  const MeshSurface surface(room);
  std::cout << "[demo] scene: built-in room, " << room.triangles.size() << " triangles, "
            << room.SurfaceArea() << " m^2\n";

  VoxelMap map;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> ux(0.6, 5.4), uy(0.6, 4.4), uz(0.6, 2.1);
  std::vector<Eigen::Vector3d> all_points;
  const auto start = std::chrono::steady_clock::now();
  for (int s = 0; s < options.scans; ++s) {
    Eigen::Vector3d origin;
    do {
      origin = {ux(rng), uy(rng), uz(rng)};
    } while (surface.Distance(origin) < 0.3);
    const auto t0 = std::chrono::steady_clock::now();
    const Scan scan = SimulateScan(surface, origin, options.rays_per_scan, options.seed + s, 8.0);
    const Eigen::Vector3d origins[1] = {origin};
    const IntegrationReport report = map.Integrate(scan.points, scan.covariances, origins);
    all_points.insert(all_points.end(), scan.points.begin(), scan.points.end());
    std::cout << "[demo] scan " << s + 1 << "/" << options.scans << " from (" << origin.x() << ", "
              << origin.y() << ", " << origin.z() << "): " << report.points_accepted << " points, "
              << report.state_changes.size() << " voxels changed state, " << report.points_fused
              << " fused, " << report.points_added << " added, " << Seconds(t0) << " s\n";
  }
  std::cout << "[demo] map: resolution " << map.resolution() << " m, " << map.NumOccupied()
            << " occupied, " << map.NumEmpty() << " empty, " << map.NumFrontier()
            << " frontier voxels, " << map.NumPoints() << " stored points (" << Seconds(start)
            << " s)\n";

  // Map points for the metrics: every stored point mean.
  std::vector<Eigen::Vector3d> map_points;
  for (const auto& [key, points] : map.point_store())
    for (const MapPoint& p : points) map_points.push_back(p.mean);
  const std::vector<Eigen::Vector3d> truth = SampleSurface(room, 400.0, options.seed);
  const ReconstructionMetrics metrics = ComputeMetrics(map_points, surface, truth);
  std::cout << "[demo] metrics (d_i = 0.05 m): outlier ratio " << metrics.outlier_ratio
            << ", mean inlier error " << metrics.mean_inlier_error * 1000 << " mm, coverage "
            << metrics.coverage << " of " << metrics.ground_truth_samples << " surface samples\n";

  const Eigen::Vector3d centre(3.0, 2.0, 1.4);
  if (const auto nearest = map.occupied_index().FindNearest(centre)) {
    std::cout << "[demo] closest occupied voxel to (3, 2, 1.4): " << nearest->distance << " m\n";
  }
  Navigability navigability(map, NavigabilityOptions{});
  const auto t_reach = std::chrono::steady_clock::now();
  const Navigability::Reachable reachable = navigability.ReachableFrom(centre);
  std::cout << "[demo] empty voxels reachable from there with a 0.2 m robot: "
            << reachable.voxels.size() << " (" << Seconds(t_reach) << " s)\n";

  std::filesystem::create_directories(options.out);
  const std::filesystem::path map_file = options.out / "demo.scmap";
  map.Save(map_file);
  VoxelMap loaded;
  loaded.Load(map_file);
  const bool same = loaded.Serialize() == map.Serialize();
  std::cout << "[demo] saved " << map_file.string() << " (" << std::filesystem::file_size(map_file)
            << " bytes); reloaded " << (same ? "identical" : "DIFFERENT") << "\n";
  return same ? 0 : 1;
}

}  // namespace scenic::cli
