// The offline experiment of section 4.1 on a rendered scene: from one image pair to a dense map,
// with the scenic planner and the baselines side by side, written as metrics, PLY files and (via
// scripts/plot_experiment.py) figures.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/types.h"
#include "planning/state_space.h"

namespace scenic {

struct ExperimentOptions {
  std::string preset = "paper";  // the preset the other defaults came from (ApplyPreset)
  std::vector<std::string> planners = {"scenic", "rrtstar", "prm", "batch"};
  int agents = 2;
  int pairs = 150;             // stereo pairs per active run (the initial pair included)
  int dataset_poses = 8500;    // the dense pose dataset (section 4.1.1)
  bool snap_to_dataset = true; // --poses dataset (snap planned poses) or free
  int batch_pairs = 1000;      // the batch baseline: consecutive dataset pairs, subsampled
  int particles = 1000;        // SMC particles per agent
  std::vector<double> gammas = {0.7};  // NBV cost of unobserved rays; several values = the figure-7 sweep
  double alpha = 3.0;          // eq. 5
  double weight_baseline = 1.0, weight_vergence = 1.0, weight_intersection = 1.0;  // sigma_1..3 of eq. 9
  double inlier_threshold = 0.05;  // d_i
  StateSpace goal_space = StateSpace::kYaw;   // SMC particles
  StateSpace plan_space = StateSpace::kSe3;   // planner trees and OMPL
  double camera_height = 1.0;  // SE(2): the fixed camera height (the dataset is flown at it)
  double step = 0.3;           // Delta_q of the planners (m)
  double plan_seconds = 0.5;   // time budget of each planning call
  bool synthetic_sensor = false;   // skip rendering and matching (fast sweeps)
  int metrics_every = 10;          // pairs between metric rows of the active runs
  std::vector<int> particle_snapshots = {1, 10, 50};  // iterations whose particle sets are written
  std::uint64_t seed = 1;
  std::filesystem::path out = "results";
  void Check() const;  // throws std::invalid_argument naming the field
};

// Section 4.1.1 ("paper": yaw-only goals, SE(3) planning, alpha 3, gamma 0.7, weights 1, d_i 0.05)
// or section 5 ("ground": two ground robots in SE(2) at a fixed camera height, alpha 7, d_i 0.10).
// Sets the fields the preset fixes and leaves the others. Throws on an unknown name.
void ApplyPreset(const std::string& name, ExperimentOptions* options);

// A smooth, collision-free trajectory that sweeps the scene's free space several times: serpentine
// lanes along x and along y at each height in `heights`, the camera yawing slowly and steadily as it
// flies (one turn per 20 m: slow enough that consecutive dataset pairs stay matchable by dense
// optical flow), so that every place is passed several times with different view directions. `count` poses,
// evenly spaced along the route; each at least `clearance` from the mesh (`surface` is the mesh's
// distance structure, shared with the metrics). Throws if the scene has no free space for it.
std::vector<Pose> MakeDatasetTrajectory(const TriangleMesh& scene, const MeshSurface& surface, int count,
                                        const std::vector<double>& heights, double clearance, std::uint64_t seed);

// The dataset pose nearest to `pose` (position plus 0.2 m per radian of rotation), other than
// `*exclude` when given (a planned move snaps to the nearest pose other than the agent's own).
const Pose& SnapToDataset(const std::vector<Pose>& dataset, const Pose& pose, const Pose* exclude = nullptr);

struct MetricsRow {
  std::string planner;
  double gamma = 0;
  int pairs = 0;
  double coverage = 0, mean_error = 0, outlier_ratio = 0;
  std::size_t points = 0;
  double path_length = 0;  // metres travelled by all agents so far
  double seconds = 0;      // wall time of the run so far
  double smc_seconds = 0, plan_seconds = 0, sensor_seconds = 0;  // of which: goals, planning, render + reconstruct
  std::string mode;        // last collaboration mode (scenic)
  double particle_spread = 0;  // RMS spread of the SMC particles (mean over agents), m
};

// Runs every planner (and every gamma) on the scene and writes under options.out: metrics.csv,
// summary.json, pairs.csv (per pair: geometry and what reconstruction kept), ground_truth.ply, dataset.ply and per run <label>_reconstruction.ply,
// <label>_trajectories.ply and <label>_particles_iter<k>.ply. Progress on stderr. Returns the rows.
std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options);

}  // namespace scenic
