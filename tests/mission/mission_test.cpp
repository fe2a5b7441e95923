// The mission core on a hand-built room: its operations and error policy, and the agreement the
// core exists for: driven the way the experiment drives it and the way the server does, the same
// observations give the same map, the same goals, the same paths and the same joint decision.
#include "mission/mission.h"

#include <chrono>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "server/session.h"

namespace scenic {
namespace {

// The walls, floor and ceiling of a 4 x 3 x 2.5 m room as points every 5 cm (covariance 1 cm^2),
// seen from its centre: Integrate carves the inside free.
struct Room {
  std::vector<Eigen::Vector3d> points, origins{{2.0, 1.5, 1.2}};
  std::vector<Eigen::Matrix3d> covariances;
  Room() {
    const double h = 0.05;
    auto add = [&](const Eigen::Vector3d& p) {
      points.push_back(p);
      covariances.push_back(1e-4 * Eigen::Matrix3d::Identity());
    };
    for (double a = h / 2; a < 4; a += h)
      for (double b = h / 2; b < 2.5; b += h) {
        add({a, 0.01, b});
        add({a, 2.99, b});
      }
    for (double a = h / 2; a < 3; a += h)
      for (double b = h / 2; b < 2.5; b += h) {
        add({0.01, a, b});
        add({3.99, a, b});
      }
    for (double a = h / 2; a < 4; a += h)
      for (double b = h / 2; b < 3; b += h) {
        add({a, b, 0.01});
        add({a, b, 2.49});
      }
  }
};

MissionOptions SmallMission() {
  MissionOptions o;
  o.camera.width = 160;
  o.camera.height = 120;
  o.camera.fx = o.camera.fy = 130;
  o.camera.cx = 80;
  o.camera.cy = 60;
  o.camera.far = 6;
  o.particles = 200;
  o.plan_iterations = 300;  // the iteration budget binds, never the time cap: runs are reproducible
  o.plan_space = StateSpace::kYaw;
  return o;
}

std::vector<Pose> TwoAgents() {
  return {Pose::FromPositionYawPitch({1.4, 1.5, 1.2}, 0.3), Pose::FromPositionYawPitch({2.6, 1.4, 1.2}, 2.5)};
}

void ExpectSamePoses(const std::vector<Pose>& a, const std::vector<Pose>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position, b[i].position) << i;
    EXPECT_EQ(a[i].rotation.coeffs(), b[i].rotation.coeffs()) << i;
  }
}

TEST(MissionTest, TheExperimentsWayAndTheServersWayAgree) {
  const Room room;
  const MissionOptions options = SmallMission();
  // The experiment's way: the core directly, one SMC round for all agents, then planning.
  Mission mission(options, TwoAgents());
  mission.ObservePoints(room.points, room.covariances, room.origins);
  // The server's way: a session, its locks and deadlines, the same observation.
  server::Session session(options, TwoAgents());
  session.ObservePoints(room.points, room.covariances, room.origins);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(600);

  EXPECT_EQ(mission.map().NumOccupied(), session.Stats().occupied);
  EXPECT_EQ(mission.map().NumEmpty(), session.Stats().empty);
  EXPECT_EQ(mission.map().NumPoints(), session.Stats().points);
  for (int round = 0; round < 2; ++round) {
    for (int agent = 0; agent < 2; ++agent) {
      const GoalUpdate core = mission.Goal(agent, true);
      const server::GoalResult served = session.Goal(agent, true, deadline);
      ASSERT_TRUE(core.goal.has_value());
      EXPECT_EQ(core.goal->pose.position, served.goal.pose.position) << "round " << round << " agent " << agent;
      EXPECT_EQ(core.goal->cost, served.goal.cost);
    }
    for (PlannerKind kind : AllPlannerKinds()) {
      PathQuery query;
      query.agent = 1;
      query.planner = kind;
      query.seconds = options.plan_seconds;
      const PlanResult core = *mission.Path(query);
      const PlanResult served = session.Path(query, deadline);
      EXPECT_EQ(core.status, served.status) << ToString(kind);
      ExpectSamePoses(core.path, served.path);
    }
    const CollaborationDecision core = *mission.PlanJoint(options.plan_seconds);
    const CollaborationDecision served = session.PlanJoint(deadline);
    EXPECT_EQ(core.mode, served.mode);
    EXPECT_EQ(core.mover, served.mover);
    ExpectSamePoses(core.next_poses, served.next_poses);
    // Both move the same way: the experiment moves its agents, a robot reports its new pose.
    for (int agent = 0; agent < 2; ++agent) {
      const Pose next = mission.ExecutedMove(agent, core.next_poses[std::size_t(agent)], mission.goal(agent)->pose);
      mission.SetAgentPose(agent, next);
      session.SetAgentPose(agent, next);
    }
  }
}

