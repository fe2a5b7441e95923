// One run of one planner in the experiment: the mission (map, agents, estimators), the pairs so
// far and everything the outputs report about them.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "experiment/experiment.h"
#include "experiment/world.h"
#include "geometry/file_io.h"
#include "geometry/metrics.h"
#include "mission/mission.h"
#include "raycast/renderer.h"

namespace scenic {

// The mission's options for one run: the experiment's settings, the world's camera, one gamma.
MissionOptions MissionFor(const ExperimentOptions& options, const PinholeCamera& camera, double gamma);

class Run {
 public:
  Run(const World& world, const ExperimentOptions& options, std::string planner, double gamma,
      const std::vector<Pose>& start_poses);

  const World& world;
  const ExperimentOptions& options;
  const std::string planner, label;
  const double gamma;
  Mission mission;

  // Renders (or reuses) both views, reconstructs the pair (or simulates it), integrates it and
  // logs it as `kind` (initial, sfm, stereo, batch); measures every metrics_every pairs. Returns
  // the share of the ground-truth samples this pair was the first to cover.
  double Reconstruct(const Pose& left, const Pose& right, const char* kind);
  // Moves agent `agent` (its swept body cleared) and records the trajectory.
  void Move(int agent, const Pose& to);
  // Clears the bodies of every agent at its current pose.
  void ClearFootprints();
  void Measure();
  // <label>_reconstruction.ply (points coloured by error), <label>_trajectories.ply,
  // <label>_pairs.ply (each pair's own points, a sample, with its pair number) and
  // <label>_voxels.ply (the map's occupied and frontier voxels) and <label>_map.scmap (the
  // final map, as the server's save_map writes it).
  void WritePly() const;
  // The particle sets of all agents as <label>_particles_iter<iteration>.ply.
  void WriteParticles(int iteration) const;

  int pairs = 0;
  int target_pairs = 0;       // pairs this run makes (the batch baseline: its chosen pairs)
  int short_pairs = 0;        // pairs with a baseline under kShortBaseline
  int time_capped_plans = 0;  // planning calls stopped by plan_seconds (machine-dependent)
  std::map<std::string, int> plan_statuses;  // per agent and iteration: its plan's status (the trace's plan)
  std::size_t footprint_cleared = 0;
  double path_length = 0;
  std::string mode = "-";
  std::string stop_reason = "done";
  double spread = 0;
  double smc_seconds = 0, plan_seconds = 0, sensor_seconds = 0;
  double matching_seconds = 0, triangulation_seconds = 0;  // of sensing: ReconstructionReport's clocks
  std::vector<double> snap_position, snap_rotation;  // per snapped move, its errors
  std::vector<std::vector<Pose>> trajectories;       // per agent, every pose it took
  std::vector<MetricsRow> rows;
  std::ostringstream pair_log;                       // pairs.csv rows
  std::ostringstream iteration_log;                  // iterations.csv rows (experiment/trace.h)
  std::ostringstream timing_log;                     // timing.csv rows (LogTiming): machine-dependent
  double scene_seconds_logged = 0, smc_logged = 0, plan_logged = 0, sensor_logged = 0;
  double matching_logged = 0, triangulation_logged = 0;
  CoverageTracker first_covered;                     // the samples some pair of this run has covered
  static constexpr std::size_t kPairSamplePoints = 500;  // per pair, for the viewer
  std::vector<Eigen::Vector3d> pair_samples;         // of every pair's points, at most kPairSamplePoints
  std::vector<float> pair_sample_ids;                // the pair each sample came from

 private:
  std::shared_ptr<const RenderedImage> View(const Pose& pose);
  std::vector<Eigen::Vector3d> Points() const;
  void KeepPairSample(const std::vector<Eigen::Vector3d>& points);
  PlyPointSet WithErrors(std::vector<Eigen::Vector3d> points) const;
  void WritePairSamples() const;
  void WriteVoxels() const;
  void Count(const IntegrationReport& cleared) { footprint_cleared += cleared.state_changes.size(); }

  // The last views rendered, by pose. A pair's older view is usually the newer view of a pair
  // before it (batch: always; an agent: the pose it left), and rendering was half of a pair's
  // cost. Rendering is a pure function of the pose, so the images are the same either way.
  std::deque<std::pair<Pose, std::shared_ptr<const RenderedImage>>> rendered_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// The process's resident memory in MiB: now, or its peak so far (Linux /proc/self/status; 0 where
// it cannot be read).
double ResidentMegabytes(bool peak);

// timing.csv's header and one row for iteration `iteration` of `run`: what each stage of that
// iteration cost, the map's and the scene's size after it, and the memory. Kept out of
// iterations.csv, whose every byte is the same on any machine.
std::string TimingCsvHeader();
void LogTiming(Run* run, int iteration, double iteration_seconds);

// The active loop (SMC goals, a planner, the execution rule, snapping, a pair) until the run
// has its pairs or no agent moved in 5 iterations.
void RunActive(Run* run);
// The batch baseline: pairs evenly spaced along the dataset route.
void RunBatch(Run* run);
// Its pairs (dataset indices, left and right): batch_pairs starts evenly spaced along the route,
// each with the first pose after it at least 0.25 m away. Throws std::runtime_error if there is none.
std::vector<std::pair<std::size_t, std::size_t>> BatchPairs(const World& world, int batch_pairs);
// The initial pair: the dataset pose nearest the middle of the scene and the first one after it
// along the route that is at least 0.25 m away.
std::vector<Pose> InitialPoses(const World& world, int agents);

}  // namespace scenic
