// What the viewer's HTTP server reads: only files its routes' patterns accept, inside their folders
// (no "..", no absolute paths, no symlink out, no folders), and listings of those files alone.
#include "server/http_server.h"

#include <fstream>

#include <gtest/gtest.h>

namespace scenic::server {
namespace {

namespace fs = std::filesystem;

class HttpRoutesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("scenic_http_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "results" / "sub");
    fs::create_directories(root_ / "viewer" / "vendor");
    for (const char* f : {"results/metrics.csv", "results/scenic_voxels.ply", "results/notes.txt", "results/sub/metrics.csv",
                          "viewer/index.html", "viewer/viewer.js", "viewer/vendor/three.module.js", "secret.csv"})
      std::ofstream(root_ / f) << "x";
    fs::create_symlink(root_ / "secret.csv", root_ / "results" / "pairs.csv");  // a name the pattern accepts, pointing out
    routes_ = {ViewerRoute(root_ / "viewer"),
               {"/results/", root_ / "results", std::regex("metrics\\.csv|pairs\\.csv|[a-z]+_voxels\\.ply")}};
  }
  void TearDown() override { fs::remove_all(root_); }

  std::optional<fs::path> Get(const std::string& target) const { return ResolveRoute(routes_, target); }

  fs::path root_;
  std::vector<FileRoute> routes_;
};

TEST_F(HttpRoutesTest, ServesTheFilesItsPatternsAccept) {
  EXPECT_EQ(Get("/"), fs::canonical(root_ / "viewer" / "index.html"));
  EXPECT_EQ(Get("/viewer.js?v=2"), fs::canonical(root_ / "viewer" / "viewer.js"));
  EXPECT_EQ(Get("/vendor/three.module.js"), fs::canonical(root_ / "viewer" / "vendor" / "three.module.js"));
  EXPECT_EQ(Get("/results/metrics.csv"), fs::canonical(root_ / "results" / "metrics.csv"));
  EXPECT_EQ(Get("/results/scenic_voxels.ply"), fs::canonical(root_ / "results" / "scenic_voxels.ply"));
}

TEST_F(HttpRoutesTest, RefusesEverythingElse) {
  for (const char* target : {"/results/notes.txt",           // not in the pattern
                             "/results/sub/metrics.csv",     // a folder the pattern does not name
                             "/results/../secret.csv",       // out by ..
                             "/results/./metrics.csv", "/results//metrics.csv", "/results/", "/results",
                             "/results/pairs.csv",           // a symlink out of the folder
                             "/results/missing_voxels.ply",  // accepted name, no such file
                             "/../secret.csv", "//etc/passwd", "/vendor/../index.html", "/index.html/..",
                             "/secret.csv", "/api/anything", ""})
    EXPECT_FALSE(Get(target).has_value()) << target;
}

TEST_F(HttpRoutesTest, ListsOnlyTheFilesAPageMayAskFor) {
  EXPECT_EQ(ListRoute(routes_[1]), (std::vector<std::string>{"metrics.csv", "scenic_voxels.ply"}));  // no notes.txt, no symlink out
}

TEST(HttpOptionsTest, RefusesImpossibleOptions) {
  HttpOptions o;
  o.port = 70000;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.port = 0;
  o.routes = {{"results/", "/tmp", std::regex(".*")}};
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.routes.clear();
  o.watch_interval = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_EQ(ContentType("a/b.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentType("x.unknown"), "application/octet-stream");
}

}  // namespace
}  // namespace scenic::server
