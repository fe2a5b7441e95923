#include "geometry/mesh.h"

#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include <gtest/gtest.h>

namespace scenic {
namespace {

namespace fs = std::filesystem;

class MeshTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scenic_mesh_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& content) {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << content;
    return path;
  }
  fs::path dir_;
};

// A unit square in z = 0 as one quad (OBJ, OFF) or two triangles (PLY): area 1.
TEST_F(MeshTest, LoadsObjPlyOffAndTriangulatesQuads) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  const std::string off = "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
  for (const auto& [name, content] : {std::pair{"a.obj", obj}, {"a.off", off}, {"a.ply", ply}}) {
    const TriangleMesh mesh = LoadMesh(Write(name, content));
    EXPECT_EQ(mesh.vertices.size(), 4u) << name;
    EXPECT_EQ(mesh.triangles.size(), 2u) << name;
    EXPECT_NEAR(mesh.SurfaceArea(), 1.0, 1e-9) << name;
  }
  // Scale and Y-up conversion: the square in y = 0 of a Y-up file becomes z = 0... after
  // rotation (x, y, z) -> (x, -z, y) it lies in the plane z' = y = 0 only if y was 0.
  MeshLoadOptions options;
  options.scale = 2.0;
  options.up = 'y';
  const TriangleMesh scaled = LoadMesh(Write("b.obj", obj), options);
  EXPECT_NEAR(scaled.SurfaceArea(), 4.0, 1e-9);
  const AlignedBox box = scaled.Bounds();
  EXPECT_NEAR(box.max.z(), 2.0, 1e-9);  // input y in [0, 1] becomes z in [0, 2]
  EXPECT_NEAR(box.max.y(), 0.0, 1e-9);
}

