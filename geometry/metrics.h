// Reconstruction metrics of section 4.1.3 against a ground-truth mesh.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "geometry/mesh.h"

namespace scenic {

struct MetricsOptions {
  double inlier_threshold = 0.05;  // d_i, metres (0.05 offline, 0.10 online)
  void Check() const;
};

struct ReconstructionMetrics {
  std::size_t reconstructed_points = 0;
  std::size_t ground_truth_samples = 0;
  double outlier_ratio = 0;       // fraction of reconstructed points farther than d_i from the surface
  double mean_inlier_error = 0;   // mean point-to-surface distance over the inliers (0 if none)
  double coverage = 0;            // fraction of ground-truth samples within d_i of a reconstructed point
};

// Geometric queries on a mesh's surface (CGAL AABB tree): point-to-triangle distance and the
// first hit of a ray. Built once, then queried from many threads.
// Thread safety: every method is const and safe to call concurrently.
class MeshSurface {
 public:
  explicit MeshSurface(const TriangleMesh& mesh);
  ~MeshSurface();
  double Distance(const Eigen::Vector3d& point) const;
  // Distances of many points, in parallel (TBB).
  std::vector<double> Distances(const std::vector<Eigen::Vector3d>& points) const;
  // Distance along the unit `direction` to the first surface hit within max_range, if any.
  std::optional<double> CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                double max_range) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The three metrics. Distances to the surface use `surface`; coverage uses a CGAL kd-tree over
// the reconstructed points. Both run in parallel with TBB.
ReconstructionMetrics ComputeMetrics(const std::vector<Eigen::Vector3d>& reconstructed,
                                     const MeshSurface& surface,
                                     const std::vector<Eigen::Vector3d>& ground_truth_samples,
                                     const MetricsOptions& options = {});

}  // namespace scenic
