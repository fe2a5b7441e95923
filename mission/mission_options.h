// The one configuration of an active reconstruction (a team of agents over one map) and its
// translation into every component's options. The experiment and the server both fill a
// MissionOptions; what differs between them is what they put in it, never how it is read.
#pragma once

#include <cstdint>
#include <optional>

#include "geometry/navigability.h"
#include "geometry/types.h"
#include "geometry/voxel_map.h"
#include "planning/collaboration.h"
#include "planning/execution.h"
#include "planning/planner_registry.h"
#include "planning/smc_goal.h"
#include "planning/state_space.h"
#include "raycast/exploration_gain.h"
#include "raycast/nbv_cost.h"

namespace scenic {

struct MissionOptions {
  double resolution = 0.05;     // voxel edge (m)
  PinholeCamera camera;         // every agent's camera (the cost's rays, the matcher's intrinsics)
  double gamma = 0.7;           // NBV cost of unobserved rays (eq. 4)
  // The unit of lambda in eq. 2, m^2 (MapSceneOptions::lambda_unit; 0: the squared voxel size).
  // The paper gives none; it sets what a ray onto known geometry costs against gamma. The default
  // 1 (Sigma_p in m^2) is the literal reading. With the voxel's square a point of 5 cm deviation
  // costs as little as 0.37 < gamma and the goal keeps refining what is known (design.md). Over
  // eight seeds (docs/exploration.md, "The unit of lambda") m^2 doubles the coverage, at a higher outlier ratio.
  double lambda_unit = 1.0;
  // Depth (m) before which the cost's rays look through unobserved space (NbvCostOptions::
  // look_through; 0: the paper's first non-empty voxel).
  double look_through = 0;
  // What the SMC goal scores views with: the paper's cost (eqs. 2-4) or an information gain
  // (raycast/exploration_gain.h) over rays to the camera's far range.
  ViewGain gain = ViewGain::kPaper;
  double alpha = 3.0;           // eq. 5
  double weight_baseline = 1.0, weight_vergence = 1.0, weight_intersection = 1.0;  // sigma_1..3 of eq. 9
  // The least share of the mover's view its static partner must be predicted to see for a
  // collaborative pair to compete (CollaborationOptions::min_covisible_share; 0: no check).
  double min_covisible_share = CollaborationOptions{}.min_covisible_share;
  // An agent must never sit: a goal the agent has reached (within step / 2 and max_angle_step), or
  // at which it kept its position within step / 2 for more than 3 SMC iterations, is excluded from
  // its goals (SmcGoalEstimator::ExcludeFromGoal) and the goal is estimated again. The paper
  // re-plans after every observation and never waits; without the rule an agent whose goal view
  // brought no change keeps the same goal on the same map and sits there (docs/exploration.md, "Never sit").
  bool never_sit = true;
  // Of SMC particles of equal cost, the goal is the one nearest the agent (SmcOptions::nearest_tie).
  bool nearest_tie = SmcOptions{}.nearest_tie;
  // Of SMC particles of equal cost, a new goal is drawn at random among them and kept while it
  // ties (SmcOptions::random_tie). At most one of the two tie rules.
  bool random_tie = SmcOptions{}.random_tie;
  StateSpace goal_space = StateSpace::kYaw;  // SMC particles
  StateSpace plan_space = StateSpace::kSe3;  // planners and the execution rule
  // SE(2): the fixed camera height (m); the experiment's --camera-height and configure's
  // camera_height (StateSpaceOptions::se2_height inside the planners).
  double camera_height = StateSpaceOptions{}.se2_height;
  int particles = SmcOptions{}.particles;  // SMC particles per agent
  double robot_radius = NavigabilityOptions{}.robot_radius;  // navigability, and the body cleared around each agent (m)
  // The region the agents stay in (NavigabilityOptions::region: particles, trees and paths).
  // Default: anywhere in the map.
  std::optional<AlignedBox> region;
  double step = ExecutionRule{}.step;  // Delta_q of the planners, their goal tolerance and the execution rule (m)
  double max_angle_step = ExecutionRule{}.max_angle_step;  // the execution rule's and the scenic planner's largest rotation (rad)
  int plan_iterations = PlanRequest{}.max_iterations;  // work budget of each planning call (the same seed gives the same path)
  // RRT* and PRM: rounds of that budget while no path reaches the goal (OmplPlannerOptions::
  // budget_rounds). The goal is in the reachable set the SMC drew it from, so a path exists.
  int baseline_budget_rounds = 1;
  double plan_seconds = 30;     // wall-time cap of each planning call (a capped call is machine-dependent)
  std::uint64_t seed = 1;
  void Check() const;           // std::invalid_argument "MissionOptions.<field> ..."

  // ---- the translation, in one place ------------------------------------------------------
  VoxelMapOptions Map() const;
  NbvCostOptions Cost() const;
  MapSceneOptions Scene() const;
  StereoCostOptions Stereo() const;  // eq. 5-9's alpha and sigmas
  ExplorationGainOptions Gain() const;  // gain != kPaper
  NavigabilityOptions Body() const;
  // Agent `agent`'s SMC estimator: seeded seed + 17 agent.
  SmcOptions Smc(int agent) const;
  // A planning call in round `round` (the number of SMC rounds so far) for `agent`: the scenic
  // planner is seeded seed + round (the same for every agent: PlanJoint grows all trees), OMPL's
  // seed * 1000003 + 31 round + 1 + 7 (agent + 1). A new round re-plans with fresh samples; the
  // same round plans the same path again.
  PlannerSettings Planner(PlannerKind kind, int round, int agent) const;
  // PlanJoint's per-tree options in round `round`, each tree capped at `seconds_per_tree`.
  CollaborationOptions Collaboration(int round, double seconds_per_tree) const;
  // A single planning call's budget (start and goal left to the caller).
  PlanRequest Budget(double seconds) const;
  StateSpaceOptions GoalSpace() const;
  StateSpaceOptions PlanSpace() const;
  ExecutionRule Execution() const;
};

}  // namespace scenic
