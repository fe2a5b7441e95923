#include "planning/collaboration.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace scenic {
namespace {

constexpr double kRes = 0.05;
Eigen::Vector3d Cell(int i, int j, int k) { return {kRes * i + kRes / 2, kRes * j + kRes / 2, kRes * k + kRes / 2}; }

Pose LookAt(const Eigen::Vector3d& position, const Eigen::Vector3d& target) {
  const Eigen::Vector3d d = (target - position).normalized();
  return Pose::FromPositionYawPitch(position, std::atan2(d.y(), d.x()), std::asin(d.z()));
}

// A closed 6 x 4 x 2 m room (shell occupied, inside empty).
VoxelMap Room() {
  VoxelMap map;
  std::vector<Eigen::Vector3d> empty, occupied;
  for (int i = 0; i < 120; ++i)
    for (int j = 0; j < 80; ++j)
      for (int k = 0; k < 40; ++k) {
        const bool shell = i == 0 || j == 0 || k == 0 || i == 119 || j == 79 || k == 39;
        (shell ? occupied : empty).push_back(Cell(i, j, k));
      }
  map.SetVoxelStates(empty, VoxelState::kEmpty);
  map.SetVoxelStates(occupied, VoxelState::kOccupied);
  return map;
}

// Particles around `centre` looking at `target` (the NBV region of an agent).
PoseSampler LookingSampler(Eigen::Vector3d centre, Eigen::Vector3d target) {
  return [centre, target](std::mt19937_64* rng) {
    std::normal_distribution<double> n(0.0, 0.2);
    const Eigen::Vector3d p = centre + Eigen::Vector3d(n(*rng), n(*rng), 0.3 * n(*rng));
    return LookAt(p, target);
  };
}

std::string Costs(const CollaborationDecision& d) {
  return std::to_string(d.sfm_paths[0].cost) + " " + std::to_string(d.sfm_paths[1].cost) + " " +
         std::to_string(d.collaborative_paths[0][1].cost) + " " + std::to_string(d.collaborative_paths[1][0].cost);
}

CollaborationOptions Options() {
  CollaborationOptions options;
  options.planner.navigability.robot_radius = 0.1;
  options.budget.goal_tolerance = 0.3;
  options.budget.max_iterations = 3000;
  options.budget.time_budget = 2.0;
  return options;
}

// A and B look at the same point of the x = 6 wall from a baseline close to the alpha rule
// (d = 3 m, alpha = 3: 1 m): acting as a stereo pair is cheapest.
TEST(CollaborationTest, PicksStereoWhenBothSeeTheSameGeometryFromAGoodBaseline) {
  const VoxelMap map = Room();
  const Eigen::Vector3d target(5.95, 2.0, 1.0);
  const Eigen::Vector3d a(3.0, 1.5, 1.0), b(3.0, 2.5, 1.0);
  std::vector<AgentPlanInput> agents = {
      {LookAt(a, target), LookAt({3.4, 1.4, 1.0}, target), LookingSampler({3.2, 1.45, 1.0}, target)},
      {LookAt(b, target), LookAt({3.4, 2.6, 1.0}, target), LookingSampler({3.2, 2.55, 1.0}, target)},
  };
  const CollaborationDecision decision = PlanJoint(map, agents, Options());
  const std::string costs = Costs(decision);
  RecordProperty("costs", costs);
  ASSERT_EQ(decision.mode, CollaborationDecision::Mode::kCollaborativeStereo)
      << "sfm, sfm, collaborative 0 moving, collaborative 1 moving: " << costs;
  EXPECT_NE(decision.mover, decision.partner);
  // The partner stays; the mover takes the first step of its collaborative path.
  EXPECT_EQ(decision.next_poses[std::size_t(decision.partner)].position, agents[std::size_t(decision.partner)].pose.position);
  EXPECT_GT((decision.next_poses[std::size_t(decision.mover)].position - agents[std::size_t(decision.mover)].pose.position).norm(), 0.0);
}

// A looks at the x = 6 wall, B at the x = 0 wall (back to back): no useful stereo pair, both
// explore on their own.
TEST(CollaborationTest, PicksIndependentSfmWhenTheAgentsFaceOppositeWalls) {
  const VoxelMap map = Room();
  const Eigen::Vector3d east(5.95, 2.0, 1.0), west(0.05, 2.0, 1.0);
  std::vector<AgentPlanInput> agents = {
      {LookAt({3.3, 2.0, 1.0}, east), LookAt({4.0, 1.6, 1.0}, east), LookingSampler({3.7, 1.8, 1.0}, east)},
      {LookAt({2.7, 2.0, 1.0}, west), LookAt({2.0, 2.4, 1.0}, west), LookingSampler({2.3, 2.2, 1.0}, west)},
  };
  const CollaborationDecision decision = PlanJoint(map, agents, Options());
  const std::string costs = Costs(decision);
  RecordProperty("costs", costs);
  EXPECT_EQ(decision.mode, CollaborationDecision::Mode::kIndependentSfm)
      << "sfm, sfm, collaborative 0 moving, collaborative 1 moving: " << costs;
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(decision.paths[i].Solved());
    EXPECT_GT((decision.next_poses[i].position - agents[i].pose.position).norm(), 0.0);
  }
  EXPECT_THROW(PlanJoint(map, {agents[0]}, Options()), std::invalid_argument);
}

