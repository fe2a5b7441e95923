#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "geometry/voxel_map.h"

namespace scenic {
namespace {

namespace fs = std::filesystem;

class MapIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scenic_map_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 2.0);
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix3d> covariances;
    for (int i = 0; i < 3000; ++i) {
      points.emplace_back(u(rng), u(rng), u(rng) * 0.1);
      Eigen::Matrix3d c = Eigen::Matrix3d::Identity() * 1e-6;
      c(0, 1) = c(1, 0) = 2e-7 * (i % 3);
      covariances.push_back(c);
    }
    const Eigen::Vector3d origins[2] = {{1, 1, 1.5}, {0.5, 1, 1.5}};
    map_.Integrate(points, covariances, origins);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string ReadAll(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static void WriteAll(const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
  }

  fs::path dir_;
  VoxelMap map_;
};

TEST_F(MapIoTest, RoundTripIsIdentical) {
  const fs::path file = dir_ / "map.scmap";
  map_.Save(file);
  VoxelMap loaded;
  loaded.Load(file);
  EXPECT_EQ(loaded.Serialize(), map_.Serialize());
  EXPECT_EQ(loaded.NumOccupied(), map_.NumOccupied());
  EXPECT_EQ(loaded.NumEmpty(), map_.NumEmpty());
  EXPECT_EQ(loaded.NumPoints(), map_.NumPoints());
  EXPECT_EQ(loaded.frontier(), map_.frontier());
  EXPECT_GT(map_.NumPoints(), 1000u);
  // Voxel by voxel: same state and same points.
  map_.ForEachVoxel(VoxelState::kOccupied, [&](const VoxelKey& key) {
    ASSERT_EQ(loaded.StateOf(key), VoxelState::kOccupied);
    const auto a = map_.PointsIn(key), b = loaded.PointsIn(key);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].mean, b[i].mean);
      EXPECT_EQ(a[i].covariance, b[i].covariance);
      EXPECT_EQ(a[i].observations, b[i].observations);
    }
  });
  // No temporary file is left behind.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1u);
}

TEST_F(MapIoTest, TruncatedCorruptedAndForeignFilesAreRejectedAndMapUnchanged) {
  const fs::path good = dir_ / "good.scmap";
  map_.Save(good);
  const std::string bytes = ReadAll(good);

  VoxelMap target;
  const Eigen::Vector3d p[1] = {{0.3, 0.3, 0.3}};
  target.SetVoxelStates(p, VoxelState::kOccupied);
  const std::string before = target.Serialize();

  auto expect_rejected = [&](const std::string& name, const std::string& content, const std::string& phrase) {
    const fs::path file = dir_ / name;
    WriteAll(file, content);
    try {
      target.Load(file);
      ADD_FAILURE() << name << " loaded";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << name << ": " << e.what();
    }
    EXPECT_EQ(target.Serialize(), before) << name;
  };
  expect_rejected("truncated_half", bytes.substr(0, bytes.size() / 2), "truncated");
  expect_rejected("truncated_header", bytes.substr(0, 12), "truncated");
  expect_rejected("empty", "", "not a Scenic map");
  expect_rejected("foreign.ot", "# Octomap OcTree file\nid OcTree\nsize 0\nres 0.05\ndata\n", "not a Scenic map");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  expect_rejected("flipped", flipped, "checksum");
  std::string version = bytes;
  version[8] = 9;
  expect_rejected("version", version, "version");
  expect_rejected("trailing", bytes + "x", "trailing");
  EXPECT_THROW(target.Load(dir_ / "missing.scmap"), std::runtime_error);
  EXPECT_EQ(target.Serialize(), before);
}

TEST_F(MapIoTest, SaveToUnwritablePlaceThrowsAndLeavesOldFile) {
  EXPECT_THROW(map_.Save(dir_ / "no_such_dir" / "map.scmap"), std::runtime_error);
  const fs::path file = dir_ / "map.scmap";
  WriteAll(file, "old");
  map_.Save(file);  // replaces atomically
  VoxelMap loaded;
  loaded.Load(file);
  EXPECT_EQ(loaded.NumPoints(), map_.NumPoints());
}

TEST(MapIoEmptyTest, EmptyMapRoundTrips) {
  const VoxelMap empty;
  const VoxelMap loaded = VoxelMap::Deserialize(empty.Serialize());
  EXPECT_EQ(loaded.NumOccupied(), 0u);
  EXPECT_EQ(loaded.Serialize(), empty.Serialize());
}

}  // namespace
}  // namespace scenic
