#include "mission/mission_options.h"

#include <cmath>
#include <string>

#include "geometry/option_check.h"
#include "planning/ompl_planners.h"

namespace scenic {

void MissionOptions::Check() const {
  const OptionCheckFailure fail("MissionOptions");
  if (!(resolution >= 0.005 && resolution <= 1.0)) fail("resolution", resolution, "must be in [0.005, 1] m");
  camera.Check();
  if (!(gamma >= 0 && gamma <= 1)) fail("gamma", gamma, "must be in [0, 1]");
  if (baseline_budget_rounds < 1 || baseline_budget_rounds > OmplPlannerOptions::kMaxBudgetRounds)
    fail("baseline_budget_rounds", baseline_budget_rounds, ("must be in [1, " + std::to_string(OmplPlannerOptions::kMaxBudgetRounds) + "]").c_str());
  Cost().Check();  // look_through (and gamma) as the cost evaluator takes them
  if (!(lambda_unit >= 0 && lambda_unit <= 1e6)) fail("lambda_unit", lambda_unit, "must be in [0, 1e6] m^2 (0: the squared voxel size)");
  if (!(alpha > 0.5 && alpha < 100)) fail("alpha", alpha, "must be in (0.5, 100)");
  for (double w : {weight_baseline, weight_vergence, weight_intersection})
    if (!(w >= 0 && w < 1e6)) fail("weight_*", w, "must be finite and >= 0");
  if (!(min_covisible_share >= 0 && min_covisible_share <= 1))
    fail("min_covisible_share", min_covisible_share, "must be in [0, 1] (0: no check)");
  if (!std::isfinite(camera_height)) fail("camera_height", camera_height, "must be finite");
  if (particles < 10 || particles > 100000) fail("particles", particles, "must be in [10, 100000]");
  if (!(robot_radius >= 0 && robot_radius <= 5)) fail("robot_radius", robot_radius, "must be in [0, 5] m");
  Body().Check();  // the region
  if (!(step > 0.01 && step <= 5)) fail("step", step, "must be in (0.01, 5] m");
  if (!(max_angle_step > 0 && max_angle_step <= M_PI)) fail("max_angle_step", max_angle_step, "must be in (0, pi]");
  if (plan_iterations < 1) fail("plan_iterations", plan_iterations, "must be >= 1");
  if (!(plan_seconds > 0 && plan_seconds <= 600)) fail("plan_seconds", plan_seconds, "must be in (0, 600]");
}

VoxelMapOptions MissionOptions::Map() const {
  VoxelMapOptions o;
  o.resolution = resolution;
  return o;
}

NbvCostOptions MissionOptions::Cost() const {
  NbvCostOptions o;
  o.gamma = gamma;
  o.look_through = look_through;
  return o;
}

MapSceneOptions MissionOptions::Scene() const {
  MapSceneOptions o;
  o.lambda_unit = lambda_unit;
  return o;
}

StereoCostOptions MissionOptions::Stereo() const {
  StereoCostOptions o;
  o.alpha = alpha;
  o.sigma_baseline = weight_baseline;
  o.sigma_vergence = weight_vergence;
  o.sigma_intersection = weight_intersection;
  return o;
}

ExplorationGainOptions MissionOptions::Gain() const {
  ExplorationGainOptions o;
  o.gain = gain;
  o.rays.range = camera.far - camera.near;  // as far as the paper's cost looks
  return o;
}

NavigabilityOptions MissionOptions::Body() const {
  NavigabilityOptions o;
  o.robot_radius = robot_radius;
  o.region = region;
  return o;
}

StateSpaceOptions MissionOptions::GoalSpace() const {
  StateSpaceOptions o;
  o.space = goal_space;
  o.se2_height = camera_height;
  return o;
}

StateSpaceOptions MissionOptions::PlanSpace() const {
  StateSpaceOptions o;
  o.space = plan_space;
  o.se2_height = camera_height;
  return o;
}

SmcOptions MissionOptions::Smc(int agent) const {
  SmcOptions o;
  o.particles = particles;
  o.nearest_tie = nearest_tie;
  o.state_space = GoalSpace();
  o.navigability = Body();
  o.seed = seed + 17 * std::uint64_t(agent);
  return o;
}

PlannerSettings MissionOptions::Planner(PlannerKind kind, int round, int agent) const {
  PlannerSettings s;
  s.state_space = PlanSpace();
  s.navigability = Body();
  s.step = step;
  s.max_angle_step = max_angle_step;
  s.budget_rounds = baseline_budget_rounds;
  s.stereo = Stereo();
  s.camera = camera;
  s.seed = kind == PlannerKind::kScenic
               ? seed + std::uint64_t(round)
               : seed * 1000003 + std::uint64_t(round) * 31 + 1 + 7 * (std::uint64_t(agent) + 1);
  return s;
}

CollaborationOptions MissionOptions::Collaboration(int round, double seconds_per_tree) const {
  const PlannerSettings s = Planner(PlannerKind::kScenic, round, 0);
  CollaborationOptions o;
  o.planner.step = s.step;
  o.planner.max_angle_step = s.max_angle_step;
  o.planner.state_space = s.state_space;
  o.planner.stereo = s.stereo;
  o.planner.navigability = s.navigability;
  o.planner.seed = s.seed;
  o.budget = Budget(seconds_per_tree);
  o.min_covisible_share = min_covisible_share;
  o.camera = camera;
  return o;
}

PlanRequest MissionOptions::Budget(double seconds) const {
  PlanRequest r;
  r.goal_tolerance = step;
  r.max_iterations = plan_iterations;
  r.time_budget = std::min(seconds, plan_seconds);
  return r;
}

ExecutionRule MissionOptions::Execution() const {
  ExecutionRule r;
  r.step = step;
  r.max_angle_step = max_angle_step;
  return r;
}

}  // namespace scenic
