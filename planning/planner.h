// The planner interface shared by the scenic planner and the OMPL baselines (used by the
// experiment and the server), in the spirit of OMPL's Planner: solve, clear, solve again.
#pragma once

#include <string>
#include <vector>

#include "geometry/types.h"
#include "planning/execution.h"

namespace scenic {

struct PlanRequest {
  Pose start;
  Pose goal;
  double goal_tolerance = ExecutionRule{}.step;  // the goal is reached within this PoseDistance (the Delta_q of Algorithm 1)
  // Planner iterations (tree extensions / roadmap growth rounds): the work budget every caller
  // defaults to (MissionOptions::plan_iterations reads it here).
  int max_iterations = 1500;
  double time_budget = 1.0;     // seconds of wall time
};

struct PlanResult {
  enum class Status {
    kReachedGoal,   // path ends within goal_tolerance of the goal
    kPartial,       // budget exhausted: path to the node nearest the goal
    kInvalidStart,  // start not collision-free
    kInvalidGoal,   // goal not collision-free
    kNoPath,        // nothing found (not even a partial path)
  };
  Status status = Status::kNoPath;
  std::vector<Pose> path;  // from the start; every edge collision-free
  double cost = 0;         // the planner's own path cost (eq. 10 sum for scenic, length for OMPL)
  double length = 0;       // sum of position distances along the path (metres)
  int iterations = 0;
  int rounds = 1;          // OMPL planners: rounds of the work budget spent (OmplPlannerOptions::budget_rounds)
  double seconds = 0;
  bool Solved() const { return status == Status::kReachedGoal; }
};
const char* ToString(PlanResult::Status status);

// Thread safety: one Solve at a time per planner object.
class Planner {
 public:
  virtual ~Planner() = default;
  virtual std::string name() const = 0;
  // Plans from request.start to request.goal; never loops forever, never returns a colliding path.
  virtual PlanResult Solve(const PlanRequest& request) = 0;
  // Forgets what previous Solve calls built (trees, roadmaps).
  virtual void Clear() = 0;
  // A goal-directed planner plans to request.goal; an exploration planner (rhnbv, frontier)
  // chooses its own goal, ignores request.goal and ends its path there.
  virtual bool goal_directed() const { return true; }
};

// Sum of position distances between successive poses.
double PathLength(const std::vector<Pose>& path);

}  // namespace scenic
