// Reconstruction metrics of section 4.1.3 against a ground-truth mesh.
#pragma once

#include <cstdint>
#include <memory>
#include <unordered_map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "geometry/mesh.h"
#include "geometry/surface_cells.h"

namespace scenic {

struct MetricsOptions {
  double inlier_threshold = 0.05;  // d_i, metres (0.05 offline, 0.10 online)
  void Check() const;
};

struct ReconstructionMetrics {
  std::size_t reconstructed_points = 0;
  std::size_t ground_truth_samples = 0;
  double outlier_ratio = 0;       // fraction of reconstructed points that are not inliers (PointError)
  double mean_inlier_error = 0;   // mean point-to-visible-surface distance over the inliers (0 if none)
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
  // The closest point of the surface, its distance and its triangle (an index into the mesh's
  // triangles, as given to the constructor).
  struct Closest {
    double distance = 0;
    std::uint32_t triangle = 0;
    Eigen::Vector3d point;
  };
  Closest ClosestPoint(const Eigen::Vector3d& point) const;
  // Distances of many points, in parallel (TBB).
  std::vector<double> Distances(const std::vector<Eigen::Vector3d>& points) const;
  // Distance along the unit `direction` to the first surface hit within max_range, if any.
  std::optional<double> CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                double max_range) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The error of a reconstructed point against the visible surface (section 4.1.3, read as
// design.md fixes it): the distance to the closest point of the mesh when that point lies on a
// visible cell, +infinity when it lies on a face no camera sees (behind a wall, under the floor,
// inside furniture: such a point is an outlier however close it is). With `visibility`
// Everything() every face counts as visible. In parallel (TBB), deterministic.
std::vector<double> PointErrors(const std::vector<Eigen::Vector3d>& points, const MeshSurface& surface,
                                const SurfaceVisibility& visibility);

// The three metrics: a point is an inlier when its PointError is at most d_i; coverage is the
// fraction of `ground_truth_samples` (the visible samples) within d_i of a reconstructed point
// (CGAL kd-tree over the points). Both run in parallel with TBB; results are deterministic.
ReconstructionMetrics ComputeMetrics(const std::vector<Eigen::Vector3d>& reconstructed,
                                     const MeshSurface& surface,
                                     const std::vector<Eigen::Vector3d>& ground_truth_samples,
                                     const MetricsOptions& options = {},
                                     const SurfaceVisibility& visibility = {});



// Which ground-truth samples some observation has covered so far (coverage's rule: a sample
// within d_i of a point, distance squared compared as in ComputeMetrics), for telling a pair that
// brought new surface from one that re-observed known surface. Unlike ComputeMetrics's coverage
// it never decreases: a point the map later drops has still covered its samples once.
// Samples are bucketed once in a hash grid of cell d_i, so each point looks at 27 cells.
// Deterministic; not thread safe (Cover mutates).
class CoverageTracker {
 public:
  // Throws std::invalid_argument for a non-positive or non-finite d_i.
  CoverageTracker(std::vector<Eigen::Vector3d> ground_truth_samples, double inlier_threshold);
  // Marks the samples within d_i of any of `points` (non-finite points are ignored) and returns
  // how many of them no earlier call had covered.
  std::size_t Cover(const std::vector<Eigen::Vector3d>& points);
  std::size_t covered() const { return covered_; }
  std::size_t samples() const { return samples_.size(); }

 private:
  std::uint64_t CellKey(long x, long y, long z) const;
  std::vector<Eigen::Vector3d> samples_;
  double d_i_;
  std::vector<bool> is_covered_;
  std::size_t covered_ = 0;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

}  // namespace scenic
