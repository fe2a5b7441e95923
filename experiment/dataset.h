// The experiment's pose-dense dataset (section 4.1.1: "extremely dense in the pose space, as we
// move the camera multiple times over the same area but with different orientation"), the
// reachable free space of a scene, and snapping planned poses to the dataset.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/types.h"

namespace scenic {

struct DatasetOptions {
  int poses = 40000;            // evenly spaced along the route (the paper's dataset has 8500 images)
  double clearance = 0.25;      // m from the mesh: a 0.2 m robot radius plus margin
  int sweeps = 72;              // passes over the whole scene, alternately along x and along y
  double lane_spacing = 0.4;    // m between the lanes of a sweep (successive sweeps interleave)
  double yaw_period = 20.0;     // m of flight per full turn of the camera (consecutive poses stay matchable)
  double height_period = 6.0;   // m along a lane per full up-and-down of the height
  double max_pitch = 0.17;      // rad (10 degrees): the pitch oscillates within +-max_pitch
  double pitch_period = 7.0;    // m of flight per full pitch oscillation
  bool fixed_height = false;    // ground robots: every pose at `height`, pitch 0
  double height = 0.5;          // m, with fixed_height
  std::uint64_t seed = 1;       // lane heights' phases; the dataset is the same for every run seed
  std::optional<AlignedBox> region;  // fly only inside it (with the scene's bounds); default: the scene's bounds
  void Check() const;           // throws std::invalid_argument naming the field
};

// A smooth flight that passes every region of the scene `sweeps` times: serpentine lanes, along x
// in even sweeps and along y in odd ones, each sweep's lanes shifted by a golden-ratio fraction of
// the spacing; along each lane the height rises and falls between the floor and the ceiling
// clearance (a random phase per lane), the camera turns steadily (one turn per yaw_period, with a
// golden-angle offset per sweep) and pitches within +-max_pitch. Route samples closer than the
// clearance to the mesh are left out (the route skips through furniture). Poses are evenly
// spaced over the kept samples, in route order. Deterministic for the options.
// Throws std::runtime_error if the scene has no free space for it.
std::vector<Pose> MakeDataset(const TriangleMesh& scene, const MeshSurface& surface, const DatasetOptions& options);

// The scene's bounding box cut to `region` when one is given. Throws std::invalid_argument when
// they do not overlap.
AlignedBox SceneRegion(const TriangleMesh& scene, const std::optional<AlignedBox>& region);

// The free space an agent can reach: nodes of a regular grid (spacing `spacing`) inside the
// scene's bounds (cut to `region`) at least `clearance` from the mesh, 6-connected to the node
// nearest `start`.
struct ReachableSpace {
  std::vector<Eigen::Vector3d> nodes;
  double spacing = 0.1;
  // A reachable node lies on the grid's outer layer: the free space is not closed by the mesh
  // inside the box (an open mesh, or a region cut through free space). The first such node.
  std::optional<Eigen::Vector3d> open_at;
};
ReachableSpace FindReachableSpace(const TriangleMesh& scene, const MeshSurface& surface, const Eigen::Vector3d& start,
                                  double clearance, double spacing, const std::optional<AlignedBox>& region = {});

// The dataset pose nearest to `pose` by position distance + rotation_weight x rotation angle
// (metres per radian), other than `*exclude` when given (a planned move snaps to the nearest pose
// other than the agent's own). Linear scan.
const Pose& SnapToDataset(const std::vector<Pose>& dataset, const Pose& pose, double rotation_weight,
                          const Pose* exclude = nullptr);

// Median and 90th percentile of the position (m) and rotation (rad) errors of snapping.
struct SnapErrors {
  std::size_t count = 0;
  double position_median = 0, position_p90 = 0, rotation_median = 0, rotation_p90 = 0;
};
SnapErrors SummariseSnapErrors(std::vector<double> position_errors, std::vector<double> rotation_errors);

// Snapping `count` random planned poses: uniform in the reachable space (a random node, jittered
// within its grid cell, kept if still `clearance` from the mesh), random yaw, pitch 0 (or at the
// fixed height of a ground dataset). In parallel; deterministic for the seed.
SnapErrors MeasureSnapping(const std::vector<Pose>& dataset, const ReachableSpace& space, const MeshSurface& surface,
                           double clearance, double rotation_weight, int count, std::uint64_t seed,
                           const double* fixed_height = nullptr);

}  // namespace scenic
