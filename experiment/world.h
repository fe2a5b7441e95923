// The simulated world of one experiment: the scene's meshes for rendering and for the metrics,
// the pose-dense dataset, the reachable free space, and the ground truth (the visible surface
// and its samples). Built once per experiment and shared, read-only, by every run.
#pragma once

#include <vector>

#include "experiment/dataset.h"
#include "experiment/experiment.h"
#include "geometry/mesh.h"
#include "geometry/metrics.h"
#include "geometry/types.h"
#include "raycast/embree_device.h"
#include "raycast/mesh_scene.h"
#include "raycast/visibility.h"

namespace scenic {

struct World {
  const TriangleMesh& mesh;
  EmbreeDevice device;
  MeshScene render_scene;
  MeshSurface surface;
  PinholeCamera camera;
  std::vector<Pose> dataset;
  ReachableSpace reachable;
  SurfaceVisibility visibility;         // the visible surface: point errors look their cells up
  std::vector<Eigen::Vector3d> truth;   // the visible ground-truth samples
  std::size_t mesh_samples = 0;         // samples of the whole mesh (truth keeps the visible ones)
  SnapErrors random_snapping;           // snapping 10,000 random reachable poses
  double seconds = 0;                   // to build all this

  World(const TriangleMesh& mesh, const ExperimentOptions& options);

 private:
  World(const TriangleMesh& mesh, const ExperimentOptions& options, const DatasetOptions& dataset_options);
};

// The dataset for the options: a ground robot's (SE(2)) at the camera height, else a flight.
DatasetOptions DatasetFor(const ExperimentOptions& options);

// The dataset pose nearest the middle of the scene: where the initial pair starts.
std::size_t CentralPose(const TriangleMesh& mesh, const std::vector<Pose>& dataset);

// The viewpoints that define the visible surface: every dataset camera, and with --poses free
// also omnidirectional viewpoints every 0.3 m of the reachable free space (agents may then stand
// anywhere there and look anywhere).
std::vector<Viewpoint> GroundTruthViewpoints(const std::vector<Pose>& dataset, const ReachableSpace& space,
                                             bool free_poses);

}  // namespace scenic
