// The built-in house: a plan the words describe, one free-space component, doors kept
// clear, closed to the outside, the same for a seed on every call; and the scene registry.
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "experiment/dataset.h"
#include "geometry/metrics.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

constexpr double kClearance = 0.25;  // the dataset's (DatasetOptions::clearance): a 0.2 m robot plus margin

TEST(HouseSceneTest, PlanHasTheRoomsDoorsAndFurnitureItPromises) {
  for (std::uint64_t seed : {1, 2, 3, 4, 5, 6, 7, 8}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const HousePlan plan = MakeHousePlan(seed);
    EXPECT_GE(plan.rooms.size(), 6u);
    EXPECT_LE(plan.rooms.size(), 10u);
    std::set<int> rooms_with_corridor_door;
    for (const HouseDoor& door : plan.doors) {
      const Eigen::Vector3d size = door.opening.max - door.opening.min;
      EXPECT_NEAR(std::max(size.x(), size.y()), HousePlan::kDoorWidth, 1e-9);
      EXPECT_NEAR(std::min(size.x(), size.y()), plan.wall, 1e-9);  // through exactly one wall
      EXPECT_NEAR(size.z(), HousePlan::kDoorHeight, 1e-9);
      if (door.to == HousePlan::kCorridor) rooms_with_corridor_door.insert(door.from);
    }
    EXPECT_EQ(rooms_with_corridor_door.size(), plan.rooms.size());
    std::set<std::string> kinds;
    for (std::size_t r = 0; r < plan.rooms.size(); ++r) {
      int pieces = 0;
      for (const HouseFurniture& f : plan.furniture)
        if (Contains(plan.rooms[r], f.box.min) && Contains(plan.rooms[r], f.box.max)) ++pieces;
      EXPECT_GE(pieces, 2) << "room " << r;
      EXPECT_LE(pieces, 4) << "room " << r;
    }
    for (const HouseFurniture& f : plan.furniture) kinds.insert(f.kind);
    EXPECT_GE(kinds.size(), 4u);
    const AlignedBox bounds = MakeHouseMesh(plan).Bounds();
    EXPECT_NEAR(bounds.min.x(), -plan.wall, 1e-6);
    EXPECT_NEAR(bounds.max.x(), 20 + plan.wall, 1e-6);
    EXPECT_NEAR(bounds.max.y(), 15 + plan.wall, 1e-6);
    EXPECT_NEAR(bounds.max.z(), 3 + plan.wall, 1e-6);
  }
}

TEST(HouseSceneTest, SameSeedSameMeshOtherSeedOtherPlan) {
  const TriangleMesh a = MakeHouseScene(3), b = MakeHouseScene(3), c = MakeHouseScene(4);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]);
  EXPECT_EQ(a.triangles, b.triangles);
  const HousePlan p3 = MakeHousePlan(3), p4 = MakeHousePlan(4);
  EXPECT_TRUE(p3.rooms.size() != p4.rooms.size() || p3.corridor.min.y() != p4.corridor.min.y());
  EXPECT_FALSE(a.vertices == c.vertices);
  EXPECT_THROW(MakeHousePlan(0), std::invalid_argument);
}

