// Several seeds of the experiment as one result: per planner and pair count the mean and a 95 %
// confidence interval (Student t) of each metric, and the paired differences between a reference
// planner (scenic) and each baseline over the same seeds. A claim rests on these, never on one run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment/experiment.h"

namespace scenic {

// Mean and the two-sided `confidence` interval mean +- t_{n-1} s / sqrt(n) (s the sample standard
// deviation). With one value the interval is that value (no spread is known); with none, n = 0.
struct Interval {
  int n = 0;
  double mean = 0, low = 0, high = 0;
};
Interval MeanInterval(const std::vector<double>& values, double confidence = 0.95);

struct SeedRun {
  std::uint64_t seed = 0;
  std::vector<MetricsRow> rows;  // as RunExperiment returns them (or ReadMetricsCsv reads them)
};

struct AggregateRow {
  std::string planner;   // the planner's label (with _gamma<g> in a sweep)
  std::string baseline;  // empty for a value; for a difference, the baseline it is "planner - baseline" of
  int pairs = 0;
  std::string metric;    // coverage, mean_error or outlier_ratio
  Interval interval;
};

// Rows of metrics.csv (the leading columns and gamma; other columns are ignored). Throws
// std::runtime_error naming the file and line for a missing file or a malformed row.
std::vector<MetricsRow> ReadMetricsCsv(const std::filesystem::path& path);

// The aggregate over seeds. A run's rows are keyed by its label (planner, and _gamma<g> when the
// runs hold several gammas) and pair count; a run that stopped early (stalled) keeps its last
// metrics at the later pair counts, since its map no longer changes; a pair count is aggregated
// only where every seed that ran the label has a row (measured or carried forward). Differences pair each seed's
// `reference` run (same gamma) with the baseline's run of the same seed at the same pair count;
// the batch baseline pairs with every gamma.
std::vector<AggregateRow> AggregateSeeds(const std::vector<SeedRun>& runs, const std::string& reference = "scenic");

// The same values, with the differences the other way round: "planner - baseline" for each named
// baseline planner and every planner of the runs that is not itself a baseline (a study's
// comparison, `scenic sweep`: baselines rrtstar, prm give scenic - rrtstar and scenic - prm).
std::vector<AggregateRow> AggregateAgainstBaselines(const std::vector<SeedRun>& runs,
                                                    const std::vector<std::string>& baselines);

// One aggregate row as the CSV fields "planner,baseline,pairs,metric,seeds,mean,ci_low,ci_high"
// (no newline) and as a JSON object with those keys: the writers here and in study.h share them.
extern const char* const kAggregateCsvHeader;
std::string AggregateCsvFields(const AggregateRow& row);
nlohmann::json AggregateRowJson(const AggregateRow& row);

// aggregate.csv (one row per entry: planner,baseline,pairs,metric,seeds,mean,ci_low,ci_high) and
// aggregate.json (the same, plus the seeds), written atomically under `dir`.
void WriteAggregate(const std::vector<AggregateRow>& rows, const std::vector<std::uint64_t>& seeds,
                    const std::filesystem::path& dir);

}  // namespace scenic
