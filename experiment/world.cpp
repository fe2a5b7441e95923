#include "experiment/world.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>

namespace scenic {

DatasetOptions DatasetFor(const ExperimentOptions& options) {
  DatasetOptions d = options.dataset;
  if (options.goal_space == StateSpace::kSe2 || options.plan_space == StateSpace::kSe2) {
    d.fixed_height = true;
    d.height = options.camera_height;
  }
  return d;
}

std::size_t CentralPose(const TriangleMesh& mesh, const std::vector<Pose>& dataset) {
  const AlignedBox bounds = mesh.Bounds();
  const Eigen::Vector3d centre = 0.5 * (bounds.min + bounds.max);
  std::size_t first = 0;
  for (std::size_t i = 1; i < dataset.size(); ++i)
    if ((dataset[i].position - centre).norm() < (dataset[first].position - centre).norm()) first = i;
  return first;
}

std::vector<Viewpoint> GroundTruthViewpoints(const std::vector<Pose>& dataset, const ReachableSpace& space,
                                             bool free_poses) {
  std::vector<Viewpoint> views;
  for (const Pose& p : dataset) views.push_back({p, false});
  if (free_poses)
    for (const Eigen::Vector3d& node : space.nodes) {
      const Eigen::Vector3d cell = node / space.spacing;
      auto on_lattice = [](double c) { return std::llround(c) % 3 == 0; };
      if (on_lattice(cell.x()) && on_lattice(cell.y()) && on_lattice(cell.z()))
        views.push_back({Pose::FromPositionYawPitch(node, 0), true});
    }
  return views;
}

World::World(const TriangleMesh& m, const ExperimentOptions& options) : World(m, options, DatasetFor(options)) {}

World::World(const TriangleMesh& m, const ExperimentOptions& options, const DatasetOptions& d)
    : mesh(m), render_scene(device, m), surface(m), dataset(MakeDataset(m, surface, d)) {
  const auto t0 = std::chrono::steady_clock::now();
  camera.far = 8.0;
  reachable = FindReachableSpace(m, surface, dataset[CentralPose(m, dataset)].position, d.clearance, 0.1);
  const std::vector<Viewpoint> views = GroundTruthViewpoints(dataset, reachable, !options.snap_to_dataset);
  VisibilityOptions visibility_options;
  visibility_options.cell_size = options.visibility_cell;
  visibility_options.camera = camera;
  visibility = ComputeSurfaceVisibility(render_scene, views, visibility_options);
  // The samples depend on the dataset seed, not the run seed: every seed scores against one truth.
  const std::vector<Eigen::Vector3d> samples = SampleSurface(m, 400.0, d.seed);
  mesh_samples = samples.size();
  truth = VisibleSamples(render_scene, surface, views, samples, visibility_options);
  random_snapping = MeasureSnapping(dataset, reachable, surface, d.clearance, options.snap_rotation_weight, 10000, 7,
                                    d.fixed_height ? &d.height : nullptr);
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cerr << "[experiment] ground truth: " << truth.size() << " of " << mesh_samples << " mesh samples visible from "
            << views.size() << " viewpoints; dataset of " << dataset.size() << " poses, random poses snap within "
            << std::setprecision(3) << random_snapping.position_median << " m / "
            << random_snapping.rotation_median * 180 / M_PI << " deg (median); " << seconds << " s\n";
}

}  // namespace scenic
