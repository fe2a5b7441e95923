#include "experiment/experiment.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "geometry/metrics.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

// Batch is the one planner name that makes a batch run; every other name an active one.
TEST(RunKindTest, BatchIsTheOnlyBatchRunAndEveryOtherPlannerIsActive) {
  const std::vector<std::string> names = ExperimentPlannerNames();
  EXPECT_EQ(std::count(names.begin(), names.end(), std::string(kBatchPlanner)), 1);
  for (const std::string& name : names)
    EXPECT_EQ(RunKindOf(name), name == kBatchPlanner ? RunKind::kBatch : RunKind::kActive) << name;
  EXPECT_EQ(RunKindOf("Batch"), RunKind::kActive);  // names are exact
  EXPECT_EQ(RunLabel(kBatchPlanner, 0.3, true), "batch");  // batch has no gamma
  EXPECT_EQ(RunLabel("scenic", 0.3, true), "scenic_gamma0.3");
}

// The dataset: the requested count, every pose at least the clearance from the mesh and inside
// the room, heights spread over the free height (not a few layers), pitch within the limit,
// consecutive poses close together (smooth), every yaw represented.
TEST(DatasetTest, CountClearanceHeightsPitchAndSmoothness) {
  const TriangleMesh room = MakeDefaultRoom();
  const MeshSurface surface(room);
  DatasetOptions options;
  options.poses = 20000;
  const std::vector<Pose> poses = MakeDataset(room, surface, options);
  ASSERT_EQ(poses.size(), 20000u);
  std::size_t jumps = 0;
  int height_bins[10] = {0}, yaw_bins[8] = {0};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& p = poses[i].position;
    EXPECT_GE(surface.Distance(p), options.clearance - 1e-9);
    EXPECT_TRUE(p.x() > 0 && p.x() < 6 && p.y() > 0 && p.y() < 5 && p.z() > 0 && p.z() < 2.7) << p.transpose();
    EXPECT_LE(std::abs(poses[i].Pitch()), options.max_pitch + 1e-9);
    if (i > 0 && (p - poses[i - 1].position).norm() > 0.6) ++jumps;  // through furniture, between sweeps
    ++height_bins[std::clamp(int(p.z() / 2.7 * 10), 0, 9)];
    const double yaw = std::atan2(poses[i].OpticalAxis().y(), poses[i].OpticalAxis().x());
    ++yaw_bins[std::min(7, int((yaw + M_PI) / (2 * M_PI) * 8))];
  }
  EXPECT_LT(jumps, poses.size() / 20);
  for (int b = 1; b < 9; ++b) EXPECT_GT(height_bins[b], 500) << "height bin " << b;  // 0.27-2.43 m all flown
  for (int b : yaw_bins) EXPECT_GT(b, 1500);
  // Deterministic for the options.
  const std::vector<Pose> again = MakeDataset(room, surface, options);
  EXPECT_EQ(again[777].position, poses[777].position);
  options.poses = 1;
  EXPECT_THROW(MakeDataset(room, surface, options), std::invalid_argument);
}

// The targets for snapping 10,000 random reachable poses with random yaw to the default
// dataset: median <= 0.12 m and <= 20 degrees, p90 <= 0.25 m and <= 40 degrees (room and gallery).
TEST(DatasetTest, RandomPosesSnapWithinTheTargets) {
  for (const TriangleMesh& scene : {MakeDefaultRoom(), MakeGalleryScene()}) {
    const MeshSurface surface(scene);
    const DatasetOptions options;
    const std::vector<Pose> dataset = MakeDataset(scene, surface, options);
    const ReachableSpace space = FindReachableSpace(scene, surface, dataset[0].position, options.clearance, 0.1);
    ASSERT_GT(space.nodes.size(), 1000u);
    const SnapErrors e = MeasureSnapping(dataset, space, surface, options.clearance, 0.2, 10000, 7);
    EXPECT_EQ(e.count, 10000u);
    EXPECT_LE(e.position_median, 0.12);
    EXPECT_LE(e.rotation_median, 20 * M_PI / 180);
    EXPECT_LE(e.position_p90, 0.25);
    EXPECT_LE(e.rotation_p90, 40 * M_PI / 180);
    RecordProperty("position_median_mm", int(e.position_median * 1000));
    RecordProperty("rotation_median_deg", int(e.rotation_median * 180 / M_PI));
  }
}

TEST(DatasetTest, ReachableSpaceStaysInsideTheRoom) {
  const TriangleMesh room = MakeDefaultRoom();
  const MeshSurface surface(room);
  const ReachableSpace space = FindReachableSpace(room, surface, {3, 2.5, 1.3}, 0.25, 0.1);
  ASSERT_FALSE(space.nodes.empty());
  for (const Eigen::Vector3d& p : space.nodes) {
    EXPECT_TRUE(p.x() > 0 && p.x() < 6 && p.y() > 0 && p.y() < 5 && p.z() > 0 && p.z() < 2.7);
    EXPECT_GE(surface.Distance(p), 0.25);
  }
}

TEST(SnapToDatasetTest, NearestByPositionAndRotationAndExcludingTheCurrentPose) {
  const std::vector<Pose> dataset = {Pose::FromPositionYawPitch({0, 0, 1}, 0), Pose::FromPositionYawPitch({0.1, 0, 1}, 0),
                                     Pose::FromPositionYawPitch({0.05, 0, 1}, M_PI)};
  // 0.06 m from the first, 0.04 m from the second: the second.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.06, 0, 1}, 0), 0.2), &dataset[1]);
  // The third is nearest in position but turned by pi (0.2 m per radian): the first wins.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.04, 0, 1}, 0), 0.2), &dataset[0]);
  // With no rotation weight the third, nearest in position, wins.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.04, 0, 1}, 0), 0.0), &dataset[2]);
  // Excluding the agent's own pose: the next nearest.
  EXPECT_EQ(&SnapToDataset(dataset, Pose::FromPositionYawPitch({0.01, 0, 1}, 0), 0.2, &dataset[0]), &dataset[1]);
  EXPECT_THROW(SnapToDataset({}, dataset[0], 0.2), std::invalid_argument);
}

TEST(SnapErrorsTest, QuantilesOfHandComputedLists) {
  const SnapErrors e = SummariseSnapErrors({0.5, 0.1, 0.3, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0}, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  EXPECT_EQ(e.count, 10u);
  EXPECT_DOUBLE_EQ(e.position_median, 0.6);  // element floor(0.5 * 10) = 5 of the sorted list
  EXPECT_DOUBLE_EQ(e.position_p90, 1.0);
  EXPECT_DOUBLE_EQ(e.rotation_median, 6);
  EXPECT_DOUBLE_EQ(e.rotation_p90, 10);
}

TEST(ExperimentOptionsTest, PresetsAndChecks) {
  ExperimentOptions o;
  ApplyPreset("ground", &o);
  EXPECT_EQ(o.mission.goal_space, StateSpace::kSe2);
  EXPECT_EQ(o.mission.plan_space, StateSpace::kSe2);
  EXPECT_EQ(o.mission.alpha, 7.0);
  EXPECT_EQ(o.inlier_threshold, 0.10);
  ApplyPreset("paper", &o);
  EXPECT_EQ(o.mission.goal_space, StateSpace::kYaw);
  EXPECT_EQ(o.mission.plan_space, StateSpace::kSe3);
  EXPECT_EQ(o.mission.alpha, 3.0);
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
  bad = o;
  bad.feature_families = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