// The good pair below, with a partition wall at y = 2 m from x = 3.2 m to the east wall, between
// the two agents: their principal rays still meet at the east wall in front of both, at the
// partition's end, so eq. 9 prices the pair as before, but each sees its own side of the
// partition and of the room. Without the check the collaboration takes it; with it, the
// predicted overlap rules it out and both explore.
TEST(CollaborationTest, RefusesACollaborativePairWithNoPredictedOverlap) {
  VoxelMap map = Room();
  std::vector<Eigen::Vector3d> partition;
  for (int i = 64; i < 119; ++i)
    for (int k = 1; k < 39; ++k) partition.push_back(Cell(i, 40, k));
  map.SetVoxelStates(partition, VoxelState::kOccupied);
  const Eigen::Vector3d target(5.95, 2.0, 1.0);
  std::vector<AgentPlanInput> agents = {
      {LookAt({3.0, 1.5, 1.0}, target), LookAt({3.4, 1.4, 1.0}, target), LookingSampler({3.2, 1.45, 1.0}, target)},
      {LookAt({3.0, 2.5, 1.0}, target), LookAt({3.4, 2.6, 1.0}, target), LookingSampler({3.2, 2.55, 1.0}, target)},
  };
  CollaborationOptions off = Options();
  off.min_covisible_share = 0;
  const CollaborationDecision unchecked = PlanJoint(map, agents, off);
  EXPECT_EQ(unchecked.mode, CollaborationDecision::Mode::kCollaborativeStereo) << Costs(unchecked);
  EXPECT_EQ(unchecked.formed_covisible[0][1], -1.0);  // not computed when off
  const CollaborationDecision checked = PlanJoint(map, agents, Options());
  EXPECT_EQ(checked.mode, CollaborationDecision::Mode::kIndependentSfm) << Costs(checked);
  for (int i = 0; i < 2; ++i) {
    const double share = checked.formed_covisible[std::size_t(i)][std::size_t(1 - i)];
    RecordProperty("share" + std::to_string(i), std::to_string(share));
    EXPECT_GE(share, 0.0);  // the paths were usable, so the pair was priced
    EXPECT_LT(share, 0.3);
  }
  CollaborationOptions bad = Options();
  bad.min_covisible_share = 1.5;
  EXPECT_THROW(PlanJoint(map, agents, bad), std::invalid_argument);
}

// A good pair is predicted to overlap: the stereo case above passes the default check.
TEST(CollaborationTest, TheGoodPairsPredictedOverlapPassesTheCheck) {
  const VoxelMap map = Room();
  const Eigen::Vector3d target(5.95, 2.0, 1.0);
  std::vector<AgentPlanInput> agents = {
      {LookAt({3.0, 1.5, 1.0}, target), LookAt({3.4, 1.4, 1.0}, target), LookingSampler({3.2, 1.45, 1.0}, target)},
      {LookAt({3.0, 2.5, 1.0}, target), LookAt({3.4, 2.6, 1.0}, target), LookingSampler({3.2, 2.55, 1.0}, target)},
  };
  const CollaborationDecision decision = PlanJoint(map, agents, Options());
  ASSERT_EQ(decision.mode, CollaborationDecision::Mode::kCollaborativeStereo);
  EXPECT_GE(decision.formed_covisible[std::size_t(decision.mover)][std::size_t(decision.partner)], 0.3);
}

}  // namespace
}  // namespace scenic
