// The experiment's loop over the mission: one iteration is the SMC goals of every agent, one
// proposal per planner, the execution rule, snapping to the dataset, and the new pairs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <optional>
#include <random>
#include <stdexcept>

#include "experiment/run.h"
#include "experiment/trace.h"
#include "planning/state_space.h"

namespace scenic {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

bool Moved(const Pose& a, const Pose& b) {
  return (a.position - b.position).norm() > 1e-6 || a.rotation.angularDistance(b.rotation) > 1e-6;
}

// What a planner proposes for one iteration: the first pose of each agent's path, and for a
// collaborative decision the agent that moves and the partner that holds still.
struct Proposal {
  std::vector<std::optional<Pose>> first;
  std::vector<std::optional<Pose>> goals;  // exploration planners: the goal each chose (else the SMC's)
  std::vector<std::string> why_still;  // per agent: why it would not move
  std::vector<std::string> plan;       // per agent: the status of the path it follows (the trace)
  std::vector<double> path_cost;       // and that path's cost
  double predicted_covisible = -1;     // a collaborative pair: the map's prediction of its overlap
  int mover = -1, partner = -1;
  explicit Proposal(std::size_t agents)
      : first(agents), goals(agents), why_still(agents, "the planner's first pose is its current pose"),
        plan(agents, "-"), path_cost(agents, 0.0) {}
};

// Scenic: the joint decision of section 3.3.2 (independent SfM trees or a collaborative pair).
Proposal ProposeScenic(Run* run, const std::vector<Pose>& goals) {
  Mission& mission = run->mission;
  Proposal proposal(mission.agents());
  const std::optional<CollaborationDecision> decision = mission.PlanJoint(run->options.mission.plan_seconds, goals);
  if (!decision) {  // an agent's SMC found no free space yet: nobody moves this iteration
    proposal.why_still.assign(mission.agents(), "an agent has no SMC particles to plan with");
    return proposal;
  }
  for (std::size_t i = 0; i < mission.agents(); ++i) {
    if (Moved(decision->next_poses[i], mission.AgentPose(int(i)))) proposal.first[i] = decision->next_poses[i];
    const PlanResult& sfm = decision->sfm_paths[i];
    const PlanResult& followed = int(i) == decision->partner ? sfm : decision->paths[i];
    proposal.plan[i] = int(i) == decision->partner ? "holds" : ToString(followed.status);
    proposal.path_cost[i] = followed.cost;
    if (sfm.seconds >= run->options.mission.plan_seconds) ++run->time_capped_plans;
    if (!sfm.Solved() && sfm.status != PlanResult::Status::kPartial)
      proposal.why_still[i] = std::string("its SfM plan: ") + ToString(sfm.status);
  }
  proposal.mover = decision->mover;
  proposal.partner = decision->partner;
  if (decision->mover >= 0)
    proposal.predicted_covisible = decision->formed_covisible[std::size_t(decision->mover)][std::size_t(decision->partner)];
  run->mode = decision->mode == CollaborationDecision::Mode::kCollaborativeStereo ? "stereo" : "sfm";
  return proposal;
}

// A path planner of the registry per agent: RRT* and PRM to the agent's SMC goal; an exploration
// planner (rhnbv, frontier) to the goal it chooses itself, which the execution rule then uses.
Proposal ProposePaths(Run* run, PlannerKind kind, const std::vector<Pose>& goals) {
  Mission& mission = run->mission;
  const bool explores = IsExplorationPlanner(kind);
  Proposal proposal(mission.agents());
  for (std::size_t i = 0; i < mission.agents(); ++i) {
    PathQuery query;
    query.agent = int(i);
    query.planner = kind;
    if (!explores) query.goal = goals[i];
    query.seconds = run->options.mission.plan_seconds;
    const PlanResult result = *mission.Path(query);  // a goal is given or chosen: always a result
    if (result.seconds >= run->options.mission.plan_seconds) ++run->time_capped_plans;
    proposal.plan[i] = ToString(result.status);
    proposal.path_cost[i] = result.cost;
    if (result.path.size() < 2) {
      proposal.why_still[i] = std::string("its plan: ") + ToString(result.status);
      continue;
    }
    proposal.first[i] = result.path[1];
    if (explores) proposal.goals[i] = result.path.back();
  }
  run->mode = "sfm";
  return proposal;
}

// nbv-direct: straight to each agent's NBV, whatever lies between (no path, no stereo cost).
// random: a random reachable pose one step away (the agent's own SMC set gives reachability).
Proposal ProposeBaseline(Run* run, const std::vector<Pose>& goals, int iteration) {
  const Mission& mission = run->mission;
  Proposal proposal(mission.agents());
  for (std::size_t i = 0; i < mission.agents(); ++i) {
    if (run->planner == "nbv-direct") {
      proposal.first[i] = goals[i];
      continue;
    }
    std::mt19937_64 rng(run->options.mission.seed + 7919 * std::uint64_t(iteration) + i);
    for (int attempt = 0; attempt < 50; ++attempt) {
      const Pose candidate = PerturbPose(mission.options().PlanSpace(), mission.AgentPose(int(i)),
                                         run->options.mission.step / std::sqrt(3.0), 0.5, 0.1, &rng);
      if (mission.estimator(int(i)).Reachable(candidate.position)) {
        proposal.first[i] = candidate;
        break;
      }
    }
  }
  run->mode = "sfm";
  return proposal;
}

Proposal Propose(Run* run, const std::vector<Pose>& goals, int iteration) {
  const std::optional<PlannerKind> kind = ParsePlannerKind(run->planner);
  if (kind == PlannerKind::kScenic) return ProposeScenic(run, goals);
  if (kind) return ProposePaths(run, *kind, goals);
  return ProposeBaseline(run, goals, iteration);
}

// The trace's record of an agent's SMC iteration: its goal, the particle set, the volumes, what
// the goal view would see.
void TraceGoal(const Mission& mission, int agent, const GoalUpdate& update, double known_free_m3,
               AgentIterationTrace* trace) {
  const double voxel = std::pow(mission.options().resolution, 3);
  trace->smc_status = update.iterated ? ToString(update.report.status) : "not_iterated";
  trace->particles = SummariseCosts(mission.estimator(agent).particles());
  trace->from_kept = update.report.kept_best;
  trace->from_resampled = update.report.resampled;
  trace->from_uniform = update.report.uniform;
  trace->known_free_m3 = known_free_m3;
  trace->reachable_m3 = double(update.report.reachable_voxels) * voxel;
  trace->goals_excluded = mission.estimator(agent).excluded_views();
  if (!update.goal || update.report.status != SmcIterationReport::Status::kOk) return;
  trace->has_goal = true;
  trace->goal = update.goal->pose;
  trace->goal_cost = update.goal->cost;
  const std::vector<RayResult> rays = mission.CastView(trace->goal);
  trace->goal_rays = ShareOfRays(rays);
  trace->goal_unobserved_depth = MedianHitDistance(rays, HitKind::kFrontier, trace->goal.position, mission.options().resolution);
  trace->goal_distance = (trace->goal.position - trace->pose.position).norm();
}

// Every agent's SMC iteration; the goals (an agent without one keeps its pose as its goal).
std::vector<Pose> Goals(Run* run, std::vector<AgentIterationTrace>* traces) {
  Mission& mission = run->mission;
  std::vector<Pose> goals;
  run->spread = 0;
  const std::optional<PlannerKind> kind = ParsePlannerKind(run->planner);
  const double known_free_m3 = double(mission.map().NumEmpty()) * std::pow(mission.options().resolution, 3);
  if (kind && IsExplorationPlanner(*kind)) {  // they choose their own goals: no SMC
    for (std::size_t i = 0; i < mission.agents(); ++i) {
      goals.push_back(mission.AgentPose(int(i)));
      (*traces)[i].smc_status = "own_goal";
      (*traces)[i].known_free_m3 = known_free_m3;
    }
    return goals;
  }
  for (std::size_t i = 0; i < mission.agents(); ++i) {
    const GoalUpdate update = mission.Goal(int(i), true);
    goals.push_back(update.goal && update.report.status == SmcIterationReport::Status::kOk ? update.goal->pose
                                                                                           : mission.AgentPose(int(i)));
    run->spread += update.report.spread / double(mission.agents());
    TraceGoal(mission, int(i), update, known_free_m3, &(*traces)[i]);
  }
  return goals;
}

// The execution rule for every agent that moves (a collaborative partner holds still), then
// snapping to the dataset.
std::vector<Pose> Execute(Run* run, const Proposal& proposal, const std::vector<Pose>& goals) {
  const Mission& mission = run->mission;
  std::vector<Pose> next;
  for (std::size_t i = 0; i < mission.agents(); ++i) {
    const Pose current = mission.AgentPose(int(i));
    const bool holds = int(i) == proposal.partner || (proposal.mover >= 0 && int(i) != proposal.mover);
    const Pose& goal = proposal.goals[i] ? *proposal.goals[i] : goals[i];
    next.push_back(holds ? current : mission.ExecutedMove(int(i), proposal.first[i], goal));
  }
  if (!run->options.snap_to_dataset) return next;
  for (std::size_t i = 0; i < next.size(); ++i) {
    const Pose current = mission.AgentPose(int(i));
    // A planned move never snaps back onto the agent's own pose: planning again from the same
    // state gives the same step, and the agent would never move again.
    if (!Moved(next[i], current)) continue;
    const Pose planned = next[i];
    next[i] = SnapToDataset(run->world.dataset, planned, run->options.snap_rotation_weight, &current);
    run->snap_position.push_back((next[i].position - planned.position).norm());
    run->snap_rotation.push_back(next[i].rotation.angularDistance(planned.rotation));
  }
  return next;
}

// The new pairs: the collaborative mover with its partner, or each moving agent with its own
// previous view. Each agent's trace gets the pairs its move made and their new coverage.
void TakePairs(Run* run, const Proposal& proposal, const std::vector<Pose>& next, std::vector<AgentIterationTrace>* traces) {
  Mission& mission = run->mission;
  if (proposal.mover >= 0) {
    const int m = proposal.mover, p = proposal.partner;
    if ((next[std::size_t(m)].position - mission.AgentPose(m).position).norm() > 1e-6) {
      run->Move(m, next[std::size_t(m)]);
      (*traces)[std::size_t(m)].new_coverage += run->Reconstruct(mission.AgentPose(m), mission.AgentPose(p), "stereo");
      ++(*traces)[std::size_t(m)].new_pairs;
    }
    return;
  }
  for (std::size_t i = 0; i < mission.agents() && run->pairs < run->options.pairs; ++i) {
    const Pose from = mission.AgentPose(int(i));
    if ((next[i].position - from.position).norm() < 1e-6) continue;
    run->Move(int(i), next[i]);
    (*traces)[i].new_coverage += run->Reconstruct(from, next[i], "sfm");
    ++(*traces)[i].new_pairs;
  }
}

// The trace's record of what the planner and the execution rule made of the goal.
void TraceMove(const Run& run, const Proposal& proposal, const std::vector<Pose>& next, std::vector<AgentIterationTrace>* traces) {
  for (std::size_t i = 0; i < traces->size(); ++i) {
    AgentIterationTrace& t = (*traces)[i];
    t.mode = run.mode;
    t.role = proposal.mover < 0 ? "independent" : int(i) == proposal.mover ? "mover" : int(i) == proposal.partner ? "partner" : "independent";
    t.plan = proposal.plan[i] != "-" ? proposal.plan[i] : proposal.why_still[i];
    t.path_cost = proposal.path_cost[i];
    if (int(i) == proposal.mover) t.predicted_covisible = proposal.predicted_covisible;
    t.move_m = (next[i].position - t.pose.position).norm();
    t.move_deg = next[i].rotation.angularDistance(t.pose.rotation) * 180 / M_PI;
  }
}

// Starts each agent's record of iteration `iteration`.
std::vector<AgentIterationTrace> BeginTraces(const Run& run, int iteration) {
  std::vector<AgentIterationTrace> traces(run.mission.agents());
  for (std::size_t i = 0; i < traces.size(); ++i) {
    traces[i].iteration = iteration;
    traces[i].agent = int(i);
    traces[i].pairs_before = run.pairs;
    traces[i].pose = run.mission.AgentPose(int(i));
  }
  return traces;
}

// Ends them: the shift of each goal from the agent's last one; the rows of iterations.csv.
void EndTraces(Run* run, std::vector<AgentIterationTrace>* traces, std::vector<std::optional<Pose>>* last_goals) {
  for (std::size_t i = 0; i < traces->size(); ++i) {
    AgentIterationTrace& t = (*traces)[i];
    std::optional<Pose>& last = (*last_goals)[i];
    if (t.has_goal && last) {
      t.goal_shift = (t.goal.position - last->position).norm();
      t.goal_turn_deg = t.goal.rotation.angularDistance(last->rotation) * 180 / M_PI;
    }
    if (t.has_goal) last = t.goal;
    ++run->plan_statuses[t.plan];
    run->iteration_log << IterationCsvRow(run->label, run->gamma, t);
  }
}

void ReportStall(const Run& run, const std::vector<std::string>& last_still) {
  std::cerr << "[experiment] " << run.label << ": stopped after " << run.pairs
            << " pairs: no agent moved in 5 iterations (last:";
  for (std::size_t i = 0; i < last_still.size(); ++i) std::cerr << " agent " << i << ": " << last_still[i] << ";";
  std::cerr << ")\n";
}

// The index of the first dataset pose after `i` along the route at least `baseline` from it, if
// it comes before the route jumps (a gap over 0.6 m: the route skipped through furniture or moved
// to its next sweep). The batch baseline's pairs follow this rule.
std::optional<std::size_t> PairPartner(const std::vector<Pose>& dataset, std::size_t i, double baseline) {
  for (std::size_t j = i + 1; j < dataset.size(); ++j) {
    const double d = (dataset[j].position - dataset[i].position).norm();
    if ((dataset[j].position - dataset[j - 1].position).norm() > 0.6) return std::nullopt;
    if (d >= baseline) return j;
  }
  return std::nullopt;
}

}  // namespace

