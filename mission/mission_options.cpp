#include "mission/mission_options.h"

#include <cmath>
#include <string>

#include "geometry/option_check.h"
#include "mission/mission_option_table.h"
#include "planning/ompl_planners.h"

namespace scenic {

void MissionOptions::Check() const {
  const OptionCheckFailure fail("MissionOptions");
  // Every number's range, as declared beside its name and help (mission_option_table.h).
  for (const MissionOptionField& field : MissionOptionFields())
    if (field.range) fail.Range(field.name, NumericValue(field, *this), *field.range, field.note);
  // What the components check of the options they are given: the camera, the cost (look_through
  // with gamma), the body's region and the SMC's (one rule for ties).
  camera.Check();
  Cost().Check();
  Body().Check();
  Smc(0).Check();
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
  o.random_tie = random_tie;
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
