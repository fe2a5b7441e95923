// The user-geometry callbacks of the map scene (map_scene_intersect.cpp), which the scene's
// build (map_scene.cpp) registers with Embree; not part of the public interface.
#pragma once

#include <embree3/rtcore.h>

namespace scenic::map_scene_detail {

// The bounds of one run of boxes (a primitive of a chunk's user geometry).
void RunBounds(const RTCBoundsFunctionArguments* args);
// The first box of a run each active ray enters, within its [tnear, tfar] (ties ranked as the
// single scene's primitive order).
void BoxIntersect(const RTCIntersectFunctionNArguments* args);

}  // namespace scenic::map_scene_detail