// Every free node of the scene's lattice (kClearance from the mesh) is reachable from the
// corridor: the doors join every room, and no furniture closes off a part of one.
TEST(HouseSceneTest, FreeSpaceIsOneComponentThroughTheDoors) {
  for (std::uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const HousePlan plan = MakeHousePlan(seed);
    const TriangleMesh mesh = MakeHouseMesh(plan);
    const MeshSurface surface(mesh);
    const Eigen::Vector3d start = 0.5 * (plan.corridor.min + plan.corridor.max);
    const ReachableSpace reachable = FindReachableSpace(mesh, surface, start, kClearance, 0.1);
    // The same lattice FindReachableSpace walks: every free node of it.
    const AlignedBox bounds = mesh.Bounds();
    std::vector<Eigen::Vector3d> lattice;
    for (double z = bounds.min.z(); z <= bounds.max.z(); z += 0.1)
      for (double y = bounds.min.y(); y <= bounds.max.y(); y += 0.1)
        for (double x = bounds.min.x(); x <= bounds.max.x(); x += 0.1) lattice.emplace_back(x, y, z);
    const std::vector<double> distance = surface.Distances(lattice);
    std::size_t free = 0;
    for (double d : distance) free += d >= kClearance;
    EXPECT_GT(reachable.nodes.size(), 100000u);
    EXPECT_NEAR(double(reachable.nodes.size()), double(free), 0.0005 * double(free));  // lattice rounding at the edges only
    for (std::size_t r = 0; r < plan.rooms.size(); ++r) {
      std::size_t in_room = 0;
      for (const Eigen::Vector3d& node : reachable.nodes) in_room += Contains(plan.rooms[r], node);
      EXPECT_GT(in_room, 1000u) << "room " << r;
    }
  }
}

TEST(HouseSceneTest, NoFurnitureBlocksADoor) {
  for (std::uint64_t seed : {1, 2, 3, 4, 5, 6, 7, 8}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const HousePlan plan = MakeHousePlan(seed);
    const MeshSurface surface(MakeHouseMesh(plan));
    for (const HouseDoor& door : plan.doors) {
      const Eigen::Vector3d centre(0.5 * (door.opening.min.x() + door.opening.max.x()),
                                   0.5 * (door.opening.min.y() + door.opening.max.y()), 1.0);
      const bool wall_along_x = door.opening.max.x() - door.opening.min.x() > door.opening.max.y() - door.opening.min.y();
      const Eigen::Vector3d normal = wall_along_x ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
      // A robot passes through the opening and has room to turn on both sides of it.
      for (double offset : {0.0, -0.8, 0.8, -1.1, 1.1})
        EXPECT_GE(surface.Distance(centre + offset * normal), kClearance) << "door at " << centre.transpose() << ", offset " << offset;
    }
  }
}

TEST(HouseSceneTest, ClosedToTheOutside) {
  const HousePlan plan = MakeHousePlan(1);
  const MeshSurface surface(MakeHouseMesh(plan));
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (const AlignedBox& space : {plan.corridor, plan.rooms.front(), plan.rooms.back()}) {
    const Eigen::Vector3d from(0.5 * (space.min.x() + space.max.x()), 0.5 * (space.min.y() + space.max.y()), 2.5);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d direction = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      EXPECT_TRUE(surface.CastRay(from, direction, 40.0).has_value()) << direction.transpose();
    }
  }
}

TEST(SceneRegistryTest, NamesTheBuiltInScenes) {
  for (const std::string& name : BuiltInSceneNames()) {
    EXPECT_TRUE(IsBuiltInScene(name));
    EXPECT_FALSE(MakeBuiltInScene(name).triangles.empty()) << name;
  }
  EXPECT_TRUE(IsBuiltInScene("house:7"));
  for (const char* bad : {"house:", "house:0", "house:x", "house:-1", "House", "room:2", "rooms", ""})
    EXPECT_FALSE(IsBuiltInScene(bad)) << bad;
  EXPECT_THROW(MakeBuiltInScene("house:0"), std::invalid_argument);
  EXPECT_EQ(MakeBuiltInScene("house:1").vertices, MakeBuiltInScene("house").vertices);
  EXPECT_EQ(MakeBuiltInScene("room").vertices, MakeDefaultRoom().vertices);
  EXPECT_EQ(MakeBuiltInScene("gallery").vertices, MakeGalleryScene().vertices);
  // One registry: the names, the default and the descriptions come from the same list.
  ASSERT_EQ(BuiltInScenes().size(), BuiltInSceneNames().size());
  EXPECT_EQ(BuiltInScenes().front().name, kDefaultScene);
  for (const BuiltInScene& scene : BuiltInScenes()) EXPECT_FALSE(scene.description.empty()) << scene.name;
}

}  // namespace
}  // namespace scenic