TEST(MissionTest, ARejectedObservationChangesNothing) {
  const Room room;
  Mission mission(SmallMission(), TwoAgents());
  mission.ObservePoints(room.points, room.covariances, room.origins);
  const std::uint64_t version = mission.map_version();
  const std::size_t points = mission.map().NumPoints();
  std::vector<Eigen::Vector3d> bad = room.points;
  bad[17].x() = std::nan("");
  EXPECT_THROW(mission.ObservePoints(bad, room.covariances, room.origins), std::invalid_argument);
  std::vector<Eigen::Matrix3d> not_spd = room.covariances;
  not_spd[3](0, 0) = -1;
  EXPECT_THROW(mission.ObservePoints(room.points, not_spd, room.origins), std::invalid_argument);
  EXPECT_THROW(mission.ObservePoints(room.points, {}, room.origins), std::invalid_argument);
  EXPECT_EQ(mission.map_version(), version);
  EXPECT_EQ(mission.map().NumPoints(), points);
  EXPECT_THROW(mission.SetAgentPose(0, Pose::FromPositionYawPitch({std::nan(""), 0, 0}, 0)), std::invalid_argument);
  EXPECT_THROW(mission.AgentPose(2), std::invalid_argument);
  EXPECT_THROW(mission.MoveAgent(0, Pose::FromPositionYawPitch({0, 0, std::nan("")}, 0)), std::invalid_argument);
}

TEST(MissionTest, QueriesBeforeGoalsReturnNoResultAndRoundsCountSmcIterations) {
  const Room room;
  Mission mission(SmallMission(), TwoAgents());
  mission.ObservePoints(room.points, room.covariances, room.origins);
  EXPECT_EQ(mission.round(), 0);
  EXPECT_FALSE(mission.Path(PathQuery{}).has_value());   // no goal yet
  EXPECT_FALSE(mission.PlanJoint(1.0).has_value());
  EXPECT_TRUE(mission.GoalIterates(0, false));         // no goal yet
  mission.Goal(0, false);
  EXPECT_EQ(mission.round(), 1);
  EXPECT_FALSE(mission.GoalIterates(0, false));        // says what Goal does next, and changes nothing
  EXPECT_TRUE(mission.GoalIterates(0, true));
  const GoalUpdate again = mission.Goal(0, false);      // the map has not changed: the last goal stands
  EXPECT_FALSE(again.iterated);
  EXPECT_EQ(mission.round(), 1);
  mission.Goal(1, false);
  EXPECT_EQ(mission.round(), 1);  // one round: each agent iterated once
  EXPECT_TRUE(mission.Path(PathQuery{}).has_value());
  mission.ObservePoints(room.points, room.covariances, room.origins);  // a change: both iterate again
  EXPECT_TRUE(mission.GoalIterates(0, false));
  EXPECT_TRUE(mission.Goal(0, false).iterated);
}

