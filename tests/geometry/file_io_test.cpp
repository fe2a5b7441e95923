#include "geometry/file_io.h"

#include <filesystem>
#include <fstream>
#include <cmath>
#include <cstring>
#include <sstream>

#include <gtest/gtest.h>

namespace scenic {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class FileIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scenic_file_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(FileIoTest, AtomicWriteReplacesAndLeavesNoTemporary) {
  const fs::path path = dir_ / "a.txt";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadAll(path), "second");
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);
  // A target that cannot be replaced (a directory): an error naming it, the directory untouched.
  fs::create_directories(dir_ / "d");
  EXPECT_THROW(WriteFileAtomically(dir_ / "d", "x"), std::runtime_error);
  EXPECT_TRUE(fs::is_directory(dir_ / "d"));
  EXPECT_THROW(WriteFileAtomically(dir_ / "missing" / "x.txt", "x"), std::runtime_error);
}

// Header and binary body by hand: 2 vertices with colour and one float property, 1 edge.
TEST_F(FileIoTest, PlyPointSetHeaderAndBody) {
  PlyPointSet set;
  set.points = {{1, 2, 3}, {4, 5, 6}};
  set.colors = {{255, 0, 0}, {0, 0, 255}};
  set.scalars.emplace_back("error", std::vector<float>{0.5f, 0.25f});
  set.edges = {{0, 1}};
  const fs::path path = dir_ / "s.ply";
  SavePly(set, path);
  const std::string bytes = ReadAll(path);
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment written by scenic\nelement vertex 2\n"
      "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nproperty float error\nelement edge 1\nproperty int vertex1\nproperty int vertex2\n"
      "end_header\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  ASSERT_EQ(bytes.size(), header.size() + 2 * (3 * 4 + 3 + 4) + 2 * 4);
  float y;
  std::memcpy(&y, bytes.data() + header.size() + 4, 4);
  EXPECT_EQ(y, 2.0f);
  float error;
  std::memcpy(&error, bytes.data() + header.size() + 19 + 15, 4);
  EXPECT_EQ(error, 0.25f);
}

TEST_F(FileIoTest, PlyPointSetRejectsMismatchesAndWritesNothing) {
  PlyPointSet set;
  set.points = {{1, 2, 3}};
  set.colors = {{1, 2, 3}, {4, 5, 6}};
  EXPECT_THROW(SavePly(set, dir_ / "bad.ply"), std::invalid_argument);
  set.colors.clear();
  set.edges = {{0, 1}};
  EXPECT_THROW(SavePly(set, dir_ / "bad.ply"), std::invalid_argument);
  set.edges.clear();
  set.scalars.emplace_back("two words", std::vector<float>{1});
  EXPECT_THROW(SavePly(set, dir_ / "bad.ply"), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir_ / "bad.ply"));
}

TEST(RampColorTest, EndsAndMiddle) {
  EXPECT_EQ(RampColor(0), (std::array<std::uint8_t, 3>{0, 0, 255}));
  EXPECT_EQ(RampColor(0.5), (std::array<std::uint8_t, 3>{0, 255, 0}));
  EXPECT_EQ(RampColor(1), (std::array<std::uint8_t, 3>{255, 0, 0}));
  EXPECT_EQ(RampColor(7), RampColor(1));
  EXPECT_EQ(RampColor(-1), RampColor(0));
  EXPECT_EQ(RampColor(std::nan("")), RampColor(1));
}

}  // namespace
}  // namespace scenic
