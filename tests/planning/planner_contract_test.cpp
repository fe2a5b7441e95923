// One contract test run over every planner implementation (as OMPL's PlannerTest.h does): solve,
// clear, solve again; the path starts at the start, ends within tolerance of the goal, every
// edge is collision-free; the budget is respected; bad starts and goals give a status.
#include <functional>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "planning/execution.h"
#include "planning/ompl_planners.h"
#include "planning/planner_registry.h"
#include "planning/scenic_planner.h"

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

// A 4 x 3 x 2 m room (shell occupied, inside empty) with a pillar between start and goal, and
// points on the walls so that the stereo cost has geometry to look at. Its far end (x > 3.6 m)
// is not observed yet, so that the exploration planners have something to explore.
VoxelMap PillarRoom() {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied;
  const int nx = 80, ny = 60, nz = 40;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        const bool shell = i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
        const bool pillar = i >= 36 && i < 44 && j >= 20 && j < 40;
        if (!shell && i >= 72) continue;  // unobserved
        (shell || pillar ? occupied : empty).push_back(Cell(i, j, k));
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  return map;
}

PoseSampler UniformSampler(const VoxelMap& map) {
  return [&map](std::mt19937_64* rng) {
    std::uniform_real_distribution<double> x(0.1, 3.9), y(0.1, 2.9), z(0.3, 1.7), yaw(-M_PI, M_PI);
    (void)map;
    return Pose::FromPositionYawPitch({x(*rng), y(*rng), z(*rng)}, yaw(*rng));
  };
}

// From one side of the pillar to the other, with a generous budget.
PlanRequest AcrossThePillar(double goal_yaw) {
  PlanRequest request;
  request.start = Pose::FromPositionYawPitch({0.8, 1.5, 1.0}, 0.0);
  request.goal = Pose::FromPositionYawPitch({3.2, 1.5, 1.0}, goal_yaw);
  request.goal_tolerance = 0.35;
  request.max_iterations = 20000;
  request.time_budget = 5.0;
  return request;
}

struct PlannerFactory {
  std::string name;
  std::function<std::unique_ptr<Planner>(const VoxelMap&)> make;
};

class PlannerContractTest : public ::testing::TestWithParam<PlannerFactory> {};

TEST_P(PlannerContractTest, SolveClearSolveAgainWithValidPaths) {
  const VoxelMap map = PillarRoom();
  NavigabilityOptions navigation;
  navigation.robot_radius = 0.15;
  const Navigability navigability(map, navigation);
  std::unique_ptr<Planner> planner = GetParam().make(map);
  PlanRequest request = AcrossThePillar(0.3);
  const bool directed = planner->goal_directed();  // exploration planners choose their own goal
  for (int attempt = 0; attempt < 2; ++attempt) {
    const PlanResult result = planner->Solve(request);
    ASSERT_EQ(result.status, PlanResult::Status::kReachedGoal) << planner->name() << " attempt " << attempt;
    ASSERT_GE(result.path.size(), 2u);
    EXPECT_LT((result.path.front().position - request.start.position).norm(), 1e-6);
    if (directed) {
      EXPECT_LE(PoseDistance(result.path.back(), request.goal, 0.2), request.goal_tolerance + 1e-6) << planner->name();
      EXPECT_GT(result.length, 2.4 - 0.7);  // the pillar is in the way: at least the straight line minus the tolerance
    } else {
      EXPECT_GT(result.length, 0.1) << planner->name();  // it goes somewhere to look at the unobserved end
    }
    for (std::size_t i = 1; i < result.path.size(); ++i)
      ASSERT_TRUE(navigability.IsMotionFree(result.path[i - 1].position, result.path[i].position)) << planner->name() << " edge " << i;
    EXPECT_LE(result.seconds, request.time_budget + 0.5);
    planner->Clear();
  }
  // Budget respected: one iteration cannot reach a goal 2.4 m away (nor grow a tree with gain).
  request.max_iterations = 1;
  const PlanResult tiny = planner->Solve(request);
  if (directed) EXPECT_NE(tiny.status, PlanResult::Status::kReachedGoal) << planner->name();
  for (std::size_t i = 1; i < tiny.path.size(); ++i)
    EXPECT_TRUE(navigability.IsMotionFree(tiny.path[i - 1].position, tiny.path[i].position));
  // Invalid start and goal: statuses, no path.
  request.max_iterations = 100;
  request.start = Pose::FromPositionYawPitch(Cell(40, 30, 20), 0.0);  // inside the pillar
  EXPECT_EQ(planner->Solve(request).status, PlanResult::Status::kInvalidStart);
  request.start = Pose::FromPositionYawPitch({0.8, 1.5, 1.0}, 0.0);
  request.goal = Pose::FromPositionYawPitch({0.02, 1.5, 1.0}, 0.0);  // in the wall
  if (directed) EXPECT_EQ(planner->Solve(request).status, PlanResult::Status::kInvalidGoal);
}

