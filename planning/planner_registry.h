// The path planners by kind: the one list of their names (for the CLI, the experiment's JSON
// config and the server's protocol) and the one factory that returns the Planner interface.
// Adding a planner means adding it here and to AllPlannerKinds(); every caller picks it up.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/planner.h"
#include "planning/scenic_planner.h"
#include "planning/state_space.h"
#include "planning/stereo_cost.h"
#include "planning/execution.h"

namespace scenic {

enum class PlannerKind {
  kScenic,   // the scenic planner (Algorithm 1); SfM or collaborative tree
  kRrtStar,  // OMPL's RRT*
  kPrm,      // OMPL's PRM
  kRhnbv,    // receding-horizon NBV (Bircher et al. 2016): an exploration planner
  kFrontier, // frontier exploration (Yamauchi 1997) with RRT* to the viewpoint: an exploration planner
};

// Every kind, in the order help texts list them.
std::span<const PlannerKind> AllPlannerKinds();
const char* ToString(PlannerKind kind);
// nullopt for an unknown name.
std::optional<PlannerKind> ParsePlannerKind(std::string_view name);
// rhnbv and frontier choose their own goals (Planner::goal_directed() is false); the others plan
// to a goal they are given (the SMC's NBV).
bool IsExplorationPlanner(PlannerKind kind);
// "scenic, rrtstar, prm, rhnbv, frontier": for error messages and help.
std::string PlannerKindNames(const char* separator = ", ");

// What every planner is built from. The scenic planner reads all of it; OMPL's planners read the
// state space, navigability, step (their range), rotation weight and seed.
struct PlannerSettings {
  StateSpaceOptions state_space;
  NavigabilityOptions navigability;
  double step = ExecutionRule{}.step;                      // Delta_q (m): the scenic step, RRT*'s range
  double max_angle_step = ExecutionRule{}.max_angle_step;  // rad (scenic)
  StereoCostOptions stereo;     // eq. 9 (scenic)
  TreeMode mode = TreeMode::kSfm;
  Pose other_agent;             // kCollaborative
  PinholeCamera camera;         // rhnbv's gain and frontier's viewpoints
  std::vector<Pose> seed_branch;  // rhnbv: the previous best branch after its executed first edge
  int budget_rounds = 1;        // RRT* and PRM: OmplPlannerOptions::budget_rounds
  std::uint64_t seed = 1;
};

// The planner of `kind` on `map`. The scenic planner draws its samples from `sampler` (the
// agent's SMC particle set), which must then be set; the others ignore it. Map and sampler must
// outlive the planner. Throws std::invalid_argument for settings a planner refuses.
std::unique_ptr<Planner> MakePlanner(PlannerKind kind, const VoxelMap& map, const PoseSampler& sampler,
                                     const PlannerSettings& settings);

}  // namespace scenic
