// The surface of a mesh cut into small cells, each with a visibility flag: the "visible surface"
// that the metrics score against (design.md, Metrics: the paper's Kinect Fusion ground truth holds
// only what a camera in the room saw, so ours keeps only the mesh surface that some camera sees).
//
// Each triangle ABC is split into k x k congruent sub-triangles by the barycentric grid of step
// 1/k (k = ceil(longest edge / cell_size)): point A + s/k (B - A) + t/k (C - A) lies in row
// i = floor(s), column j = floor(t), "up" cell when frac(s) + frac(t) <= 1, else "down". Cells are
// numbered per triangle as 2 (i k + j) + down; numbers with no cell (i + j >= k) are never used.
// The flags are filled by raycast/visibility.h (Embree); this header is pure geometry.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "geometry/mesh.h"

namespace scenic {

class SurfaceCells {
 public:
  // Throws std::invalid_argument if cell_size is not finite and positive or the mesh is invalid.
  SurfaceCells(const TriangleMesh& mesh, double cell_size);

  std::size_t triangle_count() const { return first_cell_.size(); }
  // Cell numbers of all triangles form one range [0, cell_number_count()).
  std::size_t cell_number_count() const { return total_; }
  int Subdivisions(std::uint32_t triangle) const { return subdivisions_[triangle]; }
  std::size_t FirstCell(std::uint32_t triangle) const { return first_cell_[triangle]; }

  // The cell of `point`, which must lie on (or be the closest point of) `triangle`.
  std::size_t CellOf(std::uint32_t triangle, const Eigen::Vector3d& point) const;
  // Whether a cell number names a cell (some numbers of each triangle's range do not).
  bool IsCell(std::size_t cell) const;
  std::uint32_t TriangleOf(std::size_t cell) const;
  // The cell's three corners (counter-clockwise as its triangle).
  std::array<Eigen::Vector3d, 3> Corners(std::size_t cell) const;
  double Area(std::size_t cell) const;
  // Unit normal of a triangle by its winding (front side), zero for a degenerate triangle.
  Eigen::Vector3d Normal(std::uint32_t triangle) const { return normals_[triangle]; }
  const TriangleMesh& mesh() const { return mesh_; }

 private:
  TriangleMesh mesh_;
  std::vector<int> subdivisions_;
  std::vector<std::size_t> first_cell_;
  std::vector<Eigen::Vector3d> normals_;
  std::size_t total_ = 0;
};

// Which cells some camera sees. A cell's flag is computed on first use by `evaluate` (the
// ray casting lives in raycast/visibility.h) and kept: only the cells that reconstructed points
// fall on are ever cast (a million cells of a room would take ~30 s on 2 cores, nearly all of it
// on unseen faces that no point comes near). Thread safety: Visible may be called concurrently; a
// cell raced by two threads is evaluated twice with the same (deterministic) answer.
// A default-constructed one (no cells) means "every face visible": the metrics then score
// against the whole mesh.
class SurfaceVisibility {
 public:
  SurfaceVisibility() = default;
  SurfaceVisibility(std::shared_ptr<const SurfaceCells> cells, std::function<bool(std::size_t cell)> evaluate);

  bool Everything() const { return cells_ == nullptr; }
  const SurfaceCells& cells() const { return *cells_; }
  bool CellVisible(std::size_t cell) const;
  bool Visible(std::uint32_t triangle, const Eigen::Vector3d& point_on_triangle) const {
    return Everything() || CellVisible(cells_->CellOf(triangle, point_on_triangle));
  }
  // Area of the visible cells (evaluates every cell: slow on big meshes) and of the whole mesh (m^2).
  double VisibleArea() const;
  double TotalArea() const;

 private:
  std::shared_ptr<const SurfaceCells> cells_;
  std::function<bool(std::size_t)> evaluate_;
  std::shared_ptr<std::vector<std::atomic<std::uint8_t>>> state_;  // 0 unknown, 1 visible, 2 unseen
};

}  // namespace scenic
