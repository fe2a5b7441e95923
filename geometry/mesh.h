// Triangle meshes: loading (OBJ, PLY, OFF through CGAL's polygon-soup IO) and surface sampling.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "geometry/types.h"

namespace scenic {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  double SurfaceArea() const;
  AlignedBox Bounds() const;
  Eigen::Vector3d Vertex(std::uint32_t i) const { return vertices[i].cast<double>(); }
  // Throws std::invalid_argument if empty, an index is out of range or a vertex not finite.
  void Check() const;
  // Appends another mesh.
  void Append(const TriangleMesh& other);
};

struct MeshLoadOptions {
  double scale = 1.0;  // applied to every coordinate
  // Which input axis is "up": 'z' (no change) or 'y' (Y-up meshes such as many OBJ exports are
  // rotated so that +Y becomes +Z).
  char up = 'z';
  void Check() const;
};

// Loads OBJ, PLY (ASCII or binary) or OFF by extension. Polygons with more than three vertices
// are triangulated as fans; degenerate triangles (repeated indices) are dropped. Throws
// std::runtime_error naming the file for a missing, unreadable, empty or broken file.
TriangleMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

// Writes an ASCII PLY of the mesh (atomically: temporary file, then rename).
void SaveMeshPly(const TriangleMesh& mesh, const std::filesystem::path& path);

// Points uniformly distributed over the surface (area-weighted triangle choice, uniform
// barycentric sampling), `density` points per square metre on average (the count is
// round(area * density)), deterministic for a seed.
std::vector<Eigen::Vector3d> SampleSurface(const TriangleMesh& mesh, double density,
                                           std::uint64_t seed);

// Axis-aligned box as 12 outward-facing triangles.
TriangleMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max);

// Closed vertical cylinder (Z axis) standing on `base_centre`, as a prism with `segments` sides
// (>= 3) and capped ends, outward-facing. Throws std::invalid_argument on radius or height <= 0.
TriangleMesh MakeCylinder(const Eigen::Vector3d& base_centre, double radius, double height, int segments = 24);

}  // namespace scenic
