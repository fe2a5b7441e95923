// The simulated world of one experiment: the scene's meshes for rendering and for the metrics,
// the pose-dense dataset, the reachable free space, and the ground truth (the visible surface
// and its samples). Built once per experiment and shared, read-only, by every run.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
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

// What snapping a random reachable pose to the dataset should cost at the median, on every scene
// (the built-in room and gallery meet both at 40,000 poses); ExperimentOptions::dataset_scaling
// grows a dataset that does not, up to kMaxDatasetPoses.
constexpr double kSnapPositionTarget = 0.12;               // m
constexpr double kSnapRotationTarget = 20.0 * M_PI / 180;  // rad
constexpr int kMaxDatasetPoses = 600000;

bool MeetsSnapTargets(const SnapErrors& snapping);

struct World {
  const TriangleMesh& mesh;
  AlignedBox region;                    // the mesh's bounds cut to ExperimentOptions::bounds
  EmbreeDevice device;
  MeshScene render_scene;
  MeshSurface surface;
  PinholeCamera camera;
  std::vector<Pose> dataset;
  ReachableSpace reachable;
  SurfaceVisibility visibility;         // the visible surface: point errors look their cells up
  std::vector<Eigen::Vector3d> truth;   // the visible ground-truth samples
  std::size_t mesh_samples = 0;         // samples of the whole mesh (truth keeps the visible ones)
  std::size_t truth_viewpoints = 0;     // the viewpoints they were seen from (GroundTruthViewpoints)
  SnapErrors random_snapping;           // snapping 10,000 random reachable poses
  DatasetOptions dataset_options;       // what the dataset was made with (poses after scaling)
  double seconds = 0;                   // to build all this
  // Where the dataset and the ground truth came from (experiment/world_cache.h): "hit" (loaded
  // from ExperimentOptions::world_cache), "built" (computed and stored there) or "off".
  std::string cache = "off";

  // Every check a scene can fail is made here, before the expensive ground truth, with a message
  // naming what is wrong (std::invalid_argument): a region outside the mesh, a start pose outside
  // the region, against or inside geometry, or not reachable from the first agent's; no free
  // space; free space that the mesh does not close (without ExperimentOptions::bounds).
  World(const TriangleMesh& mesh, const ExperimentOptions& options);
  bool InRegion(const Eigen::Vector3d& point) const;  // inside `region` (boundary included)

 private:
  void BuildDataset(const ExperimentOptions& options);
  bool Restore(const std::filesystem::path& file, const std::string& key);  // false: not cached
  void Store(const std::filesystem::path& file, const std::string& key) const;
};

// The dataset for the options: a ground robot's (SE(2)) at the camera height, else a flight.
DatasetOptions DatasetFor(const ExperimentOptions& options);

// The dataset pose nearest the middle of the region: where the initial pair starts.
std::size_t CentralPose(const AlignedBox& region, const std::vector<Pose>& dataset);

// The most dataset cameras the visible surface is computed from. A surface sample no camera sees
// is tested against every camera on its front side, so the ground truth's cost grows with
// samples x cameras: on the house (900 k samples, 360 k poses after scaling) that is hours. A
// scaled dataset's cameras are taken every k-th along the route (the built-in room and gallery,
// at 40,000 poses, keep them all); docs/performance.md, "Scale", measures what the subsample changes.
constexpr std::size_t kMaxTruthCameras = 40000;

// The viewpoints that define the visible surface: the dataset's cameras (every k-th of a dataset
// over kMaxTruthCameras), and with --poses free also omnidirectional viewpoints every 0.3 m of the
// reachable free space (agents may then stand anywhere there and look anywhere).
std::vector<Viewpoint> GroundTruthViewpoints(const std::vector<Pose>& dataset, const ReachableSpace& space,
                                             bool free_poses, std::size_t max_cameras = kMaxTruthCameras);

}  // namespace scenic
