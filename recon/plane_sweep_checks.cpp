// The sweep's checks on its candidates: the photometric check at the sub-plane depth and on the
// slanted window's plane (CheckAtSubPlaneDepth, FittedNormal) and the occlusion rule
// (RefuseOcclusionEdges, GapIsOcclusion).
#include "recon/plane_sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "recon/pair_reconstruction.h"
#include "recon/perspective_warp.h"
#include "recon/plane_sweep_internal.h"
#include "recon/rectified_stereo.h"
#include "recon/sweep_directions.h"

namespace scenic {
namespace plane_sweep_detail {

// The matched grid pixels next to a step of the sweep's depths (in planes) or to a pixel without
// one become kOcclusionEdge (NearDisparityEdges on the grid, its step and radius scaled to it);
// with options.occlusion_across_gaps, beside a pixel without one only where that region is an
// occlusion (GapIsOcclusion).
void RefuseOcclusionEdges(const std::vector<double>& plane_index, const SweepRules& rules, const PlaneSweepOptions& options,
                          PlaneSweep* sweep) {
  if (rules.occlusion_edge_radius <= 0) return;
  DisparityImage grid;
  grid.width = sweep->columns;
  grid.height = sweep->rows;
  grid.disparity.assign(plane_index.begin(), plane_index.end());
  const double step_planes = rules.occlusion_edge_step * sweep->stride / std::max(sweep->largest_step, 1e-9);
  const auto cells = [&](int radius) { return (radius + sweep->stride - 1) / sweep->stride; };
  const std::vector<std::uint8_t> near_step = NearDisparityEdges(grid, step_planes, cells(rules.occlusion_edge_radius), false);
  std::vector<std::uint8_t> near_invalid(near_step.size(), 0);
  if (rules.occlusion_edge_at_invalid && rules.invalid_edge_radius > 0)
    near_invalid = NearDisparityEdges(grid, INFINITY, cells(rules.invalid_edge_radius), true);
  const int max_cells = cells(options.occlusion_gap_walk);
  for (int j = 0; j < sweep->rows; ++j)
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const bool occluded_gap = near_invalid[k] && (!options.occlusion_across_gaps ||
                                                    GapIsOcclusion(plane_index, sweep->columns, sweep->rows, i, j,
                                                                   cells(rules.invalid_edge_radius), max_cells));
      if (!near_step[k] && !occluded_gap) continue;
      sweep->status[k] = SweepStatus::kOcclusionEdge;
      sweep->depth[k] = NAN;
    }
}

// The slanted window's plane at grid pixel (i, j), from the candidates' depths `depth` (NaN: no
// candidate): the grid pixels within `radius` cells whose depth lies within 10 % of the pixel's
// (at least 6 of them, the pixel included) give 3D points in the left camera; the normal is their
// scatter's direction of least extent (when the points span a plane: the middle extent at least 10
// times the least), oriented away from the camera (n^T X > 0 on the plane). nullopt when the points
// are too few or do not span a plane, or the plane is seen at a grazing angle (normal over 80
// degrees off the pixel's ray).
std::optional<Eigen::Vector3d> FittedNormal(const PlaneSweep& sweep, const std::vector<float>& depth,
                                            const PinholeCamera& camera, int i, int j, int radius) {
  const float centre = depth[std::size_t(j) * std::size_t(sweep.columns) + std::size_t(i)];
  std::vector<Eigen::Vector3d> points;
  points.reserve(std::size_t(2 * radius + 1) * std::size_t(2 * radius + 1));
  for (int dj = -radius; dj <= radius; ++dj)
    for (int di = -radius; di <= radius; ++di) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= sweep.columns || b >= sweep.rows) continue;
      const float z = depth[std::size_t(b) * std::size_t(sweep.columns) + std::size_t(a)];
      if (!(std::abs(z - centre) <= 0.1f * centre)) continue;  // NaN: no candidate
      const Eigen::Vector2i p = sweep.Pixel(a, b);
      points.push_back(double(z) * camera.PixelToRay(p.x(), p.y()));
    }
  if (points.size() < 6) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : points) mean += x;
  mean /= double(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& x : points) scatter += (x - mean) * (x - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);  // eigenvalues increasing
  if (solver.info() != Eigen::Success || !(solver.eigenvalues()(1) >= 10 * solver.eigenvalues()(0))) return std::nullopt;
  Eigen::Vector3d normal = solver.eigenvectors().col(0).normalized();
  const Eigen::Vector2i p = sweep.Pixel(i, j);
  const Eigen::Vector3d ray = camera.PixelToRay(p.x(), p.y()).normalized();
  if (normal.dot(ray) < 0) normal = -normal;
  if (!(normal.dot(ray) >= std::cos(80 * M_PI / 180))) return std::nullopt;
  return normal;
}

