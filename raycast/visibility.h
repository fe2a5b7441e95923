// Which parts of a mesh some camera sees: the visible surface that the experiment's ground truth
// and metrics use (design.md, Metrics). A point of the surface is seen by a viewpoint when it is
// on the front side of the cell's triangle (by its winding),
// within the camera's depth range [near, far] and image (an omnidirectional viewpoint: within
// `far` in any direction), and unoccluded (an Embree occlusion ray from the probe, lifted
// `offset` off the face, to the camera centre hits nothing).
//
// Two uses, two resolutions: the ground truth keeps exactly the samples some viewpoint sees
// (VisibleSamples); the error of a reconstructed point asks whether the cell of its closest
// surface point is visible (ComputeSurfaceVisibility), a cell being visible when one of its probe
// points (its centroid and its corners pulled 10 % towards the centroid) is seen. Probing corners
// makes the cells conservative towards "visible" along occlusion boundaries (a cell half under a
// cabinet counts as seen), so a point on a seen face is not made an outlier by the cell size, while
// no ground-truth sample lies on an unseen face. Deterministic: each flag is an "any" over
// viewpoints, whatever their order.
#pragma once

#include <vector>

#include "geometry/metrics.h"
#include "geometry/surface_cells.h"
#include "geometry/types.h"
#include "raycast/mesh_scene.h"

namespace scenic {

struct Viewpoint {
  Pose pose;
  bool omnidirectional = false;  // sees in every direction (a free-space viewpoint), else the camera's frustum
};

struct VisibilityOptions {
  double cell_size = 0.05;  // m: longest cell edge (the ground truth's 400 samples/m^2 are 5 cm apart)
  double offset = 1e-4;     // m: the occlusion ray starts this far off the face, towards the viewpoint
  PinholeCamera camera;     // image and depth range of the non-omnidirectional viewpoints; `far` for all
  void Check() const;       // throws std::invalid_argument naming the field
};

// The visibility of the cells of `scene`'s mesh from `viewpoints`, each cell cast on first use.
// `scene` must outlive the result (it holds a copy of the viewpoints). Throws
// std::invalid_argument on a non-finite viewpoint or bad options.
SurfaceVisibility ComputeSurfaceVisibility(const MeshScene& scene, const std::vector<Viewpoint>& viewpoints,
                                           const VisibilityOptions& options = {});

// The samples (points on `scene`'s mesh, such as SampleSurface's) that some viewpoint sees, in
// their order. `surface` is the same mesh's distance structure (it finds each sample's triangle).
std::vector<Eigen::Vector3d> VisibleSamples(const MeshScene& scene, const MeshSurface& surface,
                                            const std::vector<Viewpoint>& viewpoints,
                                            const std::vector<Eigen::Vector3d>& samples,
                                            const VisibilityOptions& options = {});

}  // namespace scenic
