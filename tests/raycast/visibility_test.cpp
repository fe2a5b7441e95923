// The visible surface and the metrics against it, on hand-built scenes whose answer is known.
#include "raycast/visibility.h"

#include <cmath>

#include <gtest/gtest.h>

#include "geometry/metrics.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

// A closed room 4 x 3 x 2.5 m of 10 cm slabs (floor, ceiling, four walls), inner corner at the
// origin, optionally with a table (top 0.7-0.74 m, four legs standing on the floor).
TriangleMesh BoxRoom(bool table) {
  TriangleMesh room = MakeClosedRoom({4, 3, 2.5}, 0.1);
  if (table) {
    room.Append(MakeBox({1.5, 1.0, 0.70}, {2.5, 2.0, 0.74}));
    for (double x : {1.5, 2.46})
      for (double y : {1.0, 1.96}) room.Append(MakeBox({x, y, 0}, {x + 0.04, y + 0.04, 0.70}));
  }
  return room;
}

// Omnidirectional viewpoints on a 3 x 3 grid at two heights inside the room (one below the table top).
std::vector<Viewpoint> InsideViews() {
  std::vector<Viewpoint> views;
  for (double x : {0.6, 2.0, 3.4})
    for (double y : {0.5, 1.5, 2.5})
      for (double z : {0.4, 1.8}) {
        if (x == 2.0 && y == 1.5 && z == 0.4) continue;  // under the table
        views.push_back({Pose::FromPositionYawPitch({x, y, z}, 0), true});
      }
  return views;
}

// Whether the surface closest to p is on a visible cell.
bool SurfaceSeen(const MeshSurface& surface, const SurfaceVisibility& visibility, const Eigen::Vector3d& p) {
  const MeshSurface::Closest c = surface.ClosestPoint(p);
  return visibility.Visible(c.triangle, c.point);
}

bool InsideRoom(const Eigen::Vector3d& p) {
  const double e = 1e-6;
  return p.x() >= -e && p.x() <= 4 + e && p.y() >= -e && p.y() <= 3 + e && p.z() >= -e && p.z() <= 2.5 + e;
}

TEST(VisibilityTest, ClosedRoomKeepsTheInnerFacesOnly) {
  const TriangleMesh room = BoxRoom(false);
  const EmbreeDevice device;
  const MeshScene scene(device, room);
  const SurfaceVisibility visibility = ComputeSurfaceVisibility(scene, InsideViews());
  const MeshSurface surface(room);
  const std::vector<Eigen::Vector3d> samples = SampleSurface(room, 400.0, 3);
  const std::vector<Eigen::Vector3d> visible = VisibleSamples(scene, surface, InsideViews(), samples);
  std::size_t inside = 0;
  for (const auto& s : samples) inside += InsideRoom(s);
  for (const auto& v : visible) EXPECT_TRUE(InsideRoom(v)) << v.transpose();
  // Every inner face is seen from the middle of the room: all the samples inside are kept.
  EXPECT_EQ(visible.size(), inside);
  const double inner_area = 2 * (4 * 3 + 4 * 2.5 + 3 * 2.5);
  // The cells are conservative along occlusion boundaries (the floor under a wall's foot, the
  // ends of walls): at most one 5 cm cell row more than the inner faces along their edges.
  const double inner_edges = 4 * (4 + 3 + 2.5);
  EXPECT_GE(visibility.VisibleArea(), inner_area - 1e-6);
  EXPECT_LE(visibility.VisibleArea(), inner_area + 0.05 * inner_edges);
  EXPECT_NEAR(visibility.TotalArea(), room.SurfaceArea(), 1e-9);

  // A point 2 cm in front of the wall x = 0 is an inlier with error 0.02; 8 cm behind its inner
  // face (2 cm from the outer face) it is an outlier, although it is 2 cm from the mesh.
  const std::vector<double> errors = PointErrors({{0.02, 1.5, 1.2}, {-0.08, 1.5, 1.2}}, surface, visibility);
  EXPECT_NEAR(errors[0], 0.02, 1e-9);
  EXPECT_TRUE(std::isinf(errors[1]));
  EXPECT_NEAR(surface.Distance({-0.08, 1.5, 1.2}), 0.02, 1e-6);  // the mesh's vertices are floats
  // Scored against the whole mesh (the old metric) the point behind the wall was an inlier.
  const ReconstructionMetrics whole = ComputeMetrics({{0.02, 1.5, 1.2}, {-0.08, 1.5, 1.2}}, surface, samples);
  const ReconstructionMetrics seen = ComputeMetrics({{0.02, 1.5, 1.2}, {-0.08, 1.5, 1.2}}, surface, visible, {}, visibility);
  EXPECT_DOUBLE_EQ(whole.outlier_ratio, 0.0);
  EXPECT_DOUBLE_EQ(seen.outlier_ratio, 0.5);
  EXPECT_NEAR(seen.mean_inlier_error, 0.02, 1e-9);
}

