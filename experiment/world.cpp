#include "experiment/world.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "experiment/world_cache.h"

namespace scenic {

DatasetOptions DatasetFor(const ExperimentOptions& options) {
  DatasetOptions d = options.dataset;
  if (options.mission.goal_space == StateSpace::kSe2 || options.mission.plan_space == StateSpace::kSe2) {
    d.fixed_height = true;
    d.height = options.mission.camera_height;
  }
  return d;
}

std::size_t CentralPose(const AlignedBox& region, const std::vector<Pose>& dataset) {
  const Eigen::Vector3d centre = 0.5 * (region.min + region.max);
  std::size_t first = 0;
  for (std::size_t i = 1; i < dataset.size(); ++i)
    if ((dataset[i].position - centre).norm() < (dataset[first].position - centre).norm()) first = i;
  return first;
}

bool MeetsSnapTargets(const SnapErrors& snapping) {
  return snapping.position_median <= kSnapPositionTarget && snapping.rotation_median <= kSnapRotationTarget;
}

std::vector<Viewpoint> GroundTruthViewpoints(const std::vector<Pose>& dataset, const ReachableSpace& space,
                                             bool free_poses, std::size_t max_cameras) {
  std::vector<Viewpoint> views;
  const std::size_t every = std::max<std::size_t>(1, (dataset.size() + max_cameras - 1) / std::max<std::size_t>(1, max_cameras));
  for (std::size_t i = 0; i < dataset.size(); i += every) views.push_back({dataset[i], false});
  if (free_poses)
    for (const Eigen::Vector3d& node : space.nodes) {
      const Eigen::Vector3d cell = node / space.spacing;
      auto on_lattice = [](double c) { return std::llround(c) % 3 == 0; };
      if (on_lattice(cell.x()) && on_lattice(cell.y()) && on_lattice(cell.z()))
        views.push_back({Pose::FromPositionYawPitch(node, 0), true});
    }
  return views;
}

namespace {

std::string Where(const Eigen::Vector3d& p) {
  std::ostringstream text;
  text << std::fixed << std::setprecision(2) << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return text.str();
}

// The start poses against the scene, before anything is computed: inside the region, clear of
// the mesh by the dataset's clearance (what every dataset pose keeps), at the camera height in SE(2).
void CheckStartPoses(const ExperimentOptions& options, const MeshSurface& surface, const AlignedBox& region,
                     const DatasetOptions& d) {
  for (std::size_t k = 0; k < options.start.size(); ++k) {
    const Eigen::Vector3d& p = options.start[k].position;
    const std::string name = "start pose " + std::to_string(k + 1) + " " + Where(p);
    if (!Contains(region, p))
      throw std::invalid_argument(name + " lies outside the region " + Where(region.min) + " - " + Where(region.max));
    const double distance = surface.Distance(p);
    if (distance < d.clearance) {
      std::ostringstream text;
      text << name << " is " << std::setprecision(3) << distance << " m from the mesh (inside or against geometry); "
           << "it must be at least " << d.clearance << " m from it";
      throw std::invalid_argument(text.str());
    }
    if (d.fixed_height && std::abs(p.z() - d.height) > 1e-6) {
      std::ostringstream text;
      text << name << ": a ground robot's camera is at " << d.height << " m (--camera-height), not " << p.z();
      throw std::invalid_argument(text.str());
    }
  }
}

// The reachable space against the scene: some free space, closed by the mesh unless a region
// was given, and every start pose in it.
void CheckReachable(const ExperimentOptions& options, const ReachableSpace& reachable, double clearance) {
  if (reachable.nodes.empty()) {
    std::ostringstream text;
    text << "the scene has no free space " << clearance << " m from its mesh" << (options.mission.region ? " inside --bounds" : "");
    throw std::invalid_argument(text.str());
  }
  if (reachable.open_at && !options.mission.region)
    throw std::invalid_argument("the scene is not closed: its free space reaches the mesh's bounding box at " +
                                Where(*reachable.open_at) +
                                ", where rays leave the scene; give --bounds xmin,ymin,zmin,xmax,ymax,zmax for the region to explore");
  for (std::size_t k = 0; k < options.start.size(); ++k) {
    const Eigen::Vector3d& p = options.start[k].position;
    double nearest = INFINITY;
    for (const Eigen::Vector3d& node : reachable.nodes) nearest = std::min(nearest, (node - p).norm());
    if (nearest > reachable.spacing)
      throw std::invalid_argument("start pose " + std::to_string(k + 1) + " " + Where(p) +
                                  " is not reachable from start pose 1: no free path joins them");
  }
}

// The dataset grown until snapping meets the targets (ExperimentOptions::dataset_scaling): the
// position error falls with the cube root of the poses per volume, so each round multiplies the
// poses by the cube of the worse ratio to its target (at least 1.5x), with a fifth more to spare.
void ScaleDataset(const TriangleMesh& mesh, const MeshSurface& surface, const ExperimentOptions& options,
                  const ReachableSpace& reachable, DatasetOptions* d, std::vector<Pose>* dataset, SnapErrors* snapping) {
  const double* height = d->fixed_height ? &d->height : nullptr;
  *snapping = MeasureSnapping(*dataset, reachable, surface, d->clearance, options.snap_rotation_weight, 10000, 7, height);
  for (int round = 0; options.dataset_scaling && round < 4 && !MeetsSnapTargets(*snapping) && d->poses < kMaxDatasetPoses; ++round) {
    const double ratio = std::max(snapping->position_median / kSnapPositionTarget, snapping->rotation_median / kSnapRotationTarget);
    const double factor = std::max(1.5, 1.2 * ratio * ratio * ratio);
    const int poses = int(std::min<double>(kMaxDatasetPoses, std::ceil(d->poses * factor)));
    std::cerr << "[experiment] dataset: " << d->poses << " poses snap within " << std::setprecision(3)
              << snapping->position_median << " m / " << snapping->rotation_median * 180 / M_PI << " deg (median); "
              << poses << " poses next\n";
    d->poses = poses;
    *dataset = MakeDataset(mesh, surface, *d);
    *snapping = MeasureSnapping(*dataset, reachable, surface, d->clearance, options.snap_rotation_weight, 10000, 7, height);
  }
}

}  // namespace

World::World(const TriangleMesh& m, const ExperimentOptions& options)
    : mesh(m), region(SceneRegion(m, options.mission.region)), render_scene(device, m), surface(m), dataset_options(DatasetFor(options)) {
  const auto t0 = std::chrono::steady_clock::now();
  DatasetOptions& d = dataset_options;
  d.region = options.mission.region;
  camera.far = 8.0;
  CheckStartPoses(options, surface, region, d);
  const std::string key = options.world_cache.empty() ? std::string() : WorldCacheKey(m, options);
  const std::filesystem::path cache_file = key.empty() ? std::filesystem::path() : WorldCacheFile(options.world_cache, key);
  const bool hit = !key.empty() && Restore(cache_file, key);
  if (hit) CheckReachable(options, reachable, d.clearance);
  else BuildDataset(options);
  if (!MeetsSnapTargets(random_snapping))
    std::cerr << "[experiment] warning: the dataset's snapping misses its targets (" << kSnapPositionTarget << " m, "
              << kSnapRotationTarget * 180 / M_PI << " deg); summary.json says so\n";
  const std::vector<Viewpoint> views = GroundTruthViewpoints(dataset, reachable, !options.snap_to_dataset);
  truth_viewpoints = views.size();
  VisibilityOptions visibility_options;
  visibility_options.cell_size = options.visibility_cell;
  visibility_options.camera = camera;
  visibility = ComputeSurfaceVisibility(render_scene, views, visibility_options);
  if (!hit) {
    // The samples depend on the dataset seed, not the run seed: every seed scores against one truth.
    std::vector<Eigen::Vector3d> samples = SampleSurface(m, 400.0, d.seed);
    if (options.mission.region)
      samples.erase(std::remove_if(samples.begin(), samples.end(), [this](const Eigen::Vector3d& p) { return !InRegion(p); }),
                    samples.end());
    mesh_samples = samples.size();
    truth = VisibleSamples(render_scene, surface, views, samples, visibility_options);
    cache = key.empty() ? "off" : "built";
    if (!key.empty()) Store(cache_file, key);
  }
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cerr << "[experiment] ground truth: " << truth.size() << " of " << mesh_samples << " mesh samples visible from "
            << views.size() << " viewpoints; dataset of " << dataset.size() << " poses, random poses snap within "
            << std::setprecision(3) << random_snapping.position_median << " m / "
            << random_snapping.rotation_median * 180 / M_PI << " deg (median); " << seconds << " s"
            << (hit ? " (from the world cache)" : "") << "\n";
}

// The dataset, the reachable space (the checks on it before anything expensive) and the scaling.
void World::BuildDataset(const ExperimentOptions& options) {
  DatasetOptions& d = dataset_options;
  if (!options.start.empty()) {  // the start's free space first: a wrong scene fails before the dataset
    reachable = FindReachableSpace(mesh, surface, options.start.front().position, d.clearance, 0.1, options.mission.region);
    CheckReachable(options, reachable, d.clearance);
  }
  dataset = MakeDataset(mesh, surface, d);
  if (options.start.empty()) {
    reachable = FindReachableSpace(mesh, surface, dataset[CentralPose(region, dataset)].position, d.clearance, 0.1, options.mission.region);
    CheckReachable(options, reachable, d.clearance);
  }
  ScaleDataset(mesh, surface, options, reachable, &d, &dataset, &random_snapping);
}

bool World::Restore(const std::filesystem::path& file, const std::string& key) {
  std::string why_not;
  std::optional<WorldCacheEntry> entry = LoadWorldCache(file, key, &why_not);
  if (!entry) {
    if (std::filesystem::exists(file))
      std::cerr << "[experiment] world cache: " << file.string() << " not used: " << why_not << "; computing the world again\n";
    return false;
  }
  dataset = std::move(entry->dataset);
  dataset_options.poses = entry->dataset_poses;
  reachable = std::move(entry->reachable);
  random_snapping = entry->random_snapping;
  truth = std::move(entry->truth);
  mesh_samples = entry->mesh_samples;
  cache = "hit";
  return true;
}

void World::Store(const std::filesystem::path& file, const std::string& key) const {
  WorldCacheEntry entry{dataset, dataset_options.poses, reachable, random_snapping, truth, mesh_samples, truth_viewpoints};
  try {
    SaveWorldCache(file, key, entry);
  } catch (const std::exception& e) {  // the cache only saves time: the run goes on without it
    std::cerr << "[experiment] warning: the world cache was not written: " << e.what() << "\n";
  }
}

bool World::InRegion(const Eigen::Vector3d& p) const { return Contains(region, p); }

}  // namespace scenic
