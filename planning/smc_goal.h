// Next-Best-View goal estimation by Sequential Monte-Carlo (section 3.2.1): a weighted particle
// set approximating the NBV cost space, whose best particle is the goal and from which the
// scenic planner draws its samples (SAMPLENBVCOSTSPACE of Algorithm 1).
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/state_space.h"
#include "raycast/nbv_cost.h"
#include "raycast/view_cost.h"

namespace scenic {

struct SmcOptions {
  int particles = 1000;  // per agent: MissionOptions and the experiment read this default
  // Resampling in three parts (section 3.2.1); the uniform part I_u is what remains.
  double keep_best_fraction = 0.05;   // I_p: the best particles, kept as they are
  double resample_fraction = 0.75;    // I_q: drawn by weight, then moved by gaussian noise
  //                                     I_u: 1 - both = 0.20, fresh uniform samples (new peaks)
  double position_sigma = 0.15;       // metres, noise of I_q
  double yaw_sigma = 0.25;            // radians, noise of I_q
  double pitch_sigma = 0.1;           // radians, noise of I_q in SE(3)
  int max_redraws = 10;               // invalid noisy draws retried, then a uniform sample instead
  double planner_jitter_position = 0.05;  // SampleForPlanner: jitter on a drawn particle
  double planner_jitter_yaw = 0.05;
  // Of particles of equal weight, the goal is the one nearest the agent (then the first in the
  // set) instead of the first in the set. Section 3.2.1 takes "the particle with the highest
  // weight" and says nothing of ties, yet with Sigma_p in m^2 every view whose rays all meet
  // unobserved space costs exactly gamma, and most goals are such ties (docs/exploration.md):
  // "the first in the set" is then whichever tied particle the stable I_p ordering kept first, an
  // artefact that sends an agent across known space to a view no better than one beside it.
  bool nearest_tie = false;
  // Of particles of equal weight, a new goal is drawn uniformly at random among them (from its own
  // generator, seeded by `seed`, so the resampling's draws stay what they were), and a goal that
  // is still among them is kept, and kept in I_p. The first in the set is the oldest tied particle
  // (the stable I_p ordering keeps the earliest tied ones at the front for as long as they tie),
  // so the goal stays where the map was when the ties began: in the gallery, at iteration 50 of
  // seed 1, 252 of an agent's 375 best particles lay beyond the partition and its goal was a view
  // in the first part of the hall (docs/exploration.md). Drawn at random, each tied particle is
  // equally "the particle with the highest weight"; kept while it ties, an agent does not turn
  // from one goal to an equal one every iteration. At most one of nearest_tie and random_tie.
  bool random_tie = false;
  StateSpaceOptions state_space;
  NavigabilityOptions navigability;   // which voxels are navigable (robot radius, unobserved)
  std::uint64_t seed = 1;
  void Check() const;                 // throws std::invalid_argument naming the field
};

struct Particle {
  Pose pose;
  double cost = 0;    // C_view (eq. 4)
  double weight = 0;  // w = 1 - C_view (eq. 1)
};

// Whether `pose` is `view` within `position_tolerance` (m) and `angle_tolerance` (rad): the test of
// ExcludeFromGoal, and the mission's test of a reached goal.
inline bool WithinView(const Pose& pose, const Pose& view, double position_tolerance, double angle_tolerance) {
  return (pose.position - view.position).norm() <= position_tolerance &&
         pose.rotation.angularDistance(view.rotation) <= angle_tolerance;
}

// Eq. 1: the particle weight from its NBV cost.
inline double ParticleWeight(double view_cost) { return 1.0 - view_cost; }

struct SmcIterationReport {
  enum class Status { kOk, kAgentOutsideMap, kAgentBlocked, kNoReachableSpace };
  Status status = Status::kOk;
  std::size_t reachable_voxels = 0;
  std::size_t rescored_particles = 0;   // old particles whose view saw a change
  std::size_t kept_scores = 0;          // old particles whose cost was still valid
  std::size_t new_particles_scored = 0; // particles created by resampling, scored this iteration
  std::size_t rays_cast = 0;
  std::size_t rays_saved = 0;           // after a map change: rays a full re-scoring would have cast in addition
  std::size_t kept_best = 0, resampled = 0, uniform = 0;  // sizes of I_p, I_q, I_u
  std::size_t redrawn = 0;              // noisy draws that landed outside reachable space
  double spread = 0;                    // RMS distance of particle positions from their mean (m)
  double fraction_near_goal = 0;        // particles within 0.5 m of the goal
};

// ok, agent_outside_map, agent_blocked, no_reachable_space.
const char* ToString(SmcIterationReport::Status status);

// Thread safety: one thread per estimator (the cost evaluation inside runs in parallel).
class SmcGoalEstimator {
 public:
  explicit SmcGoalEstimator(const SmcOptions& options = {});

