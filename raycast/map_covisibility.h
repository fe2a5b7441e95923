// How much of what one camera would see the other would see too, predicted from the map alone:
// what a planner can know about whether a stereo pair it is about to form can be matched (the
// experiment's recon/covisibility.h measures the same on the rendered truth, afterwards).
#pragma once

#include "geometry/types.h"
#include "geometry/voxel_map.h"

namespace scenic {

struct MapCovisibilityOptions {
  int rays_x = 16, rays_y = 12;  // the left camera's ray grid (cell centres, as the NBV cost's)
  void Check() const;            // throws std::invalid_argument naming the field
};

// The share of the left camera's rays whose first occupied voxel (within [near, far]; unobserved
// space counts as transparent: OctoMap's castRay with ignoreUnknownCells) the right camera sees
// too: in front of it within [near, far], inside its image, not hidden (its own ray towards the
// voxel stops in that voxel or one next to it), and not through the opposite face of the voxel
// (the map's walls are one voxel thick: that would be the other side of the wall). Rays that meet no occupied voxel count in the
// denominator: a view of nothing known is no view the pair can be predicted to share. 0 for an
// empty map. Non-finite poses: std::invalid_argument.
double MapCovisibleShare(const VoxelMap& map, const Pose& left, const Pose& right, const PinholeCamera& camera,
                         const MapCovisibilityOptions& options = {});

}  // namespace scenic
