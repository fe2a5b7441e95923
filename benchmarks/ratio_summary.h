// Runs the registered benchmarks and reports ratios between benchmarks of the same run (a fast
// path against its peer, 2 threads against 1), because the machines are shared and noisy and
// only ratios taken in one run mean something. The normal output (console or
// --benchmark_format=json on stdout) is unchanged; the ratios go to stderr and, with
// --summary_out=FILE, to a JSON file.
#pragma once

#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

namespace scenic::bench {

struct Ratio {
  std::string name;         // what the ratio says
  std::string numerator;    // benchmark run names
  std::string denominator;
  std::string counter = "items_per_second";
  double target = 0;        // the target for this ratio (0: none)
};

class RecordingReporter : public benchmark::BenchmarkReporter {
 public:
  explicit RecordingReporter(benchmark::BenchmarkReporter* display) : display_(display) {}
  bool ReportContext(const Context& context) override { return display_->ReportContext(context); }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      auto& counters = values_[run.benchmark_name()];
      for (const auto& [name, counter] : run.counters) counters[name] = counter.value;
      counters["real_time"] = run.GetAdjustedRealTime();
    }
    display_->ReportRuns(runs);
  }
  void Finalize() override { display_->Finalize(); }
  const std::map<std::string, std::map<std::string, double>>& values() const { return values_; }

 private:
  benchmark::BenchmarkReporter* display_;
  std::map<std::string, std::map<std::string, double>> values_;
};

inline int RunWithRatios(int argc, char** argv, const std::vector<Ratio>& ratios) {
  std::string summary_out;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--summary_out=", 14) == 0) summary_out = argv[i] + 14;
    else args.push_back(argv[i]);
  }
  int count = int(args.size());
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  std::unique_ptr<benchmark::BenchmarkReporter> display(benchmark::CreateDefaultDisplayReporter());
  RecordingReporter reporter(display.get());
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::ofstream file;
  if (!summary_out.empty()) file.open(summary_out);
  if (file) file << "{\n  \"ratios\": [";
  bool first = true;
  for (const Ratio& r : ratios) {
    const auto a = reporter.values().find(r.numerator), b = reporter.values().find(r.denominator);
    if (a == reporter.values().end() || b == reporter.values().end()) continue;
    const auto ca = a->second.find(r.counter), cb = b->second.find(r.counter);
    if (ca == a->second.end() || cb == b->second.end() || cb->second == 0) continue;
    const double value = ca->second / cb->second;
    std::cerr << "ratio " << r.name << ": " << value;
    if (r.target > 0) std::cerr << " (target >= " << r.target << ": " << (value >= r.target ? "met" : "NOT met") << ")";
    std::cerr << "\n";
    if (file) {
      file << (first ? "\n" : ",\n") << "    {\"name\": \"" << r.name << "\", \"value\": " << value
           << ", \"target\": " << r.target << ", \"met\": " << (r.target <= 0 || value >= r.target ? "true" : "false")
           << ", \"numerator\": \"" << r.numerator << "\", \"denominator\": \"" << r.denominator << "\"}";
      first = false;
    }
  }
  if (file) file << "\n  ]\n}\n";
  return 0;
}

}  // namespace scenic::bench
