#include "planning/planner.h"

namespace scenic {

const char* ToString(PlanResult::Status status) {
  switch (status) {
    case PlanResult::Status::kReachedGoal: return "reached_goal";
    case PlanResult::Status::kPartial: return "partial";
    case PlanResult::Status::kInvalidStart: return "invalid_start";
    case PlanResult::Status::kInvalidGoal: return "invalid_goal";
    case PlanResult::Status::kNoPath: return "no_path";
  }
  return "?";
}

double PathLength(const std::vector<Pose>& path) {
  double length = 0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i].position - path[i - 1].position).norm();
  return length;
}

}  // namespace scenic
