// The baselines of section 4.1.3: OMPL's RRT* and PRM minimising path length, given the same goal,
// the same collision checker (Navigability) and the same state spaces as the scenic planner.
#pragma once

#include <memory>
#include <string>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/planner.h"
#include "planning/state_space.h"
#include "planning/execution.h"

namespace scenic {

struct OmplPlannerOptions {
  enum class Algorithm { kRrtStar, kPrm };
  Algorithm algorithm = Algorithm::kRrtStar;
  bool stop_at_first_solution = true;  // else plan until the time / iteration budget
  double range = ExecutionRule{}.step;  // RRT*: the longest extension (OMPL's "range", Delta_q), metres
  double rotation_weight = 0.2;        // weight of the yaw (SO(2)) or rotation component of distances
  StateSpaceOptions state_space;
  NavigabilityOptions navigability;
  // Seeds this planner's samplers (and RRT*'s goal bias): its paths depend on the seed, the map and the
  // request only, not on what the process planned before. PRM grows its roadmap by a fixed amount
  // of work per query check in the calling thread (OMPL's own PRM::solve races a checking thread).
  std::uint64_t seed = 1;
  // Rounds of the request's work budget (max_iterations) while no path reaches the goal: each
  // further round goes on from the roadmap or tree of the last (OMPL keeps them across solve
  // calls), so a goal in the known free space gets the work it needs, counted by work (the same
  // seed gives the same path), within the request's one time budget. 1: a single round.
  int budget_rounds = 1;
  static constexpr int kMaxBudgetRounds = 1000;
  void Check() const;
};

// Thread safety: one Solve at a time, and OMPL's RNG seed is process-wide.
class OmplPlanner : public Planner {
 public:
  OmplPlanner(const VoxelMap& map, const OmplPlannerOptions& options = {});
  ~OmplPlanner() override;
  std::string name() const override;
  PlanResult Solve(const PlanRequest& request) override;
  void Clear() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scenic
