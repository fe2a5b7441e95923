#include "benchmarks/experiment/aggregate.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>
#include <nlohmann/json.hpp>

#include "geometry/file_io.h"

namespace scenic {
namespace {

const char* const kMetrics[] = {"coverage", "mean_error", "outlier_ratio"};

double MetricOf(const MetricsRow& row, const std::string& metric) {
  if (metric == "coverage") return row.coverage;
  if (metric == "mean_error") return row.mean_error;
  return row.outlier_ratio;
}

// Per run label: its rows by pair count, carried forward to `last_pairs` when it stopped early.
using Series = std::map<int, const MetricsRow*>;

std::map<std::string, Series> SeriesOf(const SeedRun& run, bool sweep) {
  std::map<std::string, Series> series;
  for (const MetricsRow& row : run.rows) series[RunLabel(row.planner, row.gamma, sweep)][row.pairs] = &row;
  return series;
}

}  // namespace

Interval MeanInterval(const std::vector<double>& values, double confidence) {
  Interval interval;
  interval.n = int(values.size());
  if (values.empty()) return interval;
  double sum = 0;
  for (double v : values) sum += v;
  interval.mean = sum / double(values.size());
  interval.low = interval.high = interval.mean;
  if (values.size() < 2) return interval;
  double squares = 0;
  for (double v : values) squares += (v - interval.mean) * (v - interval.mean);
  const double sd = std::sqrt(squares / double(values.size() - 1));
  const boost::math::students_t t(double(values.size() - 1));
  const double half = boost::math::quantile(t, 0.5 + 0.5 * confidence) * sd / std::sqrt(double(values.size()));
  interval.low = interval.mean - half;
  interval.high = interval.mean + half;
  return interval;
}

std::vector<MetricsRow> ReadMetricsCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::string line;
  std::getline(in, line);
  if (line.rfind("planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds,gamma", 0) != 0)
    throw std::runtime_error(path.string() + ": not a metrics.csv (header)");
  std::vector<MetricsRow> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    std::vector<std::string> cells;
    std::stringstream fields(line);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    if (cells.size() < 9) throw std::runtime_error(path.string() + ":" + std::to_string(number) + ": too few columns");
    MetricsRow row;
    try {
      row.planner = cells[0];
      row.pairs = std::stoi(cells[1]);
      row.coverage = std::stod(cells[2]);
      row.mean_error = std::stod(cells[3]);
      row.outlier_ratio = std::stod(cells[4]);
      row.points = std::size_t(std::stoull(cells[5]));
      row.path_length = std::stod(cells[6]);
      row.seconds = std::stod(cells[7]);
      row.gamma = std::stod(cells[8]);
    } catch (const std::exception&) {
      throw std::runtime_error(path.string() + ":" + std::to_string(number) + ": malformed number");
    }
    rows.push_back(row);
  }
  return rows;
}

std::vector<AggregateRow> AggregateSeeds(const std::vector<SeedRun>& runs, const std::string& reference) {
  std::set<double> gammas;
  for (const SeedRun& run : runs)
    for (const MetricsRow& row : run.rows)
      if (row.planner != "batch") gammas.insert(row.gamma);
  const bool sweep = gammas.size() > 1;
  std::vector<std::map<std::string, Series>> per_seed;
  std::map<std::string, std::set<int>> pair_counts;  // per label, every pair count any seed measured
  std::map<std::string, double> gamma_of;
  for (const SeedRun& run : runs) {
    per_seed.push_back(SeriesOf(run, sweep));
    for (const auto& [label, series] : per_seed.back())
      for (const auto& [pairs, row] : series) {
        pair_counts[label].insert(pairs);
        gamma_of[label] = row->gamma;
      }
  }
  // The row of a label at a pair count in one seed: the measured one, or the last one if the
  // run stopped before (carried forward); none if the run never got there and did not stop.
  auto at = [&](std::size_t seed, const std::string& label, int pairs) -> const MetricsRow* {
    const auto series = per_seed[seed].find(label);
    if (series == per_seed[seed].end()) return nullptr;
    const auto exact = series->second.find(pairs);
    if (exact != series->second.end()) return exact->second;
    const auto last = std::prev(series->second.end());
    return last->first < pairs ? last->second : nullptr;
  };
  // A pair count is aggregated only where every seed that ran the label has a value there (a run
  // that stalled at 97 pairs gives no row at 97 while the others measured at 90 and 100 only).
  auto complete = [&](const std::string& label, int pairs) {
    for (std::size_t s = 0; s < per_seed.size(); ++s)
      if (per_seed[s].count(label) && at(s, label, pairs) == nullptr) return false;
    return true;
  };
  std::vector<AggregateRow> rows;
  for (const auto& [label, counts] : pair_counts)
    for (int pairs : counts) {
      if (!complete(label, pairs)) continue;
      for (const char* metric : kMetrics) {
        std::vector<double> values;
        for (std::size_t s = 0; s < per_seed.size(); ++s)
          if (const MetricsRow* row = at(s, label, pairs)) values.push_back(MetricOf(*row, metric));
        rows.push_back({label, "", pairs, metric, MeanInterval(values)});
      }
    }
  // Paired differences: reference - baseline, seed by seed.
  for (const auto& [label, counts] : pair_counts) {
    if (label.rfind(reference, 0) != 0 || (label != reference && label.rfind(reference + "_gamma", 0) != 0)) continue;
    for (const auto& [baseline, baseline_counts] : pair_counts) {
      if (baseline == label) continue;
      const bool is_reference = baseline.rfind(reference, 0) == 0 &&
                                (baseline == reference || baseline.rfind(reference + "_gamma", 0) == 0);
      if (is_reference) continue;
      if (baseline != "batch" && gamma_of[baseline] != gamma_of[label]) continue;
      for (int pairs : counts) {
        if (!complete(label, pairs) || !complete(baseline, pairs)) continue;
        for (const char* metric : kMetrics) {
          std::vector<double> differences;
          for (std::size_t s = 0; s < per_seed.size(); ++s) {
            const MetricsRow* a = at(s, label, pairs);
            const MetricsRow* b = at(s, baseline, pairs);
            if (a && b) differences.push_back(MetricOf(*a, metric) - MetricOf(*b, metric));
          }
          if (!differences.empty()) rows.push_back({label, baseline, pairs, metric, MeanInterval(differences)});
        }
      }
    }
  }
  return rows;
}

void WriteAggregate(const std::vector<AggregateRow>& rows, const std::vector<std::uint64_t>& seeds,
                    const std::filesystem::path& dir) {
  std::ostringstream csv;
  csv.precision(10);
  csv << "planner,baseline,pairs,metric,seeds,mean,ci_low,ci_high\n";
  nlohmann::json json;
  json["seeds"] = seeds;
  json["confidence"] = 0.95;
  json["rows"] = nlohmann::json::array();
  for (const AggregateRow& r : rows) {
    csv << r.planner << ',' << r.baseline << ',' << r.pairs << ',' << r.metric << ',' << r.interval.n << ','
        << r.interval.mean << ',' << r.interval.low << ',' << r.interval.high << '\n';
    json["rows"].push_back({{"planner", r.planner}, {"baseline", r.baseline}, {"pairs", r.pairs}, {"metric", r.metric},
                            {"seeds", r.interval.n}, {"mean", r.interval.mean}, {"ci_low", r.interval.low},
                            {"ci_high", r.interval.high}});
  }
  WriteFileAtomically(dir / "aggregate.csv", csv.str());
  WriteFileAtomically(dir / "aggregate.json", json.dump(2) + "\n");
}

}  // namespace scenic
