// The offline experiment of section 4.1 on a rendered scene: from one image pair to a dense map,
// with the scenic planner and the baselines side by side (work in progress: see README).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/types.h"

namespace scenic {

struct ExperimentOptions {
  std::vector<std::string> planners = {"scenic", "rrtstar", "prm", "batch"};
  int pairs = 150;             // stereo pairs per planner (the initial pair included)
  int dataset_poses = 8500;    // the dense pose dataset (section 4.1.1)
  bool snap_to_dataset = true; // --poses dataset (snap planned poses) or free
  int batch_pairs = 1000;      // the batch baseline: consecutive dataset pairs, subsampled
  int particles = 1000;        // SMC particles per agent
  double gamma = 0.7;
  double alpha = 3.0;
  double inlier_threshold = 0.05;  // d_i
  bool synthetic_sensor = false;   // skip rendering and matching (fast sweeps)
  int metrics_every = 10;          // pairs between metric rows
  std::uint64_t seed = 1;
  std::filesystem::path out = "results";
  void Check() const;
};

// A smooth, collision-free trajectory that sweeps the scene's free space several times at varied
// heights and yaws: `count` poses, each at least `clearance` from the mesh (`surface` is the
// mesh's distance structure, shared with the metrics).
std::vector<Pose> MakeDatasetTrajectory(const TriangleMesh& scene, const MeshSurface& surface, int count,
                                        double clearance, std::uint64_t seed);

// The dataset pose nearest to `pose` (position plus 0.2 m per radian of rotation).
const Pose& SnapToDataset(const std::vector<Pose>& dataset, const Pose& pose);

struct MetricsRow {
  std::string planner;
  int pairs = 0;
  double coverage = 0, mean_error = 0, outlier_ratio = 0;
  std::size_t points = 0;
  double path_length = 0;  // metres travelled by all agents so far
  double seconds = 0;
  std::string mode;        // last collaboration mode (scenic)
};

// Runs every planner on the scene and writes metrics.csv and summary.json under options.out;
// progress on stderr. Returns the rows.
std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options);

}  // namespace scenic