// The never-sit rule: an agent put at its goal gets a new goal on the same map (the reached view
// excluded), where without the rule the last goal stands; an agent that keeps its position through
// four SMC iterations gets its goal excluded at the fifth.
TEST(MissionTest, AnAgentNeverSits) {
  const Room room;
  for (bool never_sit : {true, false}) {
    MissionOptions options = SmallMission();
    options.never_sit = never_sit;
    Mission mission(options, {TwoAgents()[0]});
    mission.ObservePoints(room.points, room.covariances, room.origins);
    const Particle first = *mission.Goal(0, false).goal;
    mission.SetAgentPose(0, first.pose);
    const bool predicted = mission.GoalIterates(0, false);
    const GoalUpdate update = mission.Goal(0, false);
    EXPECT_EQ(predicted, update.iterated) << "never_sit " << never_sit;
    ASSERT_TRUE(update.goal.has_value());
    const bool same = (update.goal->pose.position - first.pose.position).norm() <= options.step / 2 &&
                      update.goal->pose.rotation.angularDistance(first.pose.rotation) <= options.max_angle_step;
    EXPECT_EQ(update.iterated, never_sit);
    EXPECT_EQ(same, !never_sit) << "never_sit " << never_sit;
    EXPECT_EQ(mission.estimator(0).excluded_views(), never_sit ? 1u : 0u);
  }
  Mission sitting(SmallMission(), {TwoAgents()[0]});
  sitting.ObservePoints(room.points, room.covariances, room.origins);
  for (int call = 1; call <= 4; ++call) {
    const GoalUpdate update = sitting.Goal(0, true);
    ASSERT_GT((update.goal->pose.position - sitting.AgentPose(0).position).norm(), SmallMission().step / 2)
        << "the goal must not be reached for this case";
    EXPECT_EQ(sitting.estimator(0).excluded_views(), 0u) << "call " << call;
  }
  sitting.Goal(0, true);
  EXPECT_EQ(sitting.estimator(0).excluded_views(), 1u);
}

TEST(MissionTest, MovingClearsTheSweptBody) {
  MissionOptions options = SmallMission();
  options.robot_radius = 0.1;
  Mission mission(options, {Pose::FromPositionYawPitch({1.0, 1.0, 1.0}, 0)});
  // Unobserved space everywhere: the swept body becomes empty, and nothing beyond it.
  const Mission::Move move = mission.MoveAgent(0, Pose::FromPositionYawPitch({2.0, 1.0, 1.0}, 0));
  EXPECT_DOUBLE_EQ(move.length, 1.0);
  EXPECT_GT(move.voxels_cleared, 0u);
  for (double x = 1.0; x <= 2.0; x += 0.05) EXPECT_EQ(mission.map().StateAt({x, 1.0, 1.0}), VoxelState::kEmpty) << x;
  EXPECT_EQ(mission.map().StateAt({1.5, 1.5, 1.0}), VoxelState::kUnobserved);
  EXPECT_EQ(mission.AgentPose(0).position, Eigen::Vector3d(2.0, 1.0, 1.0));
}

// The mission's scene follows the map incrementally (MapScene::Update with the changes gathered
// since its last sync): after observations, moves and a sync between them, its costs equal those
// of a scene built from scratch on the same map, bit for bit.
TEST(MissionTest, TheSceneFollowsEveryChangeOfTheMap) {
  MissionOptions options = SmallMission();
  Mission mission(options, TwoAgents());
  const Room room;
  std::vector<Pose> views;
  for (int i = 0; i < 24; ++i) views.push_back(Pose::FromPositionYawPitch({0.6 + 0.12 * i, 0.8 + 0.05 * i, 1.2}, 0.27 * i, 0.1));
  auto expect_fresh_costs = [&](const char* when) {
    const EmbreeDevice device;
    mission.SyncScene();
    const MapScene fresh(device, mission.map(), options.Scene());
    EXPECT_EQ(mission.Cost(views), NbvCostEvaluator(fresh, options.camera, options.Cost()).Evaluate(views)) << when;
  };
  // Half the walls, a sync (a cost query syncs), the other half and a move, then a sync.
  const std::size_t half = room.points.size() / 2;
  mission.ObservePoints({room.points.begin(), room.points.begin() + half},
                        {room.covariances.begin(), room.covariances.begin() + half}, room.origins);
  expect_fresh_costs("after the first half");
  mission.ObservePoints({room.points.begin() + half, room.points.end()},
                        {room.covariances.begin() + half, room.covariances.end()}, room.origins);
  mission.MoveAgent(0, Pose::FromPositionYawPitch({1.8, 1.6, 1.2}, 0.5));
  expect_fresh_costs("after the second half and a move");
}

