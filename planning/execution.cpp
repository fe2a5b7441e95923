#include "planning/execution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "geometry/option_check.h"

namespace scenic {

void ExecutionRule::Check() const {
  const OptionCheckFailure fail("ExecutionRule");
  if (!(step > 0) || !std::isfinite(step)) fail("step", step, "must be finite and positive");
  if (!(max_angle_step > 0) || !std::isfinite(max_angle_step)) fail("max_angle_step", max_angle_step, "must be finite and positive");
}

Pose ClampMove(const StateSpaceOptions& space, const Pose& current, const Pose& target, const ExecutionRule& rule) {
  rule.Check();
  const double distance = (target.position - current.position).norm();
  const double angle = current.rotation.angularDistance(target.rotation);
  double t = 1.0;
  if (distance > rule.step) t = std::min(t, rule.step / distance);
  if (angle > rule.max_angle_step) t = std::min(t, rule.max_angle_step / angle);
  return t < 1.0 ? InterpolatePose(space, current, target, t) : target;
}

Pose ExecutedMove(const StateSpaceOptions& space, const Pose& current, const std::optional<Pose>& first_path_pose,
                  const Pose& goal, bool goal_motion_free, const ExecutionRule& rule) {
  rule.Check();
  if (goal_motion_free && (goal.position - current.position).norm() <= rule.step) return goal;
  if (!first_path_pose) return current;
  return ClampMove(space, current, *first_path_pose, rule);
}

}  // namespace scenic