// The one execution rule: whatever the planner's first edge (scenic's choose-parent edges reach
// 3 Delta_q, PRM's roadmap edges are unbounded), the executed move is at most Delta_q and
// max_angle_step, lies on the planner's collision-free first edge, and a goal within Delta_q is
// taken as it is.
TEST_P(PlannerContractTest, OneExecutionRuleForEveryPlanner) {
  const VoxelMap map = PillarRoom();
  NavigabilityOptions navigation;
  navigation.robot_radius = 0.15;
  const Navigability navigability(map, navigation);
  std::unique_ptr<Planner> planner = GetParam().make(map);
  const PlanRequest request = AcrossThePillar(2.5);
  const PlanResult result = planner->Solve(request);
  ASSERT_GE(result.path.size(), 2u) << planner->name();
  ExecutionRule rule;
  rule.step = 0.1;  // shorter than any planner's first edge here
  rule.max_angle_step = 0.05;
  StateSpaceOptions space;
  space.space = StateSpace::kSe3;
  const Pose move = ExecutedMove(space, request.start, result.path[1], request.goal, false, rule);
  EXPECT_LE((move.position - request.start.position).norm(), rule.step + 1e-9) << planner->name();
  EXPECT_LE(move.rotation.angularDistance(request.start.rotation), rule.max_angle_step + 1e-9) << planner->name();
  EXPECT_TRUE(navigability.IsMotionFree(request.start.position, move.position));
  // Along the first edge: the move, the start and path[1] are collinear.
  const Eigen::Vector3d edge = result.path[1].position - request.start.position;
  const Eigen::Vector3d moved = move.position - request.start.position;
  if (moved.norm() > 1e-9) {
    EXPECT_NEAR(edge.normalized().dot(moved.normalized()), 1.0, 1e-6);
  }
  // A goal within Delta_q whose straight motion is free is taken as it is (rotation unclamped).
  const Pose near_goal = Pose::FromPositionYawPitch({0.85, 1.5, 1.0}, 2.0);
  const Pose taken = ExecutedMove(space, request.start, result.path[1], near_goal, true, rule);
  EXPECT_EQ(taken.position, near_goal.position);
  EXPECT_EQ(taken.rotation.coeffs(), near_goal.rotation.coeffs());
  // No path: the agent stays.
  EXPECT_EQ(ExecutedMove(space, request.start, std::nullopt, request.goal, false, rule).position, request.start.position);
}

// Every kind of the registry (planning/planner_registry.h), through its factory: a planner added
// there is under this contract without a change here; the scenic planner also in its
// collaborative mode.
std::vector<PlannerFactory> Factories() {
  PlannerSettings settings;
  settings.navigability.robot_radius = 0.15;
  std::vector<PlannerFactory> factories;
  for (PlannerKind kind : AllPlannerKinds())
    factories.push_back({ToString(kind), [kind, settings](const VoxelMap& map) {
                           return MakePlanner(kind, map, UniformSampler(map), settings);
                         }});
  PlannerSettings collaborative = settings;
  collaborative.mode = TreeMode::kCollaborative;
  collaborative.other_agent = Pose::FromPositionYawPitch({0.5, 0.5, 1.0}, 0.5);
  factories.push_back({"scenic_collaborative", [collaborative](const VoxelMap& map) {
                         return MakePlanner(PlannerKind::kScenic, map, UniformSampler(map), collaborative);
                       }});
  return factories;
}

TEST(PlannerRegistryTest, NamesRoundTripAndUnknownNamesAreRefused) {
  ASSERT_EQ(AllPlannerKinds().size(), 5u);
  for (PlannerKind kind : AllPlannerKinds()) EXPECT_EQ(ParsePlannerKind(ToString(kind)), kind);
  EXPECT_FALSE(ParsePlannerKind("astar").has_value());
  EXPECT_FALSE(ParsePlannerKind("").has_value());
  EXPECT_EQ(PlannerKindNames(), "scenic, rrtstar, prm, rhnbv, frontier");
  const VoxelMap map = PillarRoom();
  EXPECT_THROW(MakePlanner(PlannerKind::kScenic, map, PoseSampler{}, PlannerSettings{}), std::invalid_argument);
  EXPECT_NO_THROW(MakePlanner(PlannerKind::kPrm, map, PoseSampler{}, PlannerSettings{}));
}