// The photometric check of each candidate at its sub-plane depth (WarpedWindowZncc under the
// homography of its family's plane through that point), then, where that fails, on its slanted
// window's plane (FittedNormal, when slant_radius > 0); rows in parallel: below min_zncc (or flat,
// or off the image) it is kNoMatch.
void CheckAtSubPlaneDepth(const GrayImage& left, const GrayImage& right, const Pose& left_pose, const Pose& right_pose,
                          const PinholeCamera& camera, const SweepRules& rules, int slant_radius, PlaneSweep* sweep,
                          std::vector<double>* plane_index) {
  const PlaneHomographies homography(left_pose, right_pose, camera);
  const Eigen::Vector3d family = sweep->plane_normal;
  const std::vector<float> candidate_depth = sweep->depth;  // the rows below change sweep->depth
  sweep->normal.assign(candidate_depth.size(), Eigen::Vector3f::Zero());
  tbb::parallel_for(0, sweep->rows, [&](int j) {
    for (int i = 0; i < sweep->columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(sweep->columns) + std::size_t(i);
      if (sweep->status[k] != SweepStatus::kMatched) continue;
      const Eigen::Vector2i p = sweep->Pixel(i, j);
      const Eigen::Vector3d on_plane = double(sweep->depth[k]) * camera.PixelToRay(p.x(), p.y());
      const double z = FastWarpedWindowZncc(left, p, right, homography.Of(family, family.dot(on_plane)), rules.radius);
      sweep->score[k] = float(z);
      if (z >= rules.min_zncc) continue;  // NaN fails
      if (slant_radius > 0) {
        if (const auto normal = FittedNormal(*sweep, candidate_depth, camera, i, j, slant_radius)) {
          const Eigen::Vector3d point = double(sweep->depth[k]) * camera.PixelToRay(p.x(), p.y());
          const double slanted =
              FastWarpedWindowZncc(left, p, right, homography.Of(*normal, normal->dot(point)), rules.radius);
          if (slanted >= rules.min_zncc) {
            sweep->score[k] = float(slanted);
            sweep->normal[k] = normal->cast<float>();
            continue;
          }
        }
      }
      sweep->status[k] = SweepStatus::kNoMatch;
      sweep->depth[k] = NAN;
      (*plane_index)[k] = NAN;
    }
  });
}

}  // namespace plane_sweep_detail

bool GapIsOcclusion(const std::vector<double>& plane_index, int columns, int rows, int i, int j, int radius,
                    int max_cells) {
  if (columns < 1 || rows < 1 || plane_index.size() != std::size_t(columns) * std::size_t(rows) || i < 0 || j < 0 ||
      i >= columns || j >= rows || !std::isfinite(plane_index[std::size_t(j) * std::size_t(columns) + std::size_t(i)]))
    throw std::invalid_argument("GapIsOcclusion: need a grid of columns x rows and a pixel of it with a depth");
  const auto index = [&](int a, int b) { return plane_index[std::size_t(b) * std::size_t(columns) + std::size_t(a)]; };
  const auto inside = [&](int a, int b) { return a >= 0 && b >= 0 && a < columns && b < rows; };
  const double own = index(i, j);
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (di == 0 && dj == 0) continue;
      int gap = 1;  // the first pixel without a depth along the walk
      while (gap <= radius && inside(i + gap * di, j + gap * dj) && std::isfinite(index(i + gap * di, j + gap * dj))) ++gap;
      if (gap > radius || !inside(i + gap * di, j + gap * dj)) continue;  // no gap this way
      const bool behind = inside(i - di, j - dj) && std::isfinite(index(i - di, j - dj));
      const double gradient = behind ? own - index(i - di, j - dj) : 0.0;
      int n = gap + 1;
      while (n <= gap + max_cells && inside(i + n * di, j + n * dj) && !std::isfinite(index(i + n * di, j + n * dj))) ++n;
      if (n > gap + max_cells || !inside(i + n * di, j + n * dj)) return true;  // the far side is unknown
      if (std::abs(index(i + n * di, j + n * dj) - (own + n * gradient)) > 1.0) return true;
    }
  return false;
}

}  // namespace scenic
