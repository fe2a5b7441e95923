// The aggregate over seeds on hand-computed cases.
#include "experiment/aggregate.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

namespace scenic {
namespace {

TEST(MeanIntervalTest, StudentTIntervalsByHand) {
  // 1, 2, 3, 4, 5: mean 3, s = sqrt(2.5), t_{0.975, 4} = 2.776445105: half-width 1.963243.
  const Interval i = MeanInterval({1, 2, 3, 4, 5});
  EXPECT_EQ(i.n, 5);
  EXPECT_DOUBLE_EQ(i.mean, 3.0);
  EXPECT_NEAR(i.high - i.mean, 2.776445105 * std::sqrt(2.5) / std::sqrt(5.0), 1e-8);
  EXPECT_NEAR(i.mean - i.low, 1.963243, 1e-6);
  // Two values 0.2 and 0.4: mean 0.3, s = 0.141421, t_{0.975, 1} = 12.7062047: half-width 1.270620.
  const Interval two = MeanInterval({0.2, 0.4});
  EXPECT_NEAR(two.high - 0.3, 1.2706205, 1e-6);
  const Interval one = MeanInterval({0.7});
  EXPECT_EQ(one.n, 1);
  EXPECT_EQ(one.low, 0.7);
  EXPECT_EQ(one.high, 0.7);
  EXPECT_EQ(MeanInterval({}).n, 0);
}

MetricsRow Row(const std::string& planner, int pairs, double coverage, double gamma = 0.7) {
  MetricsRow r;
  r.planner = planner;
  r.pairs = pairs;
  r.coverage = coverage;
  r.mean_error = 0.01;
  r.outlier_ratio = 0.1;
  r.gamma = gamma;
  return r;
}

const AggregateRow* Find(const std::vector<AggregateRow>& rows, const std::string& planner, const std::string& baseline,
                         int pairs, const std::string& metric) {
  for (const AggregateRow& r : rows)
    if (r.planner == planner && r.baseline == baseline && r.pairs == pairs && r.metric == metric) return &r;
  return nullptr;
}

TEST(AggregateSeedsTest, MeansPairedDifferencesAndStalledRuns) {
  // Three seeds; rrtstar stalls at 10 pairs in seed 3 (its coverage carries forward to 20).
  const std::vector<SeedRun> runs = {
      {1, {Row("scenic", 10, 0.2), Row("scenic", 20, 0.4), Row("rrtstar", 10, 0.1), Row("rrtstar", 20, 0.2)}},
      {2, {Row("scenic", 10, 0.3), Row("scenic", 20, 0.5), Row("rrtstar", 10, 0.1), Row("rrtstar", 20, 0.3)}},
      {3, {Row("scenic", 10, 0.1), Row("scenic", 20, 0.3), Row("rrtstar", 10, 0.15)}},
  };
  const std::vector<AggregateRow> rows = AggregateSeeds(runs);
  const AggregateRow* scenic20 = Find(rows, "scenic", "", 20, "coverage");
  ASSERT_NE(scenic20, nullptr);
  EXPECT_EQ(scenic20->interval.n, 3);
  EXPECT_NEAR(scenic20->interval.mean, 0.4, 1e-12);
  const AggregateRow* rrt20 = Find(rows, "rrtstar", "", 20, "coverage");
  ASSERT_NE(rrt20, nullptr);
  EXPECT_EQ(rrt20->interval.n, 3);
  EXPECT_NEAR(rrt20->interval.mean, (0.2 + 0.3 + 0.15) / 3, 1e-12);
  // Paired differences at 20 pairs: 0.2, 0.2, 0.15: mean 0.18333, s = 0.0288675, t_{0.975,2} = 4.30265273.
  const AggregateRow* difference = Find(rows, "scenic", "rrtstar", 20, "coverage");
  ASSERT_NE(difference, nullptr);
  EXPECT_EQ(difference->interval.n, 3);
  EXPECT_NEAR(difference->interval.mean, 0.55 / 3, 1e-12);
  EXPECT_NEAR(difference->interval.high - difference->interval.mean, 4.30265273 * 0.0288675135 / std::sqrt(3.0), 1e-7);
  EXPECT_EQ(Find(rows, "rrtstar", "scenic", 20, "coverage"), nullptr);  // differences are reference - baseline only
}

TEST(AggregateSeedsTest, AStallAtAnOddCountGivesNoRowThere) {
  // prm stalls at 15 in seed 1 and measures 10, 20 in seed 2: no aggregate at 15 (seed 2 has
  // nothing there), at 20 seed 1's 15-pair metrics carry forward.
  const std::vector<SeedRun> runs = {{1, {Row("scenic", 10, 0.2), Row("scenic", 20, 0.4), Row("prm", 10, 0.1), Row("prm", 15, 0.12)}},
                                     {2, {Row("scenic", 10, 0.3), Row("scenic", 20, 0.5), Row("prm", 10, 0.1), Row("prm", 20, 0.3)}}};
  const std::vector<AggregateRow> rows = AggregateSeeds(runs);
  EXPECT_EQ(Find(rows, "prm", "", 15, "coverage"), nullptr);
  ASSERT_NE(Find(rows, "prm", "", 20, "coverage"), nullptr);
  EXPECT_NEAR(Find(rows, "prm", "", 20, "coverage")->interval.mean, 0.21, 1e-12);
  EXPECT_NEAR(Find(rows, "scenic", "prm", 20, "coverage")->interval.mean, (0.28 + 0.2) / 2, 1e-12);
}

TEST(AggregateSeedsTest, GammaSweepLabelsAndBatchPairsWithEveryGamma) {
  const std::vector<SeedRun> runs = {
      {1, {Row("scenic", 10, 0.2, 0.0), Row("scenic", 10, 0.3, 1.0), Row("prm", 10, 0.1, 0.0), Row("batch", 10, 0.5, 0.0)}},
      {2, {Row("scenic", 10, 0.4, 0.0), Row("scenic", 10, 0.5, 1.0), Row("prm", 10, 0.2, 0.0), Row("batch", 10, 0.5, 0.0)}},
  };
  const std::vector<AggregateRow> rows = AggregateSeeds(runs);
  ASSERT_NE(Find(rows, "scenic_gamma0", "", 10, "coverage"), nullptr);
  EXPECT_NEAR(Find(rows, "scenic_gamma1", "", 10, "coverage")->interval.mean, 0.4, 1e-12);
  EXPECT_NE(Find(rows, "scenic_gamma0", "prm_gamma0", 10, "coverage"), nullptr);
  EXPECT_EQ(Find(rows, "scenic_gamma1", "prm_gamma0", 10, "coverage"), nullptr);  // other gamma: not paired
  EXPECT_NEAR(Find(rows, "scenic_gamma1", "batch", 10, "coverage")->interval.mean, -0.1, 1e-12);
}

TEST(ReadMetricsCsvTest, ReadsAndRefusesBrokenFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "scenic_aggregate_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "good.csv") << "planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,gamma,x\n"
                                     "scenic,10,0.25,0.01,0.1,1000,2.5,3.0,0.7,whatever\n";
  const std::vector<MetricsRow> rows = ReadMetricsCsv(dir / "good.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].pairs, 10);
  EXPECT_DOUBLE_EQ(rows[0].coverage, 0.25);
  EXPECT_DOUBLE_EQ(rows[0].gamma, 0.7);
  std::ofstream(dir / "bad.csv") << "planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,gamma\n"
                                    "scenic,ten,0.25,0.01,0.1,1000,2.5,3.0,0.7\n";
  EXPECT_THROW(ReadMetricsCsv(dir / "bad.csv"), std::runtime_error);
  std::ofstream(dir / "foreign.csv") << "a,b\n1,2\n";
  EXPECT_THROW(ReadMetricsCsv(dir / "foreign.csv"), std::runtime_error);
  EXPECT_THROW(ReadMetricsCsv(dir / "missing.csv"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace scenic
