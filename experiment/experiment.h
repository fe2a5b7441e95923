// The offline experiment of section 4.1 on a rendered scene: from one image pair to a dense map,
// with the scenic planner and the baselines side by side, written as metrics, PLY files and (via
// scripts/plot_experiment.py) figures.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "experiment/dataset.h"
#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/option_check.h"
#include "geometry/types.h"
#include "mission/mission_options.h"
#include "planning/state_space.h"
#include "raycast/exploration_gain.h"
#include "recon/plane_sweep.h"

namespace scenic {

// The planners an experiment may run: every path planner of planning/planner_registry.h, then the
// experiment's own baselines (batch: the dataset's consecutive pairs; nbv-direct: straight to the
// NBV; random: a random reachable step).
std::vector<std::string> ExperimentPlannerNames();

// The two kinds of run a planner name makes: an active run (the agents' loop over the mission,
// with any planner but batch) or the batch reconstruction of the dataset's route, which has no
// agents, goals or gamma. kBatchPlanner is the batch baseline's one name.
enum class RunKind { kActive, kBatch };
inline constexpr const char* kBatchPlanner = "batch";
RunKind RunKindOf(const std::string& planner);
inline bool IsBatch(const std::string& planner) { return RunKindOf(planner) == RunKind::kBatch; }

// The ranges of the experiment's own numbers, declared once: ExperimentOptions::Check enforces
// them, and the command line refuses a value outside them as it parses it and shows them in
// --help. (The mission's are in mission/mission_option_table.h.)
struct ExperimentRanges {
  static constexpr OptionRange kAgents = OptionRange::Closed(2, 8);
  static constexpr OptionRange kPairs = OptionRange::AtLeast(2);
  static constexpr OptionRange kBatchPairs = OptionRange::AtLeast(1);
  static constexpr OptionRange kDatasetPoses = OptionRange::AtLeast(10);
  static constexpr OptionRange kSnapRotationWeight = OptionRange::AtLeast(0);
  static constexpr OptionRange kVisibilityCell = OptionRange::Open(0.001, 1);
  static constexpr OptionRange kInlierThreshold = OptionRange::Above(0);
  static constexpr OptionRange kFeatureFamilies = OptionRange::AtLeast(0);
  static constexpr OptionRange kMetricsEvery = OptionRange::AtLeast(1);
};

struct ExperimentOptions {
  std::string preset = "paper";  // the preset the other defaults came from (ApplyPreset)
  std::vector<std::string> planners = {"scenic", "rrtstar", "prm", kBatchPlanner};
  int agents = 2;
  int pairs = 150;             // stereo pairs per active run (the initial pair included)
  DatasetOptions dataset;      // the pose-dense dataset (section 4.1.1); fixed across run seeds
  // Grow the dataset (dataset.poses is where it starts) until snapping random reachable poses
  // meets kSnapPositionTarget and kSnapRotationTarget (experiment/world.h) at the median, up to
  // kMaxDatasetPoses; summary.json says whether it did.
  bool dataset_scaling = true;
  // The agents' start poses (--start, one per agent; pitch 0): the initial pair is start[0],
  // start[1]. Default: the dataset pose nearest the region's centre and the next ones 0.25 m on.
  std::vector<Pose> start;
  bool snap_to_dataset = true; // --poses dataset (snap planned poses) or free
  // Metres per radian in the snap metric. 0.2 keeps both snapping errors within the targets on the
  // room and the gallery (see docs/results.md, the gains study).
  double snap_rotation_weight = 0.2;
  int batch_pairs = 1000;      // the batch baseline: consecutive dataset pairs, subsampled
  // The mission every active run flies (mission/mission_options.h: the map, the costs, the SMC
  // goal, the planners, the bodies, the seed), as the server's configure fills it too. Its
  // `region` is the region to reconstruct and explore (--bounds), in the scene's frame after
  // --up: the dataset, the ground truth, the agents (their navigability, so particles and paths)
  // and the metrics stay inside it; default the mesh's bounding box, which must then close the
  // free space. Its `camera` is the world's and its `gamma` each run's (gammas), set per run by
  // MissionFor; the values held here are not read.
  MissionOptions mission;
  std::vector<double> gammas = {0.7};  // NBV cost of unobserved rays; several values = the figure-7 sweep
  double inlier_threshold = 0.05;  // d_i
  double visibility_cell = 0.05;   // m: cell size of the visible surface that point errors look up
  bool synthetic_sensor = false;   // skip rendering and matching (fast sweeps)
  // The rectified stereo path searches the disparities of the depths the map already holds in the
  // left view (Mission::KnownDepths) instead of the camera's whole [near, far].
  bool map_depths = true;
  // The plane sweep's sweeping directions from the pair's sparse features (PlaneSweepOptions):
  // how many feature planes it may add. 0 sweeps what it swept before them.
  int feature_families = PlaneSweepOptions{}.feature_families;
  // Which families of planes the plane sweep may take where the fronto-parallel one leaves the
  // point budget unmet (PlaneSweepOptions): kAll, the world's horizontal planes, then the pair's
  // feature planes, then its matches' dominant normals; kFound, the last two only (the families
  // found in the pair); kFrontoParallel, none.
  enum class SweepFamilies { kAll, kFound, kFrontoParallel };
  SweepFamilies sweep_families = SweepFamilies::kAll;
  int metrics_every = 10;          // pairs between metric rows of the active runs
  std::vector<int> particle_snapshots = {1, 10, 50};  // iterations whose particle sets are written
  std::string scene_name;      // what summary.json calls the scene (the CLI's --scene); informational
  std::filesystem::path out = "results";
  // The folder of the world cache (experiment/world_cache.h; the CLI's --cache, by default
  // $XDG_CACHE_HOME/scenic or ~/.cache/scenic); empty: every run computes its world. Not a
  // parameter of the results: summary.json says only whether the world came from it.
  std::filesystem::path world_cache;
  void Check() const;  // throws std::invalid_argument naming the field
};

// Section 4.1.1 ("paper": yaw-only goals, SE(3) planning, alpha 3, gamma 0.7, weights 1, d_i 0.05)
// or section 5 ("ground": two ground robots in SE(2) at a fixed camera height, alpha 7, d_i 0.10).
// Sets the fields the preset fixes and leaves the others. Throws on an unknown name.
void ApplyPreset(const std::string& name, ExperimentOptions* options);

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
  int short_pairs = 0;     // pairs so far with a baseline under 6 cm
  double particle_spread = 0;  // RMS spread of the SMC particles (mean over agents), m
};

// The command line's names of ExperimentOptions::SweepFamilies: "all", "found", "fronto-parallel"
// (ParseSweepFamilies throws std::invalid_argument for another).
std::string SweepFamiliesName(ExperimentOptions::SweepFamilies families);
ExperimentOptions::SweepFamilies ParseSweepFamilies(const std::string& name);

// The name of one run in the outputs: the planner, with _gamma<g> in a gamma sweep (batch: never).
std::string RunLabel(const std::string& planner, double gamma, bool sweep);

// Runs every planner (and every gamma) on the scene and writes under options.out: metrics.csv,
// summary.json, pairs.csv (per pair: geometry and what reconstruction kept), ground_truth.ply, dataset.ply and per run <label>_reconstruction.ply,
// <label>_trajectories.ply and <label>_particles_iter<k>.ply. Progress on stderr. Returns the rows.
std::vector<MetricsRow> RunExperiment(const TriangleMesh& scene, const ExperimentOptions& options);

}  // namespace scenic
