// Classic frontier exploration (Yamauchi, "A frontier-based approach for autonomous exploration",
// CIRA 1997), as a peer of the scenic planner: the map's frontier voxels (unobserved voxels next
// to known empty space) are clustered into connected components; the nearest cluster with a
// free viewpoint is chosen, its best viewpoint (of candidates around it, the one whose camera
// sees most of the cluster's voxels) is the goal, and OMPL's RRT* plans there; only the first
// step is executed (the execution rule).
//
// An exploration planner: PlanRequest::goal is ignored; the chosen viewpoint ends the path.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "geometry/navigability.h"
#include "geometry/voxel_map.h"
#include "planning/planner.h"
#include "planning/state_space.h"
#include "planning/execution.h"

namespace scenic {
class DenseStateGrid;
}

namespace scenic {

struct FrontierCluster {
  std::vector<std::uint64_t> voxels;  // packed keys
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
};

// The connected components (26-neighbourhood) of the map's frontier voxels with at least
// `min_size` voxels, largest first (ties by smallest key): deterministic.
std::vector<FrontierCluster> ClusterFrontier(const VoxelMap& map, int min_size);

struct FrontierOptions {
  int min_cluster_size = 10;        // voxels: smaller clusters are noise (reconstruction holes)
  std::vector<double> view_distances = {1.0, 1.5, 2.0};  // m from the cluster's centroid
  int view_bearings = 16;           // candidate directions around the centroid
  int max_clusters_tried = 5;       // nearest first, until one can be planned to
  double view_range = 3.0;          // m: a cluster voxel counts as seen within this range
  PinholeCamera camera;
  StateSpaceOptions state_space;
  NavigabilityOptions navigability;
  double range = ExecutionRule{}.step;  // RRT*'s range (Delta_q)
  std::uint64_t seed = 1;
  void Check() const;
};

// Thread safety: one Solve at a time (OMPL inside: one planning call per process at a time).
class FrontierPlanner : public Planner {
 public:
  FrontierPlanner(const VoxelMap& map, const FrontierOptions& options);
  ~FrontierPlanner() override;
  std::string name() const override { return "frontier"; }
  bool goal_directed() const override { return false; }
  // kNoPath when no cluster has a free viewpoint the planner reaches (exploration is done or
  // blocked); otherwise RRT*'s result towards the chosen viewpoint.
  PlanResult Solve(const PlanRequest& request) override;
  void Clear() override {}
  // The viewpoint chosen for a cluster: nullopt when no candidate is free.
  std::optional<Pose> BestViewpoint(const FrontierCluster& cluster) const;

 private:
  int VisibleVoxels(const Pose& view, const FrontierCluster& cluster) const;

  const VoxelMap& map_;
  FrontierOptions options_;
  Navigability navigability_;
  std::unique_ptr<DenseStateGrid> grid_;  // line of sight to the cluster's voxels
};

}  // namespace scenic