// The stereo range from the map's depth: before any observation nothing in view is known; after
// the room is observed, a camera at its centre looking at the x = 4 m wall (2 m away) gets that
// depth (the near face of its voxels), and the pair options carry it; the scene must be in step.
TEST(MissionTest, PairOptionsCarryTheDepthsTheMapHoldsInView) {
  const Room room;
  Mission mission(SmallMission(), TwoAgents());
  const Pose facing_wall = Pose::FromPositionYawPitch({2.0, 1.5, 1.2}, 0.0);
  mission.SyncScene();
  EXPECT_FALSE(mission.KnownDepths(facing_wall));
  EXPECT_EQ(mission.PairReconstructionOptions(facing_wall).known_max_depth, 0.0);
  mission.ObservePoints(room.points, room.covariances, room.origins);
  EXPECT_THROW(mission.KnownDepths(facing_wall), std::logic_error);  // the scene is behind the map
  mission.SyncScene();
  const auto known = mission.KnownDepths(facing_wall);
  ASSERT_TRUE(known);
  EXPECT_GT(known->min, 1.85);  // the wall's voxels start within a voxel of x = 3.99 - 2
  EXPECT_LE(known->min, 2.0);
  EXPECT_LT(known->max, 2.0 + std::sqrt(3.0) * mission.options().resolution + 1e-9);
  const ReconstructionOptions pair = mission.PairReconstructionOptions(facing_wall);
  EXPECT_EQ(pair.known_min_depth, known->min);
  EXPECT_EQ(pair.known_max_depth, known->max);
  EXPECT_NO_THROW(pair.Check());
}

TEST(MissionOptionsTest, CheckNamesTheFieldAndSeedsFollowTheRound) {
  MissionOptions o;
  o.gamma = 2;
  try {
    o.Check();
    FAIL() << "gamma 2 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("MissionOptions.gamma"), std::string::npos) << e.what();
  }
  o = MissionOptions{};
  o.plan_iterations = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = MissionOptions{};
  o.seed = 5;
  EXPECT_EQ(o.Planner(PlannerKind::kScenic, 3, 1).seed, 8u);
  EXPECT_EQ(o.Planner(PlannerKind::kRrtStar, 3, 1).seed, 5u * 1000003 + 3 * 31 + 1 + 14);
  EXPECT_NE(o.Planner(PlannerKind::kPrm, 3, 0).seed, o.Planner(PlannerKind::kPrm, 4, 0).seed);
  EXPECT_EQ(o.Smc(2).seed, 5u + 34);
  EXPECT_EQ(o.Budget(100).time_budget, o.plan_seconds);
  EXPECT_EQ(o.Budget(1).max_iterations, o.plan_iterations);
  // The unit of lambda and the collaboration's overlap reach the components that use them.
  o.lambda_unit = 0.25;
  o.min_covisible_share = 0.4;
  EXPECT_EQ(o.Scene().lambda_unit, 0.25);
  EXPECT_EQ(o.Collaboration(1, 1.0).min_covisible_share, 0.4);
  EXPECT_EQ(o.Collaboration(1, 1.0).camera.width, o.camera.width);
  // So do the look-through depth and the baselines' budget rounds.
  o.look_through = 0.5;
  o.baseline_budget_rounds = 3;
  EXPECT_EQ(o.Cost().look_through, 0.5);
  EXPECT_EQ(o.Planner(PlannerKind::kPrm, 1, 0).budget_rounds, 3);
  // And the SMC's tie rules, of which Check allows one.
  o.random_tie = true;
  EXPECT_TRUE(o.Smc(1).random_tie);
  EXPECT_NO_THROW(o.Check());
  o.nearest_tie = true;
  EXPECT_TRUE(o.Smc(0).nearest_tie);
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.nearest_tie = o.random_tie = false;
  o.baseline_budget_rounds = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  for (double bad : {-1.0, double(NAN)}) {
    o = MissionOptions{};
    o.look_through = bad;
    EXPECT_THROW(o.Check(), std::invalid_argument);
    o = MissionOptions{};
    o.lambda_unit = bad;
    EXPECT_THROW(o.Check(), std::invalid_argument);
    o = MissionOptions{};
    o.min_covisible_share = bad;
    EXPECT_THROW(o.Check(), std::invalid_argument);
  }
}

}  // namespace
}  // namespace scenic
