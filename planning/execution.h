// One execution rule for every planner (design.md: "every planner executes its path by the same
// rule, the first pose, clamped alike"). Only the first pose of a path is used before re-planning
// (section 3.3.3); how far an agent may move in one step is a property of the agent, not of the
// planner, so the scenic tree's long choose-parent edges and PRM's long roadmap edges are clamped
// exactly as RRT*'s range-limited ones.
#pragma once

#include <optional>

#include "geometry/types.h"
#include "planning/state_space.h"

namespace scenic {

struct ExecutionRule {
  double step = 0.3;            // Delta_q: the largest position change of one move (m)
  double max_angle_step = 0.5;  // the largest rotation of one move (rad)
  void Check() const;           // throws std::invalid_argument naming the field
};

// The pose a fraction of the way from `current` to `target` that moves at most rule.step in
// position and rule.max_angle_step in rotation (the larger of the two limits' fractions decides),
// re-projected onto the state space; `target` itself when it is within both.
Pose ClampMove(const StateSpaceOptions& space, const Pose& current, const Pose& target, const ExecutionRule& rule);

// The move an agent executes: when its goal (the NBV it chose) is within rule.step in position and
// the straight motion there is free (`goal_motion_free`), the goal itself, so that the chosen view
// is taken (its rotation is not clamped: a camera may turn on the spot); otherwise the first pose
// after the start of its path, clamped by ClampMove; without a path (nullopt), `current`.
Pose ExecutedMove(const StateSpaceOptions& space, const Pose& current, const std::optional<Pose>& first_path_pose,
                  const Pose& goal, bool goal_motion_free, const ExecutionRule& rule);

}  // namespace scenic
