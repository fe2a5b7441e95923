// One place for each default: every option struct that carries Delta_q, the largest rotation, the
// robot radius, the work budget, the wall-time cap or the particle count starts from the same value
// as the struct below it that owns it (planning/execution.h, planning/planner.h,
// geometry/navigability.h, planning/smc_goal.h, mission/mission_options.h). A default stated twice
// and then changed in one place fails here.
#include <gtest/gtest.h>

#include "experiment/experiment.h"
#include "mission/mission_options.h"
#include "planning/execution.h"
#include "planning/frontier_planner.h"
#include "planning/ompl_planners.h"
#include "planning/planner.h"
#include "planning/planner_registry.h"
#include "planning/scenic_planner.h"
#include "planning/smc_goal.h"

namespace scenic {
namespace {

TEST(DefaultsTest, DeltaQIsOneValueEverywhere) {
  const double dq = ExecutionRule{}.step;
  EXPECT_EQ(dq, 0.3);  // the paper's value (section 4.1.1)
  for (double carried : {PlanRequest{}.goal_tolerance, PlannerSettings{}.step, ScenicPlannerOptions{}.step,
                         OmplPlannerOptions{}.range, FrontierOptions{}.range, MissionOptions{}.step, ExperimentOptions{}.step})
    EXPECT_EQ(carried, dq);
  EXPECT_EQ(MissionOptions{}.Execution().step, dq);
}

TEST(DefaultsTest, RotationStepRadiusBudgetCapAndParticlesAreOneValueEverywhere) {
  const double angle = ExecutionRule{}.max_angle_step;
  for (double carried : {PlannerSettings{}.max_angle_step, ScenicPlannerOptions{}.max_angle_step,
                         MissionOptions{}.max_angle_step, ExperimentOptions{}.max_angle_step})
    EXPECT_EQ(carried, angle);
  EXPECT_EQ(MissionOptions{}.robot_radius, NavigabilityOptions{}.robot_radius);
  EXPECT_EQ(ExperimentOptions{}.robot_radius, NavigabilityOptions{}.robot_radius);
  EXPECT_EQ(MissionOptions{}.plan_iterations, PlanRequest{}.max_iterations);
  EXPECT_EQ(ExperimentOptions{}.plan_iterations, PlanRequest{}.max_iterations);
  EXPECT_EQ(PlanRequest{}.max_iterations, 1500);
  EXPECT_EQ(ExperimentOptions{}.plan_seconds, MissionOptions{}.plan_seconds);
  EXPECT_EQ(MissionOptions{}.particles, SmcOptions{}.particles);
  EXPECT_EQ(ExperimentOptions{}.particles, SmcOptions{}.particles);
  EXPECT_EQ(ExperimentOptions{}.resolution, MissionOptions{}.resolution);
  EXPECT_EQ(ExperimentOptions{}.lambda_unit, MissionOptions{}.lambda_unit);
  EXPECT_EQ(ExperimentOptions{}.min_covisible_share, MissionOptions{}.min_covisible_share);
  EXPECT_EQ(ExperimentOptions{}.never_sit, MissionOptions{}.never_sit);
  EXPECT_EQ(ExperimentOptions{}.baseline_budget_rounds, MissionOptions{}.baseline_budget_rounds);
}

}  // namespace
}  // namespace scenic
