#include "geometry/scenes.h"

namespace scenic {

TriangleMesh MakeClosedRoom(const Eigen::Vector3d& inner, double t) {
  const double lx = inner.x(), ly = inner.y(), lz = inner.z();
  TriangleMesh room;
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) {
    room.Append(MakeBox({x0, y0, z0}, {x1, y1, z1}));
  };
  box(-t, -t, -t, lx + t, ly + t, 0);        // floor
  box(-t, -t, lz, lx + t, ly + t, lz + t);   // ceiling
  box(-t, -t, 0, 0, ly + t, lz);             // wall x = 0
  box(lx, -t, 0, lx + t, ly + t, lz);        // wall x = lx
  box(0, -t, 0, lx, 0, lz);                  // wall y = 0
  box(0, ly, 0, lx, ly + t, lz);             // wall y = ly
  return room;
}

TriangleMesh MakeDefaultRoom() {
  const double lx = 6.0, ly = 5.0, lz = 2.7;
  TriangleMesh room = MakeClosedRoom({lx, ly, lz}, 0.1);
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) {
    room.Append(MakeBox({x0, y0, z0}, {x1, y1, z1}));
  };
  // Table: top and four legs.
  box(1.0, 3.0, 0.72, 2.2, 3.8, 0.76);
  for (double x : {1.05, 2.11})
    for (double y : {3.05, 3.71}) box(x, y, 0, x + 0.04, y + 0.04, 0.72);
  // Shelf against the y = 5 wall: two sides and four boards (depth 0.35 m).
  box(3.5, 4.6, 0, 3.53, 4.95, 1.8);
  box(4.77, 4.6, 0, 4.8, 4.95, 1.8);
  for (double z : {0.1, 0.6, 1.1, 1.6}) box(3.53, 4.6, z, 4.77, 4.95, z + 0.025);
  // Cabinet in a corner and a pillar that hides part of the x = 6 wall.
  box(5.2, 0.2, 0, 5.8, 1.0, 1.2);
  box(4.3, 2.2, 0, 4.7, 2.6, lz);
  // A thin pole (something thin).
  box(2.8, 1.2, 0, 2.83, 1.23, 1.9);
  // A round bin next to the table (the cylinder).
  room.Append(MakeCylinder({0.55, 4.4, 0}, 0.2, 0.55));
  return room;
}

TriangleMesh MakeGalleryScene() {
  const double ly = 4.0, lz = 3.0;
  TriangleMesh hall = MakeClosedRoom({8.0, ly, lz}, 0.1);
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) {
    hall.Append(MakeBox({x0, y0, z0}, {x1, y1, z1}));
  };
  // Partition walls: one from the y = 0 wall, one from the y = 4 wall, leaving 1.6 m openings.
  box(2.6, 0, 0, 2.72, 2.4, 2.2);
  box(5.3, 1.6, 0, 5.42, ly, 2.2);
  // A round column, a bench, a display case on four legs and a low plinth.
  hall.Append(MakeCylinder({1.3, 2.8, 0}, 0.25, lz, 32));
  box(3.4, 3.3, 0, 4.8, 3.7, 0.45);
  box(6.3, 0.6, 0.9, 7.3, 1.3, 1.3);
  for (double x : {6.3, 7.26})
    for (double y : {0.6, 1.26}) box(x, y, 0, x + 0.04, y + 0.04, 0.9);
  box(3.8, 0.8, 0, 4.4, 1.4, 0.3);
  return hall;
}

}  // namespace scenic