// An OMPL planner of `algorithm` for the pillar room, seeded 42.
OmplPlannerOptions PillarRoomOmpl(OmplPlannerOptions::Algorithm algorithm) {
  OmplPlannerOptions options;
  options.navigability.robot_radius = 0.15;
  options.algorithm = algorithm;
  options.seed = 42;
  return options;
}

bool SamePath(const PlanResult& a, const PlanResult& b) {
  if (a.path.size() != b.path.size()) return false;
  for (std::size_t i = 0; i < a.path.size(); ++i)
    if (a.path[i].position != b.path[i].position) return false;
  return true;
}

// The same seed gives the same path whatever the process planned before (OMPL's samplers are
// seeded per planner; PRM grows its roadmap by a fixed amount of work in the calling thread).
TEST(OmplDeterminismTest, SameSeedSamePathWhateverRanBefore) {
  const VoxelMap map = PillarRoom();
  for (const auto algorithm : {OmplPlannerOptions::Algorithm::kPrm, OmplPlannerOptions::Algorithm::kRrtStar}) {
    const OmplPlannerOptions options = PillarRoomOmpl(algorithm);
    PlanRequest request = AcrossThePillar(0.3);
    request.max_iterations = 3000;
    request.time_budget = 30;
    const PlanResult first = OmplPlanner(map, options).Solve(request);
    OmplPlannerOptions other = options;
    other.seed = 7;
    OmplPlanner(map, other).Solve(request);  // draws from OMPL's process-wide generator
    const PlanResult second = OmplPlanner(map, options).Solve(request);
    ASSERT_EQ(first.status, PlanResult::Status::kReachedGoal);
    EXPECT_TRUE(SamePath(first, second));
    // A different seed gives a different roadmap or tree.
    EXPECT_FALSE(SamePath(OmplPlanner(map, other).Solve(request), first));
  }
}

// OmplPlannerOptions::budget_rounds: a budget too small for one round to reach the goal reaches
// it in further rounds (each going on from the last round's roadmap or tree), the same path for
// the same seed; a goal reached in the first round is reached by that round alone, with the path a
// single round gives.
TEST(OmplBudgetRoundsTest, FurtherRoundsReachAGoalOneRoundDoesNot) {
  const VoxelMap map = PillarRoom();
  for (const auto algorithm : {OmplPlannerOptions::Algorithm::kPrm, OmplPlannerOptions::Algorithm::kRrtStar}) {
    const OmplPlannerOptions one = PillarRoomOmpl(algorithm);
    PlanRequest request = AcrossThePillar(0.3);
    request.time_budget = 30;
    int small = 0;
    for (int budget : {5, 10, 20, 40, 80, 160}) {
      request.max_iterations = budget;
      if (OmplPlanner(map, one).Solve(request).status != PlanResult::Status::kReachedGoal) small = budget;
    }
    ASSERT_GT(small, 0) << "some budget must be too small for one round";
    request.max_iterations = small;
    OmplPlannerOptions rounds = one;
    rounds.budget_rounds = 200;
    const PlanResult a = OmplPlanner(map, rounds).Solve(request);
    const PlanResult b = OmplPlanner(map, rounds).Solve(request);
    EXPECT_EQ(a.status, PlanResult::Status::kReachedGoal) << "budget " << small;
    EXPECT_GT(a.rounds, 1);
    EXPECT_LE(a.rounds, rounds.budget_rounds);
    EXPECT_TRUE(SamePath(a, b));
    request.max_iterations = 20000;
    const PlanResult single = OmplPlanner(map, one).Solve(request), first = OmplPlanner(map, rounds).Solve(request);
    ASSERT_EQ(single.status, PlanResult::Status::kReachedGoal);
    EXPECT_EQ(first.rounds, 1);
    EXPECT_TRUE(SamePath(first, single));
  }
  OmplPlannerOptions bad;
  bad.budget_rounds = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(AllPlanners, PlannerContractTest, ::testing::ValuesIn(Factories()),
                         [](const ::testing::TestParamInfo<PlannerFactory>& info) { return info.param.name; });

}  // namespace
}  // namespace scenic
