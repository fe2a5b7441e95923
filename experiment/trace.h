// The trace of the active loop: one row per agent and iteration (iterations.csv), so that a flat
// stretch of the coverage curve can be read as one of its causes: no better goal is known (the
// particles do not reach the unknown), the goal is known but not reached (the planner, the known
// free space), the goal is reached but its view brings nothing new (the cost's prediction is
// wrong, or the pair fails), the agents undo each other, or the collaboration chose a pair that
// cannot be matched (pairs.csv: its co-visible share and the stereo cost that priced it).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "geometry/types.h"
#include "planning/smc_goal.h"
#include "raycast/nbv_cost.h"

namespace scenic {

// The shares of a view's rays by what they meet first (they sum to 1 for a non-empty view).
struct RayShares {
  double unobserved = 0;  // a frontier voxel: unobserved space next to free space
  double occupied = 0;    // known geometry
  double none = 0;        // nothing within the camera's range, or out of the map
};
RayShares ShareOfRays(std::span<const RayResult> rays);

// The median distance from `origin` to the centres of the voxels that the rays of `kind` meet first
// (a map of voxel edge `resolution`; within half a voxel diagonal of the true hit distance), the
// lower middle of an even count; -1 when no ray meets one. For the goal view's unobserved rays it
// tells a view into unexplored space (metres away) from one whose rays leave the known free space
// at once (a hole the carving left next to the camera).
double MedianHitDistance(std::span<const RayResult> rays, HitKind kind, const Eigen::Vector3d& origin, double resolution);

// The best (lowest), median and worst C_view of a particle set (all 0 when empty). The median of
// an even count is the lower middle value: every number written is a cost some particle has.
struct CostSummary {
  double best = 0, median = 0, worst = 0;
};
CostSummary SummariseCosts(std::span<const Particle> particles);

struct AgentIterationTrace {
  int iteration = 0;
  int agent = 0;
  int pairs_before = 0;        // pairs of the run when the iteration began
  std::string smc_status;      // ok, or why the SMC found no goal
  Pose pose;                   // the agent's pose when the iteration began
  bool has_goal = false;
  Pose goal;
  double goal_cost = 0;        // C_view of the goal (or 1 - gain)
  CostSummary particles;
  std::size_t from_kept = 0, from_resampled = 0, from_uniform = 0;  // |I_p|, |I_q|, |I_u|
  double known_free_m3 = 0;    // the map's empty volume
  double reachable_m3 = 0;     // the part the agent's body can reach
  RayShares goal_rays;         // what the goal view's rays meet (the paper's ray grid)
  double goal_unobserved_depth = -1;  // MedianHitDistance of its unobserved rays, m (-1: none)
  double goal_distance = 0;    // from the agent to its goal, m
  double goal_shift = 0;       // from the agent's previous goal, m (0 on its first)
  double goal_turn_deg = 0;    // rotation from the agent's previous goal
  std::size_t goals_excluded = 0;  // views excluded from its goals so far (the never-sit rule)
  std::string mode;            // sfm or stereo (scenic), sfm otherwise
  std::string role;            // independent, mover or partner
  std::string plan;            // the planner's status for this agent's path (or why it holds still)
  double path_cost = 0;        // that path's cost (eq. 10 for scenic; length for OMPL)
  double predicted_covisible = -1;  // mover: the map's prediction of the pair's shared view (-1: none)
  double move_m = 0, move_deg = 0;  // the executed move after snapping
  int new_pairs = 0;           // pairs this agent's move made
  double new_coverage = 0;     // ground-truth share those pairs were the first to cover
};

// Free text as one CSV field of the experiment's files (never quoted): its commas, quotes and
// line breaks replaced by ';'.
std::string CsvField(std::string text);

// iterations.csv: the header line and one row (both end in a newline), with the planner's label
// and gamma in front.
std::string IterationCsvHeader();
std::string IterationCsvRow(const std::string& planner, double gamma, const AgentIterationTrace& t);

}  // namespace scenic
