// The world cache: a world loaded from it equals the one computed, bit for bit; its key changes
// with the mesh and with every option that shapes the world, and not with the ones that do not; a
// file that is truncated, corrupted or holds another key is refused with a reason and recomputed;
// a folder is trimmed least recently used first.
#include "experiment/world_cache.h"

#include <chrono>
#include <fstream>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>

#include "experiment/world.h"
#include "geometry/scenes.h"

namespace scenic {
namespace {

namespace fs = std::filesystem;

class WorldCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = fs::temp_directory_path() / ("scenic_world_cache_test_" + std::to_string(::getpid()));
    fs::remove_all(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  ExperimentOptions Small() const {
    ExperimentOptions o;
    o.dataset.poses = 4000;
    o.dataset_scaling = false;
    o.world_cache = folder_;
    return o;
  }

  fs::path folder_;
};

bool SamePoints(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) return false;  // bit for bit, not within a tolerance
  return true;
}

void ExpectSameWorld(const World& a, const World& b) {
  ASSERT_EQ(a.dataset.size(), b.dataset.size());
  for (std::size_t i = 0; i < a.dataset.size(); ++i) {
    ASSERT_EQ(a.dataset[i].position, b.dataset[i].position) << i;
    ASSERT_EQ(a.dataset[i].rotation.coeffs(), b.dataset[i].rotation.coeffs()) << i;
  }
  EXPECT_TRUE(SamePoints(a.truth, b.truth));
  EXPECT_TRUE(SamePoints(a.reachable.nodes, b.reachable.nodes));
  EXPECT_EQ(a.reachable.spacing, b.reachable.spacing);
  EXPECT_EQ(a.reachable.open_at.has_value(), b.reachable.open_at.has_value());
  EXPECT_EQ(a.mesh_samples, b.mesh_samples);
  EXPECT_EQ(a.truth_viewpoints, b.truth_viewpoints);
  EXPECT_EQ(a.dataset_options.poses, b.dataset_options.poses);
  EXPECT_EQ(a.random_snapping.position_median, b.random_snapping.position_median);
  EXPECT_EQ(a.random_snapping.rotation_p90, b.random_snapping.rotation_p90);
  EXPECT_EQ(a.random_snapping.count, b.random_snapping.count);
}

TEST_F(WorldCacheTest, ALoadedWorldEqualsTheComputedOneAndScoresTheSame) {
  const TriangleMesh room = MakeDefaultRoom();
  ExperimentOptions o = Small();
  o.mission.region = AlignedBox{{-1, -1, -1}, {3.0, 2.5, 5}};  // a region: its reachable space is cached too
  const World built(room, o);
  EXPECT_EQ(built.cache, "built");
  const World loaded(room, o);
  EXPECT_EQ(loaded.cache, "hit");
  ExpectSameWorld(built, loaded);
  // The lazily cast cell visibility is rebuilt from the same viewpoints: the same errors.
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.5, 0.5, 0.02), Eigen::Vector3d(2.9, 1.0, 1.3)})
    EXPECT_EQ(PointErrors({p}, built.surface, built.visibility), PointErrors({p}, loaded.surface, loaded.visibility));
  ExperimentOptions off = o;
  off.world_cache.clear();
  const World uncached(room, off);
  EXPECT_EQ(uncached.cache, "off");
  ExpectSameWorld(built, uncached);
}

TEST_F(WorldCacheTest, TheKeyFollowsTheMeshAndEveryOptionThatShapesTheWorld) {
  const TriangleMesh room = MakeDefaultRoom();
  const ExperimentOptions base = Small();
  const std::string key = WorldCacheKey(room, base);
  EXPECT_EQ(key, WorldCacheKey(room, base));
  std::vector<ExperimentOptions> shaping(8, base);
  shaping[0].dataset.poses = 4001;
  shaping[1].dataset.seed = 2;
  shaping[2].mission.region = AlignedBox{{0, 0, 0}, {3, 2, 2}};
  shaping[3].start = {Pose::FromPositionYawPitch({1, 1, 1}, 0), Pose::FromPositionYawPitch({1.3, 1, 1}, 0)};
  shaping[4].dataset_scaling = true;
  shaping[5].snap_to_dataset = false;
  shaping[6].mission.goal_space = StateSpace::kSe2;  // a ground dataset at the camera height
  shaping[7].visibility_cell = 0.1;
  for (std::size_t i = 0; i < shaping.size(); ++i) EXPECT_NE(WorldCacheKey(room, shaping[i]), key) << i;
  ExperimentOptions not_shaping = base;
  not_shaping.mission.seed = 9;
  not_shaping.pairs = 3;
  not_shaping.planners = {"rrtstar"};
  not_shaping.out = "elsewhere";
  not_shaping.world_cache = "/another/folder";
  EXPECT_EQ(WorldCacheKey(room, not_shaping), key);
  TriangleMesh moved = room;
  moved.vertices[0].x() += 1e-6f;
  EXPECT_NE(WorldCacheKey(moved, base), key);
  EXPECT_NE(WorldCacheFile(folder_, WorldCacheKey(moved, base)), WorldCacheFile(folder_, key));
}