TEST(VisibilityTest, TableUndersideIsSeenAndLegBottomsAreNot) {
  const TriangleMesh room = BoxRoom(true);
  const EmbreeDevice device;
  const MeshScene scene(device, room);
  const SurfaceVisibility visibility = ComputeSurfaceVisibility(scene, InsideViews());
  const MeshSurface surface(room);
  // The triangles of the table top's underside (z = 0.70, facing down) and of a leg's bottom (z = 0).
  // The face at p whose outward side is `outward` (a point 1 mm off it finds that face).
  auto cell_visible = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& outward) {
    return SurfaceSeen(surface, visibility, p + 1e-3 * outward);
  };
  EXPECT_TRUE(cell_visible({2.0, 1.5, 0.70}, -Eigen::Vector3d::UnitZ()));   // underside, seen from z = 0.4
  EXPECT_TRUE(cell_visible({2.0, 1.5, 0.74}, Eigen::Vector3d::UnitZ()));    // top
  EXPECT_FALSE(cell_visible({1.52, 1.02, 0.0}, -Eigen::Vector3d::UnitZ()));  // a leg's bottom, on the floor
  // The floor under a leg is covered by it; the floor beside it is seen.
  EXPECT_FALSE(cell_visible({1.52, 1.02, 0.0}, Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(cell_visible({1.3, 1.02, 0.0}, Eigen::Vector3d::UnitZ()));
  // A point 1 cm inside a leg is nearest to the leg's (seen) side: an inlier at 1 cm.
  EXPECT_NEAR(PointErrors({{1.51, 1.02, 0.35}}, surface, visibility)[0], 0.01, 1e-9);
}

TEST(VisibilityTest, FrustumAndRangeOfCameras) {
  const TriangleMesh room = BoxRoom(false);
  const EmbreeDevice device;
  const MeshScene scene(device, room);
  // One camera in the middle looking along +x at the wall x = 4 (60 degree field of view):
  // it sees a patch of that wall and nothing behind it.
  const std::vector<Viewpoint> camera = {{Pose::FromPositionYawPitch({2, 1.5, 1.25}, 0), false}};
  VisibilityOptions options;
  const SurfaceVisibility visibility = ComputeSurfaceVisibility(scene, camera, options);
  const MeshSurface surface(room);
  auto seen = [&](const Eigen::Vector3d& p) { return SurfaceSeen(surface, visibility, p); };
  EXPECT_TRUE(seen({3.99, 1.5, 1.25}));
  EXPECT_FALSE(seen({0.01, 1.5, 1.25}));   // behind the camera
  EXPECT_FALSE(seen({3.99, 0.01, 1.25}));  // 2 m along the wall at 2 m: 45 degrees, outside the 30 degree half-field
  // The same camera with a 1.5 m range sees nothing (the wall is 2 m away).
  options.camera.far = 1.5;
  EXPECT_EQ(ComputeSurfaceVisibility(scene, camera, options).VisibleArea(), 0.0);
  // Bad input: a NaN viewpoint, a bad cell size.
  std::vector<Viewpoint> bad = camera;
  bad[0].pose.position.x() = NAN;
  EXPECT_THROW(ComputeSurfaceVisibility(scene, bad), std::invalid_argument);
  VisibilityOptions bad_options;
  bad_options.cell_size = 0;
  EXPECT_THROW(ComputeSurfaceVisibility(scene, camera, bad_options), std::invalid_argument);
}

TEST(SurfaceCellsTest, CellsTileEachTriangle) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  const SurfaceCells cells(mesh, 0.26);  // longest edge 1.414 -> k = 6
  EXPECT_EQ(cells.Subdivisions(0), 6);
  double area = 0;
  std::size_t count = 0;
  for (std::size_t c = 0; c < cells.cell_number_count(); ++c)
    if (cells.IsCell(c)) {
      area += cells.Area(c);
      ++count;
      const auto corners = cells.Corners(c);
      // The centroid of a cell lies in that cell.
      EXPECT_EQ(cells.CellOf(0, (corners[0] + corners[1] + corners[2]) / 3.0), c);
    }
  EXPECT_EQ(count, 36u);
  EXPECT_NEAR(area, 0.5, 1e-12);
  // A point off the plane belongs to the cell below it.
  EXPECT_EQ(cells.CellOf(0, {0.05, 0.05, 0.3}), cells.CellOf(0, {0.05, 0.05, 0}));
  EXPECT_THROW(SurfaceCells(mesh, -1), std::invalid_argument);
}

}  // namespace
}  // namespace scenic
