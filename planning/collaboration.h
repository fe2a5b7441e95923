// Opportunistic collaboration (section 3.3.3): every agent grows an SfM tree to its own goal and,
// for every other agent, a collaborative tree that keeps a good stereo pair with that agent's
// last known pose; the cheapest path decides whether a pair acts as a variable-baseline stereo
// rig (one moves, its partner stays) or everyone explores on their own (SfM).
//
// For N agents (the paper has two) the choice is pairwise: the single cheapest path among all
// SfM paths and all (mover, static partner) collaborative paths wins. If it is collaborative, the
// mover follows it, the partner holds still, and the other agents follow their SfM paths; if it
// is an SfM path, every agent follows its SfM path. Only the first pose after the root is meant to
// be executed before re-planning.
#pragma once

#include <vector>

#include "planning/scenic_planner.h"
#include "raycast/map_covisibility.h"

namespace scenic {

struct AgentPlanInput {
  Pose pose;            // the agent's current (last known) pose
  Pose goal;            // its NBV goal
  PoseSampler sampler;  // its SMC particle set
};

struct CollaborationOptions {
  ScenicPlannerOptions planner;  // mode and other_agent are set per tree
  PlanRequest budget;            // goal_tolerance, max_iterations, time_budget per tree (start/goal ignored)
  // The pair a collaborative path forms now (its first pose against the static partner: "we only
  // use the first pose in the path before re-planning") competes only if the map predicts that
  // at least this share of the mover's view is seen by the partner too (MapCovisibleShare). Eq. 9
  // does not see overlap: its C_B is scale-free, so two agents metres apart whose principal rays
  // meet behind a wall form a cheap "pair" with no pixel in common, which the paper's
  // collaborative stereo never meant. 0.3 is the evaluation's own line between a pair that
  // ought to match and one that need not (scripts/pair_failures.py); 0 turns the check off.
  double min_covisible_share = 0.3;
  PinholeCamera camera;          // the agents' camera, for that prediction
  void Check() const;            // throws std::invalid_argument naming the field
};

struct CollaborationDecision {
  enum class Mode { kIndependentSfm, kCollaborativeStereo };
  Mode mode = Mode::kIndependentSfm;
  int mover = -1;    // kCollaborativeStereo: the agent that moves
  int partner = -1;  // and the one that stays
  std::vector<Pose> next_poses;        // per agent: the first pose after the root (or its current pose)
  std::vector<PlanResult> paths;       // per agent: the path it follows (empty for a static partner)
  std::vector<PlanResult> sfm_paths;   // per agent
  // collaborative_paths[i][j]: agent i moving while agent j stays (i != j).
  std::vector<std::vector<PlanResult>> collaborative_paths;
  // formed_covisible[i][j]: the predicted share of the pair agent i's collaborative path forms
  // with agent j (-1 where the path was not usable, or the check is off).
  std::vector<std::vector<double>> formed_covisible;
};

// Throws std::invalid_argument with fewer than two agents, a missing sampler or bad options.
CollaborationDecision PlanJoint(const VoxelMap& map, const std::vector<AgentPlanInput>& agents,
                                const CollaborationOptions& options);

}  // namespace scenic
