#include "geometry/metrics.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Ray_3.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "geometry/option_check.h"

namespace scenic {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point3 = Kernel::Point_3;
using Triangle3 = Kernel::Triangle_3;
using TriangleIterator = std::vector<Triangle3>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using AabbTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
using NeighbourSearch = CGAL::Orthogonal_k_neighbor_search<CGAL::Search_traits_3<Kernel>>;

Point3 ToPoint(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

}  // namespace

void MetricsOptions::Check() const {
  const OptionCheckFailure fail("MetricsOptions");
  if (!std::isfinite(inlier_threshold) || inlier_threshold <= 0) fail("inlier_threshold", inlier_threshold, "must be finite and positive");
}

struct MeshSurface::Impl {
  std::vector<Triangle3> triangles;
  std::vector<std::uint32_t> mesh_index;  // per kept triangle, its index in the mesh
  AabbTree tree;
};

MeshSurface::MeshSurface(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  mesh.Check();
  impl_->triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Triangle3 triangle(ToPoint(mesh.Vertex(t[0])), ToPoint(mesh.Vertex(t[1])), ToPoint(mesh.Vertex(t[2])));
    if (triangle.is_degenerate()) continue;
    impl_->triangles.push_back(triangle);
    impl_->mesh_index.push_back(std::uint32_t(&t - mesh.triangles.data()));
  }
  if (impl_->triangles.empty()) throw std::invalid_argument("MeshSurface: every triangle is degenerate");
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  // Build the distance-query accelerator now: CGAL would build it lazily on the first query,
  // which is not safe from several threads.
  impl_->tree.accelerate_distance_queries();
  impl_->tree.closest_point(Point3(0, 0, 0));
}

MeshSurface::~MeshSurface() = default;

std::optional<double> MeshSurface::CastRay(const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& direction, double max_range) const {
  const Kernel::Ray_3 ray(ToPoint(origin), Kernel::Vector_3(direction.x(), direction.y(), direction.z()));
  const auto hit = impl_->tree.first_intersection(ray);
  if (!hit) return std::nullopt;
  const Point3* point = boost::get<Point3>(&hit->first);
  if (point == nullptr) return std::nullopt;  // ray lies in a triangle's plane: no single hit
  const double distance = (Eigen::Vector3d(point->x(), point->y(), point->z()) - origin).norm();
  if (distance > max_range) return std::nullopt;
  return distance;
}

double MeshSurface::Distance(const Eigen::Vector3d& point) const {
  return std::sqrt(impl_->tree.squared_distance(ToPoint(point)));
}

MeshSurface::Closest MeshSurface::ClosestPoint(const Eigen::Vector3d& point) const {
  const auto [closest, primitive] = impl_->tree.closest_point_and_primitive(ToPoint(point));
  Closest result;
  result.point = {closest.x(), closest.y(), closest.z()};
  result.distance = (result.point - point).norm();
  result.triangle = impl_->mesh_index[std::size_t(primitive - impl_->triangles.cbegin())];
  return result;
}

std::vector<double> PointErrors(const std::vector<Eigen::Vector3d>& points, const MeshSurface& surface,
                                const SurfaceVisibility& visibility) {
  std::vector<double> errors(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        if (visibility.Everything()) {
                          errors[i] = surface.Distance(points[i]);
                          continue;
                        }
                        const MeshSurface::Closest c = surface.ClosestPoint(points[i]);
                        errors[i] = visibility.Visible(c.triangle, c.point) ? c.distance : INFINITY;
                      }
                    });
  return errors;
}

std::vector<double> MeshSurface::Distances(const std::vector<Eigen::Vector3d>& points) const {
  std::vector<double> distances(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i)
                        distances[i] = Distance(points[i]);
                    });
  return distances;
}

