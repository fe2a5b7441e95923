// The experiment's world on a user's terms: a region to explore (--bounds), start poses
// (--start), the dataset grown until snapping meets its targets, and every scene that cannot be
// used refused before the ground truth, with a message naming what is wrong.
#include "experiment/world.h"

#include <gtest/gtest.h>

#include "experiment/run.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

// The message of the std::invalid_argument that building the world throws (empty if none).
std::string WorldError(const TriangleMesh& mesh, const ExperimentOptions& options) {
  try {
    World world(mesh, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

ExperimentOptions Small() {
  ExperimentOptions o;
  o.dataset.poses = 4000;
  o.dataset_scaling = false;
  return o;
}

bool Inside(const AlignedBox& box, const Eigen::Vector3d& p) {
  return (p.array() >= box.min.array() - 1e-9).all() && (p.array() <= box.max.array() + 1e-9).all();
}

TEST(WorldTest, BoundsKeepDatasetTruthReachableSpaceAndAgentsInside) {
  const TriangleMesh room = MakeDefaultRoom();
  ExperimentOptions o = Small();
  o.mission.region = AlignedBox{{-1, -1, -1}, {3.0, 2.5, 5}};  // the room's quarter at x < 3, y < 2.5
  const World world(room, o);
  const AlignedBox expected{{-0.1, -0.1, -0.1}, {3.0, 2.5, 2.8}};
  EXPECT_LT((world.region.min - expected.min).norm() + (world.region.max - expected.max).norm(), 1e-6);
  for (const Pose& p : world.dataset) ASSERT_TRUE(Inside(world.region, p.position)) << p.position.transpose();
  for (const Eigen::Vector3d& p : world.truth) ASSERT_TRUE(Inside(world.region, p)) << p.transpose();
  for (const Eigen::Vector3d& p : world.reachable.nodes) ASSERT_TRUE(Inside(world.region, p)) << p.transpose();
  ASSERT_FALSE(world.truth.empty());
  // The whole room's truth is about four times as large: the region's is not the room's.
  ExperimentOptions whole = Small();
  const World room_world(room, whole);
  EXPECT_LT(double(world.truth.size()), 0.45 * double(room_world.truth.size()));
  // The agents' navigability carries the region: no position outside it is free.
  const MissionOptions mission = MissionFor(o, world.camera, 0.7);
  ASSERT_TRUE(mission.Body().region.has_value());
  EXPECT_TRUE(mission.Body().InRegion({1, 1, 1}));
  EXPECT_FALSE(mission.Body().InRegion({4, 1, 1}));
  const std::vector<Pose> start = InitialPoses(world, 2);
  for (const Pose& p : start) EXPECT_TRUE(Inside(world.region, p.position));
}

TEST(WorldTest, RefusesARegionOutsideTheMesh) {
  ExperimentOptions o = Small();
  o.mission.region = AlignedBox{{10, 10, 0}, {12, 12, 2}};
  EXPECT_NE(WorldError(MakeDefaultRoom(), o).find("does not overlap"), std::string::npos);
}

TEST(WorldTest, RefusesStartPosesInsideGeometryOutsideTheRegionOrUnreachable) {
  const TriangleMesh room = MakeDefaultRoom();
  ExperimentOptions o = Small();
  o.start = {Pose::FromPositionYawPitch({4.5, 2.4, 1.0}, 0), Pose::FromPositionYawPitch({3, 3, 1}, 0)};  // in the pillar
  const std::string inside = WorldError(room, o);
  EXPECT_NE(inside.find("start pose 1 (4.50, 2.40, 1.00)"), std::string::npos) << inside;
  EXPECT_NE(inside.find("inside or against geometry"), std::string::npos) << inside;
  o.start = {Pose::FromPositionYawPitch({3, 3, 1}, 0), Pose::FromPositionYawPitch({3, 3, 3.5}, 0)};  // above the ceiling
  EXPECT_NE(WorldError(room, o).find("start pose 2 (3.00, 3.00, 3.50) lies outside the region"), std::string::npos);
  // Two closed rooms side by side: a start in each is not reachable from the other.
  TriangleMesh two = MakeClosedRoom({3, 3, 2.5}, 0.1);
  TriangleMesh other = MakeClosedRoom({3, 3, 2.5}, 0.1);
  for (Eigen::Vector3f& v : other.vertices) v.x() += 3.5f;
  two.Append(other);
  o.start = {Pose::FromPositionYawPitch({1.5, 1.5, 1}, 0), Pose::FromPositionYawPitch({5, 1.5, 1}, 0)};
  EXPECT_NE(WorldError(two, o).find("start pose 2 (5.00, 1.50, 1.00) is not reachable from start pose 1"), std::string::npos);
  // In SE(2) the start must be at the camera height.
  ExperimentOptions ground = Small();
  ApplyPreset("ground", &ground);
  ground.start = {Pose::FromPositionYawPitch({2, 2, 1.0}, 0), Pose::FromPositionYawPitch({3, 2, 0.5}, 0)};
  EXPECT_NE(WorldError(room, ground).find("camera is at 0.5 m"), std::string::npos);
}

TEST(WorldTest, StartPosesAreTheInitialPair) {
  ExperimentOptions o = Small();
  o.start = {Pose::FromPositionYawPitch({1.5, 1.5, 1.2}, 0.3), Pose::FromPositionYawPitch({1.9, 1.5, 1.2}, 0.3)};
  EXPECT_EQ(WorldError(MakeDefaultRoom(), o), "");
}

TEST(WorldTest, RefusesAnOpenMeshUnlessARegionIsGiven) {
  // A floor with a table on it: free space reaches the mesh's box everywhere above the floor.
  TriangleMesh open = MakeBox({0, 0, -0.1}, {6, 5, 0});
  open.Append(MakeBox({2, 2, 0}, {3, 3, 3}));
  ExperimentOptions o = Small();
  const std::string error = WorldError(open, o);
  EXPECT_NE(error.find("the scene is not closed"), std::string::npos) << error;
  EXPECT_NE(error.find("--bounds"), std::string::npos) << error;
  // With a region the box closes it: the world builds, and everything it holds is inside.
  o.mission.region = AlignedBox{{0, 0, -0.2}, {6, 5, 2.5}};
  const World world(open, o);
  ASSERT_FALSE(world.truth.empty());
  for (const Eigen::Vector3d& p : world.truth) ASSERT_TRUE(Inside(*o.mission.region, p)) << p.transpose();
  for (const Pose& p : world.dataset) ASSERT_TRUE(Inside(*o.mission.region, p.position)) << p.position.transpose();
}

TEST(WorldTest, RefusesAMeshWithNoFreeSpace) {
  // A box too small for the robot's clearance: neither a dataset nor free space fits.
  const TriangleMesh closet = MakeClosedRoom({0.4, 0.4, 0.4}, 0.1);
  ExperimentOptions o = Small();
  o.start = {Pose::FromPositionYawPitch({0.2, 0.2, 0.2}, 0), Pose::FromPositionYawPitch({0.25, 0.2, 0.2}, 0)};
  EXPECT_NE(WorldError(closet, o).find("from the mesh"), std::string::npos);
  o.start.clear();
  try {
    World world(closet, o);
    ADD_FAILURE() << "a closet of 0.4 m built a world";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("too small"), std::string::npos) << e.what();
  }
}

// Too few poses for the room: scaling grows the dataset until the medians meet the targets;
// without scaling the summary's flag says they are missed.
TEST(WorldTest, DatasetScalingMeetsTheSnapTargets) {
  const TriangleMesh room = MakeDefaultRoom();
  ExperimentOptions o = Small();
  o.dataset.poses = 3000;
  const World fixed(room, o);
  EXPECT_EQ(fixed.dataset.size(), 3000u);
  EXPECT_FALSE(MeetsSnapTargets(fixed.random_snapping));
  o.dataset_scaling = true;
  const World scaled(room, o);
  EXPECT_GT(scaled.dataset.size(), 3000u);
  EXPECT_EQ(int(scaled.dataset.size()), scaled.dataset_options.poses);
  EXPECT_TRUE(MeetsSnapTargets(scaled.random_snapping))
      << scaled.random_snapping.position_median << " m, " << scaled.random_snapping.rotation_median << " rad";
}

}  // namespace
}  // namespace scenic
