#include "geometry/mesh.h"

#include "geometry/file_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>


#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Simple_cartesian.h>

#include "geometry/option_check.h"

namespace scenic {

double TriangleMesh::SurfaceArea() const {
  double area = 0;
  for (const auto& t : triangles) {
    area += 0.5 * (Vertex(t[1]) - Vertex(t[0])).cross(Vertex(t[2]) - Vertex(t[0])).norm();
  }
  return area;
}

AlignedBox TriangleMesh::Bounds() const {
  AlignedBox box{Eigen::Vector3d::Constant(INFINITY), Eigen::Vector3d::Constant(-INFINITY)};
  for (const auto& v : vertices) {
    box.min = box.min.cwiseMin(v.cast<double>());
    box.max = box.max.cwiseMax(v.cast<double>());
  }
  return box;
}

void TriangleMesh::Check() const {
  if (vertices.empty() || triangles.empty()) throw std::invalid_argument("mesh has no triangles");
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite())
      throw std::invalid_argument("mesh vertex " + std::to_string(i) + " is not finite");
  }
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    for (std::uint32_t index : triangles[i]) {
      if (index >= vertices.size())
        throw std::invalid_argument("mesh triangle " + std::to_string(i) + " has vertex index " +
                                    std::to_string(index) + " out of range");
    }
  }
}

void TriangleMesh::Append(const TriangleMesh& other) {
  const auto offset = std::uint32_t(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
}

void MeshLoadOptions::Check() const {
  const OptionCheckFailure fail("MeshLoadOptions");
  if (!std::isfinite(scale) || scale <= 0) fail("scale", scale, "must be finite and positive");
  if (up != 'z' && up != 'y') fail("up", std::string("'") + up + "'", "must be 'y' or 'z'");
}

TriangleMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  options.Check();
  const std::string name = path.string();
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
  if (extension != ".obj" && extension != ".ply" && extension != ".off")
    throw std::runtime_error(name + ": unsupported mesh format '" + extension + "' (use .obj, .ply or .off)");
  if (!std::filesystem::is_regular_file(path)) throw std::runtime_error(name + ": no such mesh file");
  if (std::filesystem::file_size(path) == 0) throw std::runtime_error(name + ": mesh file is empty");
  using Kernel = CGAL::Simple_cartesian<double>;
  std::vector<Kernel::Point_3> points;
  std::vector<std::vector<std::size_t>> polygons;
  bool ok = false;
  try {
    ok = CGAL::IO::read_polygon_soup(name, points, polygons, CGAL::parameters::verbose(false));
  } catch (const std::exception& e) {
    throw std::runtime_error(name + ": cannot parse mesh: " + e.what());
  }
  if (!ok) throw std::runtime_error(name + ": cannot parse mesh (malformed " + extension + " file, or one without faces)");
  TriangleMesh mesh;
  mesh.vertices.reserve(points.size());
  for (const auto& p : points) {
    Eigen::Vector3d v(p.x(), p.y(), p.z());
    if (options.up == 'y') v = Eigen::Vector3d(v.x(), -v.z(), v.y());
    v *= options.scale;
    if (!v.allFinite()) throw std::runtime_error(name + ": mesh has a non-finite vertex");
    mesh.vertices.push_back(v.cast<float>());
  }
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& polygon = polygons[f];
    for (std::size_t index : polygon) {
      if (index >= points.size())
        throw std::runtime_error(name + ": face " + std::to_string(f) + " has a vertex index out of range");
    }
    for (std::size_t i = 1; i + 1 < polygon.size(); ++i) {
      const std::array<std::uint32_t, 3> t{std::uint32_t(polygon[0]), std::uint32_t(polygon[i]),
                                           std::uint32_t(polygon[i + 1])};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      mesh.triangles.push_back(t);
    }
  }
  if (mesh.triangles.empty()) throw std::runtime_error(name + ": mesh has no triangles");
  return mesh;
}

void SaveMeshPly(const TriangleMesh& mesh, const std::filesystem::path& path) {
  mesh.Check();
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
      << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices) out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  WriteFileAtomically(path, out.str());
}

std::vector<Eigen::Vector3d> SampleSurface(const TriangleMesh& mesh, double density,
                                           std::uint64_t seed) {
  mesh.Check();
  if (!std::isfinite(density) || density <= 0)
    throw std::invalid_argument("SampleSurface: density must be finite and positive");
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0;
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    total += 0.5 * (mesh.Vertex(t[1]) - mesh.Vertex(t[0])).cross(mesh.Vertex(t[2]) - mesh.Vertex(t[0])).norm();
    cumulative[i] = total;
  }
  const auto count = std::size_t(std::llround(total * density));
  std::vector<Eigen::Vector3d> samples;
  samples.reserve(count);
  if (total <= 0) return samples;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (std::size_t s = 0; s < count; ++s) {
    const double pick = uniform(rng) * total;
    const std::size_t i = std::min<std::size_t>(
        std::size_t(std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin()),
        cumulative.size() - 1);
    const auto& t = mesh.triangles[i];
    double a = uniform(rng), b = uniform(rng);
    if (a + b > 1) {  // reflect into the triangle: uniform over its area
      a = 1 - a;
      b = 1 - b;
    }
    samples.push_back(mesh.Vertex(t[0]) + a * (mesh.Vertex(t[1]) - mesh.Vertex(t[0])) +
                      b * (mesh.Vertex(t[2]) - mesh.Vertex(t[0])));
  }
  return samples;
}

TriangleMesh MakeBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(float(i & 1 ? max.x() : min.x()), float(i & 2 ? max.y() : min.y()),
                               float(i & 4 ? max.z() : min.z()));
  }
  // Two triangles per face, counter-clockwise seen from outside.
  const std::uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                     {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    mesh.triangles.push_back({f[0], f[1], f[2]});
    mesh.triangles.push_back({f[0], f[2], f[3]});
  }
  return mesh;
}

TriangleMesh MakeCylinder(const Eigen::Vector3d& base_centre, double radius, double height, int segments) {
  if (!(radius > 0) || !(height > 0) || segments < 3 || !base_centre.allFinite())
    throw std::invalid_argument("MakeCylinder: radius and height must be positive, segments >= 3");
  TriangleMesh mesh;
  const auto n = std::uint32_t(segments);
  for (std::uint32_t k = 0; k < n; ++k) {
    const double angle = 2 * M_PI * k / n;
    const double x = base_centre.x() + radius * std::cos(angle), y = base_centre.y() + radius * std::sin(angle);
    mesh.vertices.emplace_back(float(x), float(y), float(base_centre.z()));
    mesh.vertices.emplace_back(float(x), float(y), float(base_centre.z() + height));
  }
  const std::uint32_t bottom = 2 * n, top = 2 * n + 1;
  mesh.vertices.emplace_back(float(base_centre.x()), float(base_centre.y()), float(base_centre.z()));
  mesh.vertices.emplace_back(float(base_centre.x()), float(base_centre.y()), float(base_centre.z() + height));
  for (std::uint32_t k = 0; k < n; ++k) {
    const std::uint32_t b0 = 2 * k, t0 = 2 * k + 1, b1 = 2 * ((k + 1) % n), t1 = b1 + 1;
    mesh.triangles.push_back({b0, b1, t1});  // side, counter-clockwise seen from outside
    mesh.triangles.push_back({b0, t1, t0});
    mesh.triangles.push_back({bottom, b1, b0});
    mesh.triangles.push_back({top, t0, t1});
  }
  return mesh;
}

}  // namespace scenic
