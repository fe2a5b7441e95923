#include "planning/collaboration.h"

#include <limits>
#include <stdexcept>

#include "geometry/option_check.h"

namespace scenic {
namespace {

// A path competes by its cost; a path that reached its goal always beats one that did not.
bool Better(const PlanResult& a, const PlanResult& b) {
  if (a.Solved() != b.Solved()) return a.Solved();
  return a.cost < b.cost;
}

bool Usable(const PlanResult& r) { return r.status == PlanResult::Status::kReachedGoal || r.status == PlanResult::Status::kPartial; }

Pose NextPose(const PlanResult& path, const Pose& current) { return path.path.size() >= 2 ? path.path[1] : current; }

}  // namespace

void CollaborationOptions::Check() const {
  const OptionCheckFailure fail("CollaborationOptions");
  if (!(min_covisible_share >= 0 && min_covisible_share <= 1)) fail("min_covisible_share", min_covisible_share, "must be in [0, 1]");
  camera.Check();
}

CollaborationDecision PlanJoint(const VoxelMap& map, const std::vector<AgentPlanInput>& agents,
                                const CollaborationOptions& options) {
  if (agents.size() < 2) throw std::invalid_argument("PlanJoint: needs at least two agents");
  options.Check();
  for (const auto& a : agents)
    if (!a.sampler) throw std::invalid_argument("PlanJoint: an agent has no sampler");
  const std::size_t n = agents.size();
  CollaborationDecision decision;
  decision.sfm_paths.resize(n);
  decision.collaborative_paths.assign(n, std::vector<PlanResult>(n));
  decision.formed_covisible.assign(n, std::vector<double>(n, -1.0));
  for (std::size_t i = 0; i < n; ++i) {
    PlanRequest request = options.budget;
    request.start = agents[i].pose;
    request.goal = agents[i].goal;
    ScenicPlannerOptions sfm = options.planner;
    sfm.mode = TreeMode::kSfm;
    sfm.seed = options.planner.seed + 1000 * i;
    decision.sfm_paths[i] = ScenicPlanner(map, agents[i].sampler, sfm).Solve(request);
    for (std::size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      ScenicPlannerOptions collaborative = options.planner;
      collaborative.mode = TreeMode::kCollaborative;
      collaborative.other_agent = agents[j].pose;
      collaborative.seed = options.planner.seed + 1000 * i + j + 1;
      const PlanResult& path = decision.collaborative_paths[i][j] =
          ScenicPlanner(map, agents[i].sampler, collaborative).Solve(request);
      if (Usable(path) && options.min_covisible_share > 0)
        decision.formed_covisible[i][j] = MapCovisibleShare(map, NextPose(path, agents[i].pose), agents[j].pose, options.camera);
    }
  }
  // The cheapest usable path decides (a collaborative one only if the pair it forms can be matched).
  const PlanResult* best = nullptr;
  int best_mover = -1, best_partner = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const PlanResult& sfm = decision.sfm_paths[i];
    if (Usable(sfm) && (!best || Better(sfm, *best))) {
      best = &sfm;
      best_mover = -1;
      best_partner = -1;
    }
    for (std::size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      const PlanResult& c = decision.collaborative_paths[i][j];
      const bool matchable = options.min_covisible_share <= 0 || decision.formed_covisible[i][j] >= options.min_covisible_share;
      if (Usable(c) && matchable && (!best || Better(c, *best))) {
        best = &c;
        best_mover = int(i);
        best_partner = int(j);
      }
    }
  }
  decision.paths.resize(n);
  decision.next_poses.resize(n);
  if (best != nullptr && best_mover >= 0) {
    decision.mode = CollaborationDecision::Mode::kCollaborativeStereo;
    decision.mover = best_mover;
    decision.partner = best_partner;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (int(i) == decision.partner) {
      decision.next_poses[i] = agents[i].pose;  // holds still: the other half of the stereo pair
      continue;
    }
    const PlanResult& path = int(i) == decision.mover ? decision.collaborative_paths[i][std::size_t(decision.partner)]
                                                      : decision.sfm_paths[i];
    decision.paths[i] = path;
    decision.next_poses[i] = Usable(path) ? NextPose(path, agents[i].pose) : agents[i].pose;
  }
  return decision;
}

}  // namespace scenic