WorldCacheEntry SomeEntry() {
  WorldCacheEntry e;
  e.dataset = {Pose::FromPositionYawPitch({1, 2, 3}, 0.5, 0.1), Pose::FromPositionYawPitch({1.1, 2, 3}, 0.6)};
  e.dataset_poses = 2;
  e.reachable.nodes = {{1, 1, 1}, {1.1, 1, 1}};
  e.reachable.open_at = Eigen::Vector3d(0, 1, 2);
  e.random_snapping = {10, 0.1, 0.2, 0.3, 0.4};
  e.truth = {{0.1, 0.2, 0.3}};
  e.mesh_samples = 5;
  e.truth_viewpoints = 2;
  return e;
}

std::string Read(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void Write(const fs::path& file, const std::string& bytes) { std::ofstream(file, std::ios::binary) << bytes; }

TEST_F(WorldCacheTest, ABrokenFileOrAnotherKeyIsRefusedWithAReason) {
  const fs::path file = WorldCacheFile(folder_, "key one");
  SaveWorldCache(file, "key one", SomeEntry());
  std::string why;
  std::optional<WorldCacheEntry> entry = LoadWorldCache(file, "key one", &why);
  ASSERT_TRUE(entry.has_value()) << why;
  EXPECT_TRUE(entry->reachable.open_at.has_value());
  EXPECT_EQ(entry->dataset[0].rotation.coeffs(), SomeEntry().dataset[0].rotation.coeffs());
  EXPECT_EQ(entry->random_snapping.rotation_p90, 0.4);
  for (const auto& item : fs::directory_iterator(folder_))  // written through a temporary, renamed
    EXPECT_EQ(item.path(), file);

  EXPECT_FALSE(LoadWorldCache(file, "key two", &why));
  EXPECT_NE(why.find("another world"), std::string::npos) << why;

  const std::string bytes = Read(file);
  Write(file, bytes.substr(0, bytes.size() - 9));
  EXPECT_FALSE(LoadWorldCache(file, "key one", &why));
  EXPECT_NE(why.find("corrupt"), std::string::npos) << why;

  std::string flipped = bytes;
  flipped[flipped.size() - 20] ^= 0x10;  // a payload byte: the checksum no longer matches
  Write(file, flipped);
  EXPECT_FALSE(LoadWorldCache(file, "key one", &why));
  EXPECT_NE(why.find("checksum"), std::string::npos) << why;

  Write(file, "not a cache file");
  EXPECT_FALSE(LoadWorldCache(file, "key one", &why));
  EXPECT_NE(why.find("corrupt"), std::string::npos) << why;

  EXPECT_FALSE(LoadWorldCache(folder_ / "missing.bin", "key one", &why));
  EXPECT_EQ(why, "no cache file");
}

TEST_F(WorldCacheTest, AWorldWhoseCacheFileIsCorruptIsComputedAgainAndStoredAfresh) {
  const TriangleMesh room = MakeDefaultRoom();
  const ExperimentOptions o = Small();
  const World built(room, o);
  const fs::path file = WorldCacheFile(folder_, WorldCacheKey(room, o));
  std::string bytes = Read(file);
  bytes[bytes.size() / 2] ^= 0x01;
  Write(file, bytes);
  const World again(room, o);
  EXPECT_EQ(again.cache, "built");
  ExpectSameWorld(built, again);
  const World loaded(room, o);
  EXPECT_EQ(loaded.cache, "hit");
}

TEST_F(WorldCacheTest, TrimmingRemovesTheLeastRecentlyUsedFilesFirst) {
  fs::create_directories(folder_);
  const auto now = fs::file_time_type::clock::now();
  for (int i = 0; i < 4; ++i) {
    const fs::path file = folder_ / ("world-" + std::to_string(i) + ".bin");
    Write(file, std::string(1000, 'x'));
    fs::last_write_time(file, now - std::chrono::hours(10 - i));  // world-0 the oldest
  }
  Write(folder_ / "notes.txt", std::string(5000, 'y'));  // not a cache file: never counted or removed
  TrimWorldCache(folder_, 2500);
  EXPECT_FALSE(fs::exists(folder_ / "world-0.bin"));
  EXPECT_FALSE(fs::exists(folder_ / "world-1.bin"));
  EXPECT_TRUE(fs::exists(folder_ / "world-2.bin"));
  EXPECT_TRUE(fs::exists(folder_ / "world-3.bin"));
  EXPECT_TRUE(fs::exists(folder_ / "notes.txt"));
}

TEST(WorldCacheHash, Fnv1a64MatchesItsPublishedValues) {
  EXPECT_EQ(Fnv1a64("", 0), 0xcbf29ce484222325ull);
  EXPECT_EQ(Fnv1a64("a", 1), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(Fnv1a64("foobar", 6), 0x85944171f73967e8ull);
}

}  // namespace
}  // namespace scenic