ReconstructionMetrics ComputeMetrics(const std::vector<Eigen::Vector3d>& reconstructed,
                                     const MeshSurface& surface,
                                     const std::vector<Eigen::Vector3d>& ground_truth_samples,
                                     const MetricsOptions& options, const SurfaceVisibility& visibility) {
  options.Check();
  ReconstructionMetrics metrics;
  metrics.reconstructed_points = reconstructed.size();
  metrics.ground_truth_samples = ground_truth_samples.size();
  const double d_i = options.inlier_threshold;

  const std::vector<double> distances = PointErrors(reconstructed, surface, visibility);
  std::size_t inliers = 0;
  double inlier_error = 0;
  for (double d : distances) {  // sequential sum: deterministic
    if (d <= d_i) {
      ++inliers;
      inlier_error += d;
    }
  }
  if (!reconstructed.empty()) {
    metrics.outlier_ratio = double(reconstructed.size() - inliers) / double(reconstructed.size());
  }
  metrics.mean_inlier_error = inliers ? inlier_error / double(inliers) : 0.0;

  if (!reconstructed.empty() && !ground_truth_samples.empty()) {
    std::vector<Point3> points;
    points.reserve(reconstructed.size());
    for (const auto& p : reconstructed) points.push_back(ToPoint(p));
    NeighbourSearch::Tree tree(points.begin(), points.end());
    tree.build();
    const double d_i2 = d_i * d_i;
    const std::size_t covered = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, ground_truth_samples.size(), 1024), std::size_t(0),
        [&](const tbb::blocked_range<std::size_t>& range, std::size_t count) {
          for (std::size_t i = range.begin(); i != range.end(); ++i) {
            NeighbourSearch search(tree, ToPoint(ground_truth_samples[i]), 1);
            if (search.begin() != search.end() && search.begin()->second <= d_i2) ++count;
          }
          return count;
        },
        [](std::size_t a, std::size_t b) { return a + b; });
    metrics.coverage = double(covered) / double(ground_truth_samples.size());
  }
  return metrics;
}

CoverageTracker::CoverageTracker(std::vector<Eigen::Vector3d> ground_truth_samples, double inlier_threshold)
    : samples_(std::move(ground_truth_samples)), d_i_(inlier_threshold), is_covered_(samples_.size(), false) {
  if (!(d_i_ > 0) || !std::isfinite(d_i_))
    throw std::invalid_argument("CoverageTracker: inlier_threshold must be finite and positive, got " + std::to_string(d_i_));
  if (samples_.size() > std::numeric_limits<std::uint32_t>::max()) throw std::invalid_argument("CoverageTracker: too many samples");
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const Eigen::Vector3d c = (samples_[i] / d_i_).array().floor();
    cells_[CellKey(long(c.x()), long(c.y()), long(c.z()))].push_back(std::uint32_t(i));
  }
}

// 21 bits per axis, offset so that +-2^20 cells (52 km at 5 cm) map without collisions.
std::uint64_t CoverageTracker::CellKey(long x, long y, long z) const {
  const auto axis = [](long v) { return std::uint64_t(v + (1L << 20)) & ((1ULL << 21) - 1); };
  return axis(x) << 42 | axis(y) << 21 | axis(z);
}

std::size_t CoverageTracker::Cover(const std::vector<Eigen::Vector3d>& points) {
  const double d_i2 = d_i_ * d_i_;
  std::size_t fresh = 0;
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d c = (p / d_i_).array().floor();
    if (c.cwiseAbs().maxCoeff() >= double(1L << 20)) continue;  // no sample is that far
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto cell = cells_.find(CellKey(long(c.x()) + dx, long(c.y()) + dy, long(c.z()) + dz));
          if (cell == cells_.end()) continue;
          for (std::uint32_t i : cell->second)
            if (!is_covered_[i] && (samples_[i] - p).squaredNorm() <= d_i2) {
              is_covered_[i] = true;
              ++fresh;
            }
        }
  }
  covered_ += fresh;
  return fresh;
}

}  // namespace scenic
