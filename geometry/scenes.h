// Built-in synthetic scenes (metres, Z up).
#pragma once

#include "geometry/mesh.h"

namespace scenic {

// A furnished room of 6 x 5 x 2.7 m with its floor corner at the origin: floor, walls and
// ceiling as 10 cm slabs, plus a table with legs, a shelf with boards, a cabinet, a pillar and a
// thin pole, placed so that some surfaces are hidden from the middle of the room.
TriangleMesh MakeDefaultRoom();

}  // namespace scenic
