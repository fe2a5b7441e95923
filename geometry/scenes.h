// Built-in synthetic scenes (metres, Z up).
#pragma once

#include "geometry/mesh.h"

namespace scenic {

// An empty closed room: floor, ceiling and four walls as slabs `wall` thick (outward-facing
// boxes), the inner corner at the origin, `inner` its inner size.
TriangleMesh MakeClosedRoom(const Eigen::Vector3d& inner, double wall);

// A furnished room of 6 x 5 x 2.7 m with its floor corner at the origin: floor, walls and
// ceiling as 10 cm slabs, plus a table with legs, a shelf with boards, a cabinet, a pillar and a
// thin pole and a round bin, placed so that some surfaces are hidden from the middle of the room.
TriangleMesh MakeDefaultRoom();

// A second scene with a different layout, for checking that results are not tied to the room: a
// hall of 8 x 4 x 3 m split by two partition walls with openings, with a round column, a bench,
// a display case on legs and a low plinth, corner at the origin.
TriangleMesh MakeGalleryScene();

}  // namespace scenic
