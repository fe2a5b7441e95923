#include "experiment/aggregate.h"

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

namespace {

// The seeds' runs as one table: per seed, label and pair count the row measured there, or the
// last one if the run stopped before (carried forward, its map no longer changes).
class SeedTable {
 public:
  explicit SeedTable(const std::vector<SeedRun>& runs) {
    std::set<double> gammas;
    for (const SeedRun& run : runs)
      for (const MetricsRow& row : run.rows)
        if (!IsBatch(row.planner)) gammas.insert(row.gamma);
    const bool sweep = gammas.size() > 1;
    for (const SeedRun& run : runs) {
      per_seed_.push_back(SeriesOf(run, sweep));
      for (const auto& [label, series] : per_seed_.back())
        for (const auto& [pairs, row] : series) {
          pair_counts_[label].insert(pairs);
          planner_of_[label] = row->planner;
          gamma_of_[label] = row->gamma;
        }
    }
  }

  // The row of a label at a pair count in one seed; none if the run never got there and did not stop.
  const MetricsRow* At(std::size_t seed, const std::string& label, int pairs) const {
    const auto series = per_seed_[seed].find(label);
    if (series == per_seed_[seed].end()) return nullptr;
    const auto exact = series->second.find(pairs);
    if (exact != series->second.end()) return exact->second;
    const auto last = std::prev(series->second.end());
    return last->first < pairs ? last->second : nullptr;
  }

  // A pair count is aggregated only where every seed that ran the label has a value there (a run
  // that stalled at 97 pairs gives no row at 97 while the others measured at 90 and 100 only).
  bool Complete(const std::string& label, int pairs) const {
    for (std::size_t s = 0; s < per_seed_.size(); ++s)
      if (per_seed_[s].count(label) && At(s, label, pairs) == nullptr) return false;
    return true;
  }

  std::vector<AggregateRow> Values() const {
    std::vector<AggregateRow> rows;
    for (const auto& [label, counts] : pair_counts_)
      for (int pairs : counts) {
        if (!Complete(label, pairs)) continue;
        for (const char* metric : kMetrics) {
          std::vector<double> values;
          for (std::size_t s = 0; s < per_seed_.size(); ++s)
            if (const MetricsRow* row = At(s, label, pairs)) values.push_back(MetricOf(*row, metric));
          rows.push_back({label, "", pairs, metric, MeanInterval(values)});
        }
      }
    return rows;
  }

  // Paired differences "minuend - subtrahend", seed by seed, for every label of the two planners
  // that run at the same gamma (the batch baseline pairs with every gamma).
  std::vector<AggregateRow> Differences(const std::string& minuend, const std::string& subtrahend) const {
    std::vector<AggregateRow> rows;
    for (const auto& [label, counts] : pair_counts_) {
      if (planner_of_.at(label) != minuend) continue;
      for (const auto& [other, other_counts] : pair_counts_) {
        if (planner_of_.at(other) != subtrahend) continue;
        if (!IsBatch(minuend) && !IsBatch(subtrahend) && gamma_of_.at(other) != gamma_of_.at(label)) continue;
        for (int pairs : counts) {
          if (!Complete(label, pairs) || !Complete(other, pairs)) continue;
          for (const char* metric : kMetrics) {
            std::vector<double> differences;
            for (std::size_t s = 0; s < per_seed_.size(); ++s) {
              const MetricsRow* a = At(s, label, pairs);
              const MetricsRow* b = At(s, other, pairs);
              if (a && b) differences.push_back(MetricOf(*a, metric) - MetricOf(*b, metric));
            }
            if (!differences.empty()) rows.push_back({label, other, pairs, metric, MeanInterval(differences)});
          }
        }
      }
    }
    return rows;
  }

  std::set<std::string> Planners() const {
    std::set<std::string> planners;
    for (const auto& [label, planner] : planner_of_) planners.insert(planner);
    return planners;
  }

 private:
  std::vector<std::map<std::string, Series>> per_seed_;
  std::map<std::string, std::set<int>> pair_counts_;  // per label, every pair count any seed measured
  std::map<std::string, std::string> planner_of_;
  std::map<std::string, double> gamma_of_;
};

void Append(std::vector<AggregateRow>* rows, std::vector<AggregateRow> more) {
  rows->insert(rows->end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
}

}  // namespace

std::vector<AggregateRow> AggregateSeeds(const std::vector<SeedRun>& runs, const std::string& reference) {
  const SeedTable table(runs);
  std::vector<AggregateRow> rows = table.Values();
  for (const std::string& planner : table.Planners())
    if (planner != reference) Append(&rows, table.Differences(reference, planner));
  return rows;
}

std::vector<AggregateRow> AggregateAgainstBaselines(const std::vector<SeedRun>& runs,
                                                    const std::vector<std::string>& baselines) {
  const SeedTable table(runs);
  std::vector<AggregateRow> rows = table.Values();
  const auto is_baseline = [&](const std::string& planner) {
    return std::find(baselines.begin(), baselines.end(), planner) != baselines.end();
  };
  for (const std::string& baseline : baselines)
    for (const std::string& planner : table.Planners())
      if (!is_baseline(planner)) Append(&rows, table.Differences(planner, baseline));
  return rows;
}

const char* const kAggregateCsvHeader = "planner,baseline,pairs,metric,seeds,mean,ci_low,ci_high";

std::string AggregateCsvFields(const AggregateRow& r) {
  std::ostringstream csv;
  csv.precision(10);
  csv << r.planner << ',' << r.baseline << ',' << r.pairs << ',' << r.metric << ',' << r.interval.n << ','
      << r.interval.mean << ',' << r.interval.low << ',' << r.interval.high;
  return csv.str();
}

nlohmann::json AggregateRowJson(const AggregateRow& r) {
  return {{"planner", r.planner}, {"baseline", r.baseline}, {"pairs", r.pairs}, {"metric", r.metric},
          {"seeds", r.interval.n}, {"mean", r.interval.mean}, {"ci_low", r.interval.low}, {"ci_high", r.interval.high}};
}

void WriteAggregate(const std::vector<AggregateRow>& rows, const std::vector<std::uint64_t>& seeds,
                    const std::filesystem::path& dir) {
  std::ostringstream csv;
  csv << kAggregateCsvHeader << '\n';
  nlohmann::json json;
  json["seeds"] = seeds;
  json["confidence"] = 0.95;
  json["rows"] = nlohmann::json::array();
  for (const AggregateRow& r : rows) {
    csv << AggregateCsvFields(r) << '\n';
    json["rows"].push_back(AggregateRowJson(r));
  }
  WriteFileAtomically(dir / "aggregate.csv", csv.str());
  WriteFileAtomically(dir / "aggregate.json", json.dump(2) + "\n");
}

}  // namespace scenic