std::vector<Pose> InitialPoses(const World& world, int agents) {
  const std::size_t first = CentralPose(world.region, world.dataset);
  std::vector<Pose> poses = {world.dataset[first]};
  for (std::size_t i = first + 1; int(poses.size()) < agents; ++i) {
    const Pose& candidate = world.dataset[i % world.dataset.size()];
    if (i % world.dataset.size() == first) throw std::runtime_error("the dataset has no pose 0.25 m from the start");
    if ((candidate.position - poses.back().position).norm() >= 0.25) poses.push_back(candidate);
  }
  return poses;
}

void RunActive(Run* run) {
  const ExperimentOptions& options = run->options;
  run->Reconstruct(run->mission.AgentPose(0), run->mission.AgentPose(1), "initial");
  run->ClearFootprints();
  int stalls = 0, iteration = 0;
  std::vector<std::string> last_still;
  std::vector<std::optional<Pose>> last_goals(run->mission.agents());
  while (run->pairs < options.pairs && stalls < 5) {
    ++iteration;
    const Clock::time_point iteration_start = Clock::now();
    std::vector<AgentIterationTrace> traces = BeginTraces(*run, iteration);
    Clock::time_point t0 = Clock::now();
    const std::vector<Pose> goals = Goals(run, &traces);
    run->smc_seconds += Seconds(t0);
    if (std::find(options.particle_snapshots.begin(), options.particle_snapshots.end(), iteration) !=
        options.particle_snapshots.end())
      run->WriteParticles(iteration);
    t0 = Clock::now();
    const Proposal proposal = Propose(run, goals, iteration);
    const std::vector<Pose> next = Execute(run, proposal, goals);
    run->plan_seconds += Seconds(t0);
    last_still = proposal.why_still;
    TraceMove(*run, proposal, next, &traces);
    const int before = run->pairs;
    TakePairs(run, proposal, next, &traces);
    EndTraces(run, &traces, &last_goals);
    run->ClearFootprints();  // after the new pairs' outliers
    LogTiming(run, iteration, Seconds(iteration_start));
    stalls = run->pairs == before ? stalls + 1 : 0;
  }
  if (stalls >= 5) {
    ReportStall(*run, last_still);
    run->stop_reason = "stalled";
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
  run->WriteParticles(iteration);
}

std::vector<std::pair<std::size_t, std::size_t>> BatchPairs(const World& world, int batch_pairs) {
  const std::vector<Pose>& d = world.dataset;
  std::vector<std::pair<std::size_t, std::size_t>> chosen;
  const double stride = double(d.size() - 1) / batch_pairs;
  for (int k = 0; k < batch_pairs; ++k) {
    const std::size_t i = std::size_t(std::lround(k * stride));
    if (const auto j = PairPartner(d, i, 0.25)) chosen.emplace_back(i, *j);
  }
  if (chosen.empty()) throw std::runtime_error("batch: the dataset has no pair 0.25 m apart");
  return chosen;
}

void RunBatch(Run* run) {
  const std::vector<Pose>& d = run->world.dataset;
  const std::vector<std::pair<std::size_t, std::size_t>> chosen = BatchPairs(run->world, run->options.batch_pairs);
  run->target_pairs = int(chosen.size());
  run->mission.SetAgentPose(0, d[chosen[0].first]);
  run->trajectories.assign(1, {d[chosen[0].first]});
  run->ClearFootprints();
  for (const auto& [i, j] : chosen) {
    if (i != chosen[0].first) run->Move(0, d[i]);
    run->Move(0, d[j]);
    run->Reconstruct(d[i], d[j], kBatchPlanner);
  }
  if (run->rows.empty() || run->rows.back().pairs != run->pairs) run->Measure();
}

}  // namespace scenic
