// One place for each default: every option struct that carries Delta_q, the largest rotation, the
// robot radius, the work budget, the wall-time cap or the particle count starts from the same value
// as the struct below it that owns it (planning/execution.h, planning/planner.h,
// geometry/navigability.h, planning/smc_goal.h, mission/mission_options.h). A default stated twice
// and then changed in one place fails here.
#include <gtest/gtest.h>

#include "experiment/dataset.h"
#include "experiment/experiment.h"
#include "experiment/run.h"
#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/navigability.h"
#include "mission/mission_options.h"
#include "planning/execution.h"
#include "planning/frontier_planner.h"
#include "planning/ompl_planners.h"
#include "planning/planner.h"
#include "planning/planner_registry.h"
#include "planning/scenic_planner.h"
#include "planning/smc_goal.h"
#include "planning/state_space.h"
#include "raycast/map_scene.h"
#include "raycast/visibility.h"

namespace scenic {
namespace {

TEST(DefaultsTest, DeltaQIsOneValueEverywhere) {
  const double dq = ExecutionRule{}.step;
  EXPECT_EQ(dq, 0.3);  // the paper's value (section 4.1.1)
  for (double carried : {PlanRequest{}.goal_tolerance, PlannerSettings{}.step, ScenicPlannerOptions{}.step,
                         OmplPlannerOptions{}.range, FrontierOptions{}.range, MissionOptions{}.step})
    EXPECT_EQ(carried, dq);
  EXPECT_EQ(MissionOptions{}.Execution().step, dq);
}

// The experiment holds the mission it flies instead of mirroring its fields: a run's mission is
// the experiment's with only the camera and gamma set, so no mission default can be stated twice.
TEST(DefaultsTest, TheExperimentFliesItsOwnMissionOptions) {
  ExperimentOptions o;
  o.mission.particles = 321;
  o.mission.look_through = 0.4;
  o.mission.camera_height = 0.8;
  PinholeCamera camera;
  camera.far = 6;
  const MissionOptions m = MissionFor(o, camera, 0.3);
  EXPECT_EQ(m.particles, 321);
  EXPECT_EQ(m.look_through, 0.4);
  EXPECT_EQ(m.camera_height, 0.8);
  EXPECT_EQ(m.GoalSpace().se2_height, 0.8);
  EXPECT_EQ(m.camera.far, 6);
  EXPECT_EQ(m.gamma, 0.3);
}

TEST(DefaultsTest, RotationStepRadiusBudgetCapAndParticlesAreOneValueEverywhere) {
  const double angle = ExecutionRule{}.max_angle_step;
  for (double carried : {PlannerSettings{}.max_angle_step, ScenicPlannerOptions{}.max_angle_step,
                         MissionOptions{}.max_angle_step})
    EXPECT_EQ(carried, angle);
  EXPECT_EQ(MissionOptions{}.robot_radius, NavigabilityOptions{}.robot_radius);
  EXPECT_EQ(MissionOptions{}.plan_iterations, PlanRequest{}.max_iterations);
  EXPECT_EQ(PlanRequest{}.max_iterations, 1500);
  EXPECT_EQ(MissionOptions{}.particles, SmcOptions{}.particles);
  EXPECT_EQ(MissionOptions{}.nearest_tie, SmcOptions{}.nearest_tie);
  EXPECT_EQ(MissionOptions{}.random_tie, SmcOptions{}.random_tie);
  EXPECT_EQ(MissionOptions{}.camera_height, StateSpaceOptions{}.se2_height);
  EXPECT_EQ(MissionOptions{}.min_covisible_share, CollaborationOptions{}.min_covisible_share);
}

// One wording for every options struct's failure (geometry/option_check.h): "<Struct>.<field>
// <rule>, got <value>", so a user reads which field broke which rule and what they gave.
template <typename Options, typename Break>
std::string CheckMessage(Break breaks) {
  Options o;
  breaks(&o);
  try {
    o.Check();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(DefaultsTest, EveryCheckNamesTheStructTheFieldAndTheValue) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {CheckMessage<ExperimentOptions>([](ExperimentOptions* o) { o->pairs = 1; }), "ExperimentOptions.pairs must be >= 2, got 1"},
      {CheckMessage<ExperimentOptions>([](ExperimentOptions* o) { o->planners = {"scenic", "astar"}; }),
       "ExperimentOptions.planners must each be one of "},
      // A mission field of the experiment is checked where it is declared, and named so.
      {CheckMessage<ExperimentOptions>([](ExperimentOptions* o) { o->mission.particles = 5; }),
       "MissionOptions.particles must be in [10, 100000], got 5"},
      {CheckMessage<DatasetOptions>([](DatasetOptions* o) { o->lane_spacing = -1; }), "DatasetOptions.lane_spacing must be finite and positive, got -1"},
      {CheckMessage<NavigabilityOptions>([](NavigabilityOptions* o) { o->region = AlignedBox{{0, 0, 0}, {1, -1, 1}}; }),
       "NavigabilityOptions.region must be finite with min < max on every axis, got 0,0,0,1,-1,1"},
      {CheckMessage<ExecutionRule>([](ExecutionRule* o) { o->step = 0; }), "ExecutionRule.step must be finite and positive, got 0"},
      {CheckMessage<StateSpaceOptions>([](StateSpaceOptions* o) { o->max_pitch = 2; }), "StateSpaceOptions.max_pitch must be in [0, pi/2), got 2"},
      {CheckMessage<MapSceneOptions>([](MapSceneOptions* o) { o->chunk_voxels = 3; }), "MapSceneOptions.chunk_voxels must be 0 (one scene) or a power of two in [2, 1024], got 3"},
      {CheckMessage<MeshLoadOptions>([](MeshLoadOptions* o) { o->up = 'x'; }), "MeshLoadOptions.up must be 'y' or 'z', got 'x'"},
      {CheckMessage<MetricsOptions>([](MetricsOptions* o) { o->inlier_threshold = 0; }), "MetricsOptions.inlier_threshold must be finite and positive, got 0"},
      {CheckMessage<OmplPlannerOptions>([](OmplPlannerOptions* o) { o->budget_rounds = 0; }), "OmplPlannerOptions.budget_rounds must be in [1, "},
      {CheckMessage<VisibilityOptions>([](VisibilityOptions* o) { o->offset = -0.5; }), "VisibilityOptions.offset must be finite and positive, got -0.5"},
      {CheckMessage<SmcOptions>([](SmcOptions* o) { o->particles = 0; }), "SmcOptions.particles must be in [1, 1e7], got 0"},
      {CheckMessage<MissionOptions>([](MissionOptions* o) { o->gamma = 2; }), "MissionOptions.gamma must be in [0, 1], got 2"},
  };
  for (const auto& [message, expected] : cases) EXPECT_EQ(message.substr(0, expected.size()), expected) << message;
}

}  // namespace
}  // namespace scenic
