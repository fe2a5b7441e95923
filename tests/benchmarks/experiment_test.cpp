#include "benchmarks/experiment/experiment.h"

#include <gtest/gtest.h>

#include "geometry/metrics.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

// The dataset: the requested count, every pose at least the clearance from the mesh, at the given
// heights, consecutive poses close together (smooth), and every yaw direction represented.
TEST(DatasetTrajectoryTest, CountClearanceHeightsAndSmoothness) {
  const TriangleMesh room = MakeDefaultRoom();
  const MeshSurface surface(room);
  const std::vector<double> heights = {0.8, 1.6};
  const std::vector<Pose> poses = MakeDatasetTrajectory(room, surface, 3000, heights, 0.35, 1);
  ASSERT_EQ(poses.size(), 3000u);
  std::size_t jumps = 0, at_height = 0;
  int yaw_bins[8] = {0};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_GE(surface.Distance(poses[i].position), 0.35 - 1e-9);
    const double z = poses[i].position.z();
    EXPECT_TRUE(z >= 0.8 - 1e-9 && z <= 1.6 + 1e-9) << z;  // on a height, or climbing between them
    at_height += std::abs(z - 0.8) < 1e-9 || std::abs(z - 1.6) < 1e-9;
    if (i > 0 && (poses[i].position - poses[i - 1].position).norm() > 0.5) ++jumps;  // around obstacles, between sweeps
    const double yaw = std::atan2(poses[i].OpticalAxis().y(), poses[i].OpticalAxis().x());
    ++yaw_bins[std::min(7, int((yaw + M_PI) / (2 * M_PI) * 8))];
  }
  EXPECT_LT(jumps, 60u);
  EXPECT_GT(at_height, std::size_t(0.95 * poses.size()));
  for (int b : yaw_bins) EXPECT_GT(b, 100);
  EXPECT_THROW(MakeDatasetTrajectory(room, surface, 1, heights, 0.35, 1), std::invalid_argument);
}

TEST(SnapToDatasetTest, NearestByPositionAndRotationAndExcludingTheCurrentPose) {
  const std::vector<Pose> dataset = {Pose::FromPositionYawPitch({0, 0, 1}, 0), Pose::FromPositionYawPitch({0.1, 0, 1}, 0),
                                     Pose::FromPositionYawPitch({0.05, 0, 1}, M_PI)};
  // 0.06 m from the first, 0.04 m from the second: the second.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.06, 0, 1}, 0)), &dataset[1]);
  // The third is nearest in position but turned by pi (0.2 m per radian): the first wins.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.04, 0, 1}, 0)), &dataset[0]);
  // Excluding the agent's own pose: the next nearest.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.01, 0, 1}, 0), &dataset[0]), &dataset[1]);
  EXPECT_THROW(SnapToDataset({}, dataset[0]), std::invalid_argument);
}

TEST(ExperimentOptionsTest, PresetsAndChecks) {
  ExperimentOptions o;
  ApplyPreset("ground", &o);
  EXPECT_EQ(o.goal_space, StateSpace::kSe2);
  EXPECT_EQ(o.plan_space, StateSpace::kSe2);
  EXPECT_EQ(o.alpha, 7.0);
  EXPECT_EQ(o.inlier_threshold, 0.10);
  ApplyPreset("paper", &o);
  EXPECT_EQ(o.goal_space, StateSpace::kYaw);
  EXPECT_EQ(o.plan_space, StateSpace::kSe3);
  EXPECT_EQ(o.alpha, 3.0);
  EXPECT_EQ(o.gammas, std::vector<double>{0.7});
  EXPECT_NO_THROW(o.Check());
  EXPECT_THROW(ApplyPreset("moon", &o), std::invalid_argument);
  ExperimentOptions bad = o;
  bad.gammas = {1.5};
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = o;
  bad.planners = {"scenic", "astar"};
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = o;
  bad.pairs = 1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
