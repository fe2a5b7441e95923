#include "geometry/surface_cells.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace scenic {

SurfaceCells::SurfaceCells(const TriangleMesh& mesh, double cell_size) : mesh_(mesh) {
  mesh_.Check();
  if (!(cell_size > 0) || !std::isfinite(cell_size))
    throw std::invalid_argument("SurfaceCells: cell_size must be finite and positive");
  const std::size_t n = mesh_.triangles.size();
  subdivisions_.resize(n);
  first_cell_.resize(n);
  normals_.resize(n);
  for (std::size_t t = 0; t < n; ++t) {
    const auto& tri = mesh_.triangles[t];
    const Eigen::Vector3d a = mesh_.Vertex(tri[0]), b = mesh_.Vertex(tri[1]), c = mesh_.Vertex(tri[2]);
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int k = std::max(1, int(std::ceil(longest / cell_size)));
    subdivisions_[t] = k;
    first_cell_[t] = total_;
    total_ += 2 * std::size_t(k) * std::size_t(k);
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    normals_[t] = normal.norm() > 0 ? Eigen::Vector3d(normal.normalized()) : Eigen::Vector3d::Zero();
  }
}

std::size_t SurfaceCells::CellOf(std::uint32_t triangle, const Eigen::Vector3d& point) const {
  const auto& tri = mesh_.triangles[triangle];
  const Eigen::Vector3d a = mesh_.Vertex(tri[0]);
  const Eigen::Vector3d e1 = mesh_.Vertex(tri[1]) - a, e2 = mesh_.Vertex(tri[2]) - a, p = point - a;
  // Barycentric (s, t) of the point's projection onto the plane: p = s e1 + t e2.
  const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2), det = d11 * d22 - d12 * d12;
  const int k = subdivisions_[triangle];
  double s = 0, t = 0;
  if (det > 0) {
    s = std::clamp((d22 * p.dot(e1) - d12 * p.dot(e2)) / det, 0.0, 1.0);
    t = std::clamp((d11 * p.dot(e2) - d12 * p.dot(e1)) / det, 0.0, 1.0 - s);
  }
  s *= k;
  t *= k;
  const int i = std::clamp(int(std::floor(s)), 0, k - 1);
  const int j = std::clamp(int(std::floor(t)), 0, k - 1 - i);
  const bool down = (s - i) + (t - j) > 1.0 && i + j < k - 1;
  return first_cell_[triangle] + 2 * (std::size_t(i) * std::size_t(k) + std::size_t(j)) + (down ? 1 : 0);
}

std::uint32_t SurfaceCells::TriangleOf(std::size_t cell) const {
  if (cell >= total_) throw std::out_of_range("SurfaceCells: cell number out of range");
  const auto next = std::upper_bound(first_cell_.begin(), first_cell_.end(), cell);
  return std::uint32_t(next - first_cell_.begin() - 1);
}

bool SurfaceCells::IsCell(std::size_t cell) const {
  const std::uint32_t triangle = TriangleOf(cell);
  const std::size_t local = cell - first_cell_[triangle];
  const int k = subdivisions_[triangle];
  const int i = int(local / 2 / std::size_t(k)), j = int(local / 2 % std::size_t(k));
  return (local % 2 == 0) ? i + j <= k - 1 : i + j < k - 1;
}

std::array<Eigen::Vector3d, 3> SurfaceCells::Corners(std::size_t cell) const {
  const std::uint32_t triangle = TriangleOf(cell);
  const std::size_t local = cell - first_cell_[triangle];
  const int k = subdivisions_[triangle];
  const int i = int(local / 2 / std::size_t(k)), j = int(local / 2 % std::size_t(k));
  const auto& tri = mesh_.triangles[triangle];
  const Eigen::Vector3d a = mesh_.Vertex(tri[0]);
  const Eigen::Vector3d e1 = (mesh_.Vertex(tri[1]) - a) / k, e2 = (mesh_.Vertex(tri[2]) - a) / k;
  auto at = [&](int s, int t) -> Eigen::Vector3d { return a + s * e1 + t * e2; };
  if (local % 2 == 0) return {at(i, j), at(i + 1, j), at(i, j + 1)};
  return {at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)};
}

double SurfaceCells::Area(std::size_t cell) const {
  if (!IsCell(cell)) return 0;
  const auto c = Corners(cell);
  return 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
}

SurfaceVisibility::SurfaceVisibility(std::shared_ptr<const SurfaceCells> cells, std::function<bool(std::size_t)> evaluate)
    : cells_(std::move(cells)), evaluate_(std::move(evaluate)),
      state_(std::make_shared<std::vector<std::atomic<std::uint8_t>>>(cells_->cell_number_count())) {}

bool SurfaceVisibility::CellVisible(std::size_t cell) const {
  if (Everything()) return true;
  std::atomic<std::uint8_t>& state = (*state_)[cell];
  std::uint8_t known = state.load(std::memory_order_acquire);
  if (known == 0) {
    known = cells_->IsCell(cell) && evaluate_(cell) ? 1 : 2;
    state.store(known, std::memory_order_release);
  }
  return known == 1;
}

double SurfaceVisibility::VisibleArea() const {
  if (Everything()) return 0;
  double area = 0;
  for (std::size_t c = 0; c < cells_->cell_number_count(); ++c)
    if (CellVisible(c)) area += cells_->Area(c);
  return area;
}

double SurfaceVisibility::TotalArea() const { return Everything() ? 0 : cells_->mesh().SurfaceArea(); }

}  // namespace scenic
