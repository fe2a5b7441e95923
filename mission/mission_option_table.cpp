#include "mission/mission_option_table.h"

#include <cmath>
#include <limits>

#include "planning/ompl_planners.h"

namespace scenic {
namespace {

std::vector<MissionOptionField> MakeFields() {
  using M = MissionOptions;
  using R = OptionRange;
  return {
      {"resolution", "M", "the map's voxel edge (m)", &M::resolution, R::Closed(0.005, 1), ""},
      {"gamma", "G", "NBV cost of rays into unobserved space (eq. 4)", &M::gamma, R::Closed(0, 1), ""},
      {"lambda_unit", "U", "unit of lambda in eq. 2, m^2 (1: covariances in m^2, the paper's literal reading)",
       &M::lambda_unit, R::Closed(0, 1e6), "0: the squared voxel size"},
      {"look_through", "M", "depth (m) before which the NBV cost's rays look through unobserved space", &M::look_through,
       R::AtLeast(0), "0: the first non-empty voxel"},
      {"gain", "NAME", "the SMC goal's view cost: " + ViewGainNames(), &M::gain, std::nullopt, ""},
      {"alpha", "A", "stereo baseline ratio of eq. 5", &M::alpha, R::Open(0.5, 100), ""},
      {"weight_baseline", "W", "sigma_1 of eq. 9", &M::weight_baseline, R::RightOpen(0, 1e6), ""},
      {"weight_vergence", "W", "sigma_2 of eq. 9", &M::weight_vergence, R::RightOpen(0, 1e6), ""},
      {"weight_intersection", "W", "sigma_3 of eq. 9", &M::weight_intersection, R::RightOpen(0, 1e6), ""},
      {"min_covisible_share", "S", "least share of a collaborative mover's view its partner must be predicted to see",
       &M::min_covisible_share, R::Closed(0, 1), "0: no check"},
      {"never_sit", "on|off", "exclude a goal the agent has reached or sat at for more than 3 iterations, and estimate it again",
       &M::never_sit, std::nullopt, ""},
      {"nearest_tie", "on|off", "of SMC goals of equal cost, the one nearest the agent (off: the first in the particle set)",
       &M::nearest_tie, std::nullopt, ""},
      {"random_tie", "on|off",
       "of SMC goals of equal cost, a new one drawn at random and kept while it ties (off: the first in the particle set)",
       &M::random_tie, std::nullopt, ""},
      {"goal_space", "yaw|se2|se3", "state space of the SMC particles", &M::goal_space, std::nullopt, ""},
      {"plan_space", "yaw|se2|se3", "state space of the planners and the execution rule", &M::plan_space, std::nullopt, ""},
      {"camera_height", "H", "SE(2): the fixed camera height (m)", &M::camera_height, R::Finite(), ""},
      {"particles", "N", "SMC particles per agent", &M::particles, R::Closed(10, 100000), ""},
      {"robot_radius", "R", "radius of each agent's body: navigability and the space cleared around it (m)",
       &M::robot_radius, R::Closed(0, 5), ""},
      {"step", "S", "Delta_q of the planners, their goal tolerance and the execution rule (m)", &M::step, R::LeftOpen(0.01, 5), ""},
      {"max_angle_step", "R", "largest rotation of one executed move (rad)", &M::max_angle_step, R::LeftOpen(0, M_PI), ""},
      {"plan_iterations", "N", "work budget of each planning call (the same seed gives the same path)", &M::plan_iterations,
       R::AtLeast(1), ""},
      {"baseline_budget_rounds", "N", "RRT* and PRM: rounds of plan_iterations while no path reaches the goal",
       &M::baseline_budget_rounds, R::Closed(1, OmplPlannerOptions::kMaxBudgetRounds), ""},
      {"plan_seconds", "T", "wall-time cap of each planning call (a capped call is machine-dependent)", &M::plan_seconds,
       R::LeftOpen(0, 600), ""},
      {"seed", "S", "random seed (the same seed gives the same run)", &M::seed, std::nullopt, ""},
  };
}

}  // namespace

const std::vector<MissionOptionField>& MissionOptionFields() {
  static const std::vector<MissionOptionField> fields = MakeFields();
  return fields;
}

const MissionOptionField* FindMissionOption(const std::string& name) {
  for (const MissionOptionField& f : MissionOptionFields())
    if (f.name == name) return &f;
  return nullptr;
}

double NumericValue(const MissionOptionField& field, const MissionOptions& o) {
  struct Visitor {
    const MissionOptions& o;
    double operator()(double MissionOptions::*m) const { return o.*m; }
    double operator()(int MissionOptions::*m) const { return o.*m; }
    double operator()(std::uint64_t MissionOptions::*m) const { return double(o.*m); }
    double operator()(bool MissionOptions::*) const { return std::numeric_limits<double>::quiet_NaN(); }
    double operator()(StateSpace MissionOptions::*) const { return std::numeric_limits<double>::quiet_NaN(); }
    double operator()(ViewGain MissionOptions::*) const { return std::numeric_limits<double>::quiet_NaN(); }
  };
  return std::visit(Visitor{o}, field.member);
}

}  // namespace scenic