  // One iteration on the current map for an agent at `agent_position`:
  //  1. reachable space (recomputed on the first call and when the map changed, unless `changes`
  //     shows that no voxel changed state);
  //  2. costs: the first time, uniform particles are drawn and scored; afterwards, when
  //     `changes` is given, only particles whose view frustum (to the far range) touches a changed
  //     voxel are re-scored (the others keep their cost, which is exactly what a full re-scoring
  //     would give); without `changes` and with map_changed, all are re-scored;
  //  3. weights (eq. 1) and the goal: the particle of greatest weight (not excluded by
  //     ExcludeFromGoal; of equal weights the first in the set, or with options.nearest_tie the
  //     one nearest `agent_position`, then the first, or with options.random_tie the last goal
  //     while it is one of them, else one of them at random). No extra local refinement:
  //     I_q already places noisy copies around the best particles every iteration, so the set
  //     hill-climbs towards the peaks by itself and a refinement would only spend rays twice;
  //  4. resampling into I_p, I_q, I_u, and scoring of the new particles, so that the set is
  //     always fully weighted for the planner.
  // `evaluator` (the paper's cost or an information gain) must reflect the current map.
  // `free_grid`, if given, is the current map's free grid for this estimator's navigability
  // options, shared with other agents (step 1 then searches it instead of computing its own; the
  // result is the same).
  SmcIterationReport Iterate(const VoxelMap& map, const ViewCostEvaluator& evaluator,
                             const Eigen::Vector3d& agent_position, bool map_changed,
                             const IntegrationReport* changes = nullptr, const SharedFreeGrid* free_grid = nullptr);

  const std::vector<Particle>& particles() const { return particles_; }
  // The goal: the best particle after the last Iterate, its position moved to the centre of its
  // voxel (which reachability certifies collision-free, so planners accept it; the cost is the
  // particle's); nullopt before any successful one.
  std::optional<Particle> goal() const { return goal_; }
  // Excludes `view` from the goal for the rest of the mission: a particle within
  // `position_tolerance` (m) and `angle_tolerance` (rad) of it is never the goal again, and the
  // goal is chosen again now among the others (the best of all when every particle is excluded).
  // The particles, their costs and weights stay as eq. 1 gives them: the set still approximates
  // the whole cost function for the planner. Used for a view an agent has taken or sat at (the
  // mission's never-sit rule): its cost predicted a gain that taking it did not bring, and taking
  // it again would make the same pair.
  void ExcludeFromGoal(const Pose& view, double position_tolerance, double angle_tolerance);
  std::size_t excluded_views() const { return excluded_.size(); }
  // A pose drawn by weight from the particle set with a small jitter (kept only if the jittered
  // pose stays in reachable space).
  Pose SampleForPlanner(std::mt19937_64* rng) const;
  bool Reachable(const Eigen::Vector3d& position) const;

  const SmcOptions& options() const { return options_; }

 private:
  Pose UniformPose();
  Eigen::Vector3d KeyCentre(const VoxelKey& key) const;
  bool Valid(const Pose& pose) const;
  void Score(const ViewCostEvaluator& evaluator, const std::vector<std::size_t>& indices, SmcIterationReport* report);
  void UpdateWeightsAndGoal();
  bool UpdateReachable(const VoxelMap& map, const Eigen::Vector3d& agent_position, const SharedFreeGrid* free_grid, SmcIterationReport* report);
  void ScoreCurrentSet(const VoxelMap& map, const ViewCostEvaluator& evaluator, bool first, bool map_changed,
                       const IntegrationReport* changes, SmcIterationReport* report);
  void Resample(const ViewCostEvaluator& evaluator, SmcIterationReport* report);
  Pose NoisyCopy(const Pose& pose, SmcIterationReport* report);
  void MeasureSpread(SmcIterationReport* report) const;
  std::vector<std::size_t> AffectedParticles(const VoxelMap& map, const ViewCostEvaluator& evaluator,
                                             const IntegrationReport& changes) const;

  SmcOptions options_;
  std::mt19937_64 rng_;
  Navigability::Reachable reachable_;
  std::vector<std::uint64_t> se2_layer_voxels_;  // in SE(2): the reachable voxels of the agents' layer
  // The reachable voxels eligible for sampling.
  const std::vector<std::uint64_t>& SampleVoxels() const {
    return options_.state_space.space == StateSpace::kSe2 ? se2_layer_voxels_ : reachable_.voxels;
  }
  struct ExcludedView {
    Pose view;
    double position_tolerance = 0, angle_tolerance = 0;
  };
  bool Excluded(const Pose& pose) const;
  // Whether particle a is a better goal than particle b (step 3 of Iterate).
  bool BetterGoal(const Particle& a, const Particle& b) const;
  std::size_t TiedGoal(std::size_t best, bool among_eligible);
  double resolution_ = 0;
  Eigen::Vector3d agent_position_ = Eigen::Vector3d::Zero();  // at the last Iterate
  std::vector<ExcludedView> excluded_;
  std::vector<Particle> particles_;
  std::optional<Particle> goal_;
  // random_tie: the goal's index in particles_ (kept at the front of I_p by Resample), and the
  // generator of the tie draws.
  std::optional<std::size_t> goal_index_;
  std::mt19937_64 tie_rng_;
};

}  // namespace scenic
