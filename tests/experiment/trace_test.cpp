#include "experiment/trace.h"

#include <gtest/gtest.h>

#include <sstream>

namespace scenic {
namespace {

RayResult Ray(HitKind kind) {
  RayResult r;
  r.kind = kind;
  return r;
}

// Hand-counted: 2 of 8 rays unobserved, 5 occupied, 1 meeting nothing.
TEST(TraceTest, ShareOfRaysCountsEachKind) {
  std::vector<RayResult> rays(5, Ray(HitKind::kOccupied));
  rays.push_back(Ray(HitKind::kFrontier));
  rays.push_back(Ray(HitKind::kNone));
  rays.push_back(Ray(HitKind::kFrontier));
  const RayShares s = ShareOfRays(rays);
  EXPECT_DOUBLE_EQ(s.unobserved, 0.25);
  EXPECT_DOUBLE_EQ(s.occupied, 0.625);
  EXPECT_DOUBLE_EQ(s.none, 0.125);
  const RayShares empty = ShareOfRays({});
  EXPECT_EQ(empty.unobserved + empty.occupied + empty.none, 0.0);
}

// Hand-computed: voxels of 0.1 m whose centres lie 0.05, 1.05 and 2.05 m along x from an origin
// at a voxel centre's x - 0.05 m; the median of the three frontier hits is the middle one, the
// occupied ray is not counted, and a view without frontier hits gives -1.
TEST(TraceTest, MedianHitDistanceOfTheFrontierRays) {
  const double resolution = 0.1;
  const VoxelKey base = *KeyAtResolution(resolution, Eigen::Vector3d(0.05, 0.05, 0.05));
  const Eigen::Vector3d origin = CentreAtResolution(resolution, base) - Eigen::Vector3d(0.05, 0, 0);
  auto hit = [&](HitKind kind, int dx) {
    RayResult r = Ray(kind);
    r.key = PackKey(VoxelKey(std::uint16_t(base[0] + dx), base[1], base[2]));
    return r;
  };
  const std::vector<RayResult> rays = {hit(HitKind::kFrontier, 20), hit(HitKind::kOccupied, 5),
                                       hit(HitKind::kFrontier, 0), hit(HitKind::kFrontier, 10)};
  EXPECT_NEAR(MedianHitDistance(rays, HitKind::kFrontier, origin, resolution), 1.05, 1e-9);
  EXPECT_NEAR(MedianHitDistance(rays, HitKind::kOccupied, origin, resolution), 0.55, 1e-9);
  EXPECT_EQ(MedianHitDistance(std::span(rays).subspan(1, 1), HitKind::kFrontier, origin, resolution), -1);
}

// Best, lower-middle median and worst of an unsorted set; all 0 for none.
TEST(TraceTest, SummariseCostsOfAnUnsortedSet) {
  std::vector<Particle> particles(4);
  const double costs[] = {0.9, 0.2, 0.7, 0.5};
  for (int i = 0; i < 4; ++i) particles[std::size_t(i)].cost = costs[i];
  const CostSummary s = SummariseCosts(particles);
  EXPECT_DOUBLE_EQ(s.best, 0.2);
  EXPECT_DOUBLE_EQ(s.median, 0.5);
  EXPECT_DOUBLE_EQ(s.worst, 0.9);
  particles.pop_back();  // 0.9, 0.2, 0.7
  EXPECT_DOUBLE_EQ(SummariseCosts(particles).median, 0.7);
  EXPECT_DOUBLE_EQ(SummariseCosts({}).worst, 0.0);
}

// One row has as many fields as the header, and free text cannot break the columns.
TEST(TraceTest, RowMatchesHeaderAndEscapesFreeText) {
  AgentIterationTrace t;
  t.iteration = 3;
  t.plan = "its plan: no_path, \"retry\"\nnext";
  t.smc_status = "ok";
  t.pose.position = {1, 2, 3};
  const auto fields = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  const std::string header = IterationCsvHeader(), row = IterationCsvRow("scenic", 0.7, t);
  ASSERT_EQ(header.back(), '\n');
  ASSERT_EQ(row.back(), '\n');
  EXPECT_EQ(std::count(row.begin(), row.end(), '\n'), 1);
  EXPECT_EQ(fields(header), fields(row));
  EXPECT_NE(row.find("scenic,0.7,3,0,0,ok,1,2,3,"), std::string::npos) << row;
}

}  // namespace
}  // namespace scenic