TEST_F(MeshTest, BrokenAndEmptyFilesGiveClearErrors) {
  auto expect_error = [&](const fs::path& path, const std::string& phrase) {
    try {
      LoadMesh(path);
      ADD_FAILURE() << path << " loaded";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
    }
  };
  expect_error(dir_ / "missing.obj", "no such mesh file");
  expect_error(Write("empty.obj", ""), "empty");
  expect_error(Write("points.obj", "v 0 0 0\nv 1 0 0\n"), "without faces");
  expect_error(Write("degenerate.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 0 1\n"), "no triangles");
  expect_error(Write("bad_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), "");
  expect_error(Write("garbage.ply", "this is not a ply file\n"), "cannot parse");
  // Text formats with "nan" fail to parse; a binary PLY carries the NaN to the vertex check.
  std::string nan_ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const float vertices[9] = {std::numeric_limits<float>::quiet_NaN(), 0, 0, 1, 0, 0, 0, 1, 0};
  nan_ply.append(reinterpret_cast<const char*>(vertices), sizeof vertices);
  nan_ply.push_back(char(3));
  const std::int32_t face[3] = {0, 1, 2};
  nan_ply.append(reinterpret_cast<const char*>(face), sizeof face);
  expect_error(Write("nan.ply", nan_ply), "non-finite vertex");
  expect_error(Write("a.stl", "solid x\n"), "unsupported mesh format");
  EXPECT_THROW(LoadMesh(Write("c.obj", "v 0 0 0\n"), MeshLoadOptions{-1.0, 'z'}), std::invalid_argument);
}

TEST_F(MeshTest, SaveThenLoadRoundTrips) {
  const TriangleMesh box = MakeBox({0, 0, 0}, {1, 2, 3});
  EXPECT_NEAR(box.SurfaceArea(), 2 * (2 + 3 + 6), 1e-9);
  const fs::path path = dir_ / "box.ply";
  SaveMeshPly(box, path);
  const TriangleMesh loaded = LoadMesh(path);
  EXPECT_EQ(loaded.triangles.size(), 12u);
  EXPECT_NEAR(loaded.SurfaceArea(), box.SurfaceArea(), 1e-6);
}

// A 64-sided cylinder: closed (every edge shared by two triangles), outward-facing (the signed
// volume by the divergence theorem is positive and near pi r^2 h), area near 2 pi r h + 2 pi r^2.
TEST(MakeCylinderTest, ClosedOutwardAndOfTheRightSize) {
  const double r = 0.5, h = 2.0;
  const TriangleMesh mesh = MakeCylinder({1, 2, 0}, r, h, 64);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  double volume = 0;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[std::size_t(k)], b = t[std::size_t((k + 1) % 3)];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
    const Eigen::Vector3d p0 = mesh.vertices[t[0]].cast<double>(), p1 = mesh.vertices[t[1]].cast<double>(),
                          p2 = mesh.vertices[t[2]].cast<double>();
    volume += p0.dot(p1.cross(p2)) / 6.0;
  }
  for (const auto& [edge, count] : edges) EXPECT_EQ(count, 2);
  const double exact_polygon = 0.5 * 64 * r * r * std::sin(2 * M_PI / 64) * h;  // inscribed 64-gon prism
  EXPECT_NEAR(volume, exact_polygon, 1e-4);
  EXPECT_NEAR(mesh.SurfaceArea(), 2 * M_PI * r * h + 2 * M_PI * r * r, 0.01);
  EXPECT_THROW(MakeCylinder({0, 0, 0}, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(MakeCylinder({0, 0, 0}, 1.0, 1.0, 2), std::invalid_argument);
}

TEST(SampleSurfaceTest, UniformOverAreaAndOnTheSurface) {
  // Two squares: 1 x 1 in z = 0 and 2 x 2 in z = 5 (four times the area).
  TriangleMesh mesh = MakeBox({0, 0, 0}, {1, 1, 0});
  TriangleMesh big;
  big.vertices = {{0, 0, 5}, {2, 0, 5}, {2, 2, 5}, {0, 2, 5}};
  big.triangles = {{0, 1, 2}, {0, 2, 3}};
  TriangleMesh square;
  square.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  square.Append(big);
  const std::vector<Eigen::Vector3d> samples = SampleSurface(square, 2000.0, 42);
  ASSERT_EQ(samples.size(), 10000u);  // area 5 x density 2000
  std::size_t on_big = 0, left_half_of_small = 0, on_small = 0;
  for (const auto& p : samples) {
    if (p.z() == 5.0f) {
      ++on_big;
      EXPECT_TRUE(p.x() >= 0 && p.x() <= 2 && p.y() >= 0 && p.y() <= 2);
    } else {
      ASSERT_NEAR(p.z(), 0.0, 1e-12);
      ++on_small;
      if (p.x() < 0.5) ++left_half_of_small;
    }
  }
  // Binomial standard deviations: sqrt(10000 * 0.8 * 0.2) = 40; sqrt(2000 * 0.25) ~ 22.
  EXPECT_NEAR(double(on_big), 8000.0, 200.0);
  EXPECT_NEAR(double(left_half_of_small), on_small / 2.0, 120.0);
  EXPECT_EQ(SampleSurface(square, 2000.0, 42), samples);  // deterministic
}

}  // namespace
}  // namespace scenic

namespace scenic {
namespace {

// Every OBJ, PLY and OFF file of Debian's assimp-testmodels either loads into a valid mesh or
// fails with a runtime_error (never a crash or another exception); the plain cubes load exactly.
TEST(AssimpTestModelsTest, EveryFileLoadsOrFailsClearly) {
  const std::filesystem::path root = "/usr/share/assimp/models";
  if (!std::filesystem::is_directory(root)) GTEST_SKIP() << "assimp-testmodels is not installed";
  std::size_t loaded = 0, rejected = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
    std::string extension = entry.path().extension().string();
    for (char& c : extension) c = char(std::tolower(c));
    if (extension != ".obj" && extension != ".ply" && extension != ".off") continue;
    try {
      const TriangleMesh mesh = LoadMesh(entry.path());
      EXPECT_NO_THROW(mesh.Check()) << entry.path();
      ++loaded;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(entry.path().filename().string()), std::string::npos) << e.what();
      ++rejected;
    }
  }
  EXPECT_GE(loaded, 20u);
  EXPECT_GE(rejected, 5u);  // the files of models/invalid, point clouds, line sets
  EXPECT_EQ(LoadMesh(root / "OBJ/box.obj").triangles.size(), 12u);
  EXPECT_EQ(LoadMesh(root / "PLY/cube_binary.ply").triangles.size(), 12u);
  EXPECT_EQ(LoadMesh(root / "OFF/Cube.off").triangles.size(), 12u);
  EXPECT_EQ(LoadMesh(root / "OFF/Wuson.off").triangles.size(), LoadMesh(root / "PLY/Wuson.ply").triangles.size());
}

}  // namespace
}  // namespace scenic
