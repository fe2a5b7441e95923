// `scenic experiment`: the offline experiment (section 4.1) on a built-in scene or --scene MESH.
// Options come, in this order of precedence (later wins): the preset (--preset), --quick, the JSON
// config file (--config FILE, keys = option names without "--"), then the command line.
#include <chrono>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <functional>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <tbb/global_control.h>

#include "experiment/aggregate.h"
#include "experiment/experiment.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "cli/experiment_options.h"
#include "io/json_io.h"
#include "geometry/file_io.h"
#include "geometry/scenes.h"

namespace scenic::cli {
namespace {

// A JSON config: an object whose keys are option names; values are strings, numbers, or arrays
// (joined with commas). "preset" and "quick" may be in it too: they apply before every other key
// (a --preset on the command line wins over the config's).
struct ConfigFile {
  std::string preset;  // empty: not set
  bool quick = false;
  std::vector<std::pair<std::string, std::string>> entries;
};

ConfigFile ParseConfig(const nlohmann::json& config, const std::string& source) {
  if (!config.is_object()) throw std::invalid_argument(source + ": the config must be a JSON object");
  ConfigFile file;
  auto text = [&source](const std::string& key, const nlohmann::json& v) -> std::string {
    if (v.is_string()) return v.get<std::string>();
    if (v.is_number_integer()) return std::to_string(v.get<long long>());
    if (v.is_number()) {
      std::ostringstream s;
      s << std::setprecision(17) << v.get<double>();
      return s.str();
    }
    throw std::invalid_argument(source + ": " + key + " must be a string, a number or an array of them");
  };
  for (const auto& [key, value] : config.items()) {
    if (key == "config") throw std::invalid_argument(source + ": a config cannot name another config");
    if (key == "quick") {
      if (!value.is_boolean()) throw std::invalid_argument(source + ": quick must be true or false");
      file.quick = value.get<bool>();
    } else if (key == "preset") {
      file.preset = text(key, value);
    } else if (value.is_array()) {
      std::vector<std::string> items;
      for (const auto& item : value) items.push_back(text(key, item));
      file.entries.emplace_back(key, JoinText(items));
    } else {
      file.entries.emplace_back(key, text(key, value));
    }
  }
  return file;
}

// "1-5", "1,3,7" or "4": distinct seeds in the order given (at most 1000).
std::vector<std::uint64_t> ParseSeeds(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  for (const std::string& item : Split(text)) {
    const std::size_t dash = item.find('-');
    const int first = ParseInt("seeds", dash == std::string::npos ? item : item.substr(0, dash));
    const int last = dash == std::string::npos ? first : ParseInt("seeds", item.substr(dash + 1));
    if (first < 0 || last < first || last - first >= 1000) throw std::invalid_argument("--seeds: bad range '" + item + "'");
    for (int k = first; k <= last; ++k) seeds.push_back(std::uint64_t(k));
  }
  if (seeds.empty() || seeds.size() > 1000) throw std::invalid_argument("--seeds: give 1 to 1000 seeds, e.g. 1-5");
  std::vector<std::uint64_t> sorted = seeds;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) throw std::invalid_argument("--seeds: a seed repeats");
  return seeds;
}

// One `scenic experiment` process for a seed, its output in its own folder and its log beside it.
pid_t SpawnSeed(const std::vector<std::string>& args, std::uint64_t seed, const std::filesystem::path& out) {
  std::vector<std::string> argv = {"scenic", "experiment"};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::filesystem::path dir = out / ("seed" + std::to_string(seed));
  for (const std::string& a : {std::string("--seed"), std::to_string(seed), std::string("--out"), dir.string()}) argv.push_back(a);
  std::vector<char*> raw;
  for (std::string& a : argv) raw.push_back(a.data());
  raw.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  const std::string log = (out / ("seed" + std::to_string(seed) + ".log")).string();
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, "/proc/self/exe", &files, nullptr, raw.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (error != 0) throw std::runtime_error("cannot start the experiment for seed " + std::to_string(seed));
  return pid;
}

// --seeds: each seed a process (`jobs` at a time), then aggregate.csv / aggregate.json over the
// seeds that finished. A failed seed is named with its log and left out; the exit code says so.
// With `aggregate_only`, the seeds' folders already under `out` are aggregated, nothing is run.
int RunSeeds(const std::vector<std::string>& child_args, const std::vector<std::uint64_t>& seeds, int jobs,
             const std::filesystem::path& out, bool aggregate_only) {
  std::filesystem::create_directories(out);
  const auto start = std::chrono::steady_clock::now();
  std::map<pid_t, std::uint64_t> running;
  std::vector<std::uint64_t> done, failed;
  std::size_t next = 0;
  if (aggregate_only) {
    done = seeds;
    next = seeds.size();
  }
  while (next < seeds.size() || !running.empty()) {
    while (next < seeds.size() && int(running.size()) < jobs) {
      running[SpawnSeed(child_args, seeds[next], out)] = seeds[next];
      std::cerr << "[seeds] seed " << seeds[next] << " started (log: " << (out / ("seed" + std::to_string(seeds[next]) + ".log")).string() << ")\n";
      ++next;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) throw std::runtime_error("waitpid failed");
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const std::uint64_t seed = it->second;
    running.erase(it);
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    (ok ? done : failed).push_back(seed);
    const double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / 60;
    std::cerr << "[seeds] seed " << seed << (ok ? " done" : " FAILED (see its log)") << " (" << done.size() + failed.size()
              << " of " << seeds.size() << ", " << std::fixed << std::setprecision(1) << minutes << " min)\n";
  }
  std::sort(done.begin(), done.end());
  std::vector<SeedRun> runs;
  for (std::uint64_t seed : done) runs.push_back({seed, ReadMetricsCsv(out / ("seed" + std::to_string(seed)) / "metrics.csv")});
  if (!runs.empty()) {
    const std::vector<AggregateRow> rows = AggregateSeeds(runs);
    WriteAggregate(rows, done, out);
    // The final pair count of each run label: mean [95 % CI] per metric.
    std::map<std::string, int> last;
    for (const AggregateRow& r : rows)
      if (r.baseline.empty()) last[r.planner] = std::max(last[r.planner], r.pairs);
    std::cout << "mean [95 % CI] over " << runs.size() << " seeds\n";
    for (const AggregateRow& r : rows) {
      if (!r.baseline.empty() || r.pairs != last[r.planner]) continue;
      std::cout << std::left << std::setw(18) << r.planner << std::setw(6) << r.pairs << std::setw(14) << r.metric
                << std::fixed << std::setprecision(4) << r.interval.mean << " [" << r.interval.low << ", " << r.interval.high
                << "]\n";
    }
    std::cout << "aggregate in " << (out / "aggregate.csv").string() << " and aggregate.json\n";
  }
  if (!failed.empty()) {
    std::cerr << "[seeds] " << failed.size() << " seed(s) failed:";
    for (std::uint64_t seed : failed) std::cerr << " " << seed;
    std::cerr << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

void CheckExperimentConfig(const nlohmann::json& config, const std::string& source) {
  ExperimentOptions options;
  SceneChoice scene;
  int threads = 0;
  std::vector<Option> table = MakeOptions(&options, &scene, &threads);
  const ConfigFile file = ParseConfig(config, source);
  ApplyPreset(file.preset.empty() ? "paper" : file.preset, &options);
  if (file.quick) ApplyQuick(&options);
  for (const auto& [name, value] : file.entries) {
    if (name == "seeds" || name == "jobs") throw std::invalid_argument(source + ": " + name + " is not a key of one run");
    try {
      SetExperimentOption(table, name, value);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(source + ": " + e.what());
    }
  }
  try {
    options.Check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
  // A mistyped built-in name would otherwise be read as a mesh path and fail only when run.
  if (!IsBuiltInScene(scene.name) && !std::filesystem::is_regular_file(scene.name))
    throw std::invalid_argument(source + ": scene '" + scene.name + "' is neither a built-in scene (" + BuiltInSceneList() +
                                ") nor a mesh file");
}

namespace {

// The command line's first pass: the preset, --quick, --config, --help and --seeds' own options;
// every other option is kept in order, to be set after the preset and the config.
struct CommandLine {
  std::string preset, config, seeds_text;
  int jobs = 2;
  bool quick = false, help = false, aggregate_only = false;
  std::vector<std::pair<std::string, std::string>> given;
  std::vector<std::string> child_args;  // what each --seeds process gets: all but --seeds, --jobs and --out
  bool seed_given = false;              // --seed on the command line
  bool seeds_given = false;             // --seeds on the command line
};

int ParseJobs(const std::string& value, const std::string& source) {
  const int jobs = ParseInt("jobs", value);
  if (jobs < 1 || jobs > 64) throw std::invalid_argument(source + "jobs must be in [1, 64]");
  return jobs;
}

CommandLine ParseCommandLine(const std::vector<std::string>& args) {
  CommandLine c;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0) throw std::invalid_argument("unexpected argument '" + a + "'");
    const std::string name = a.substr(2);
    if (name == "aggregate-only") {
      c.aggregate_only = true;
      continue;
    }
    if (name == "quick" || name == "help") {
      (name == "quick" ? c.quick : c.help) = true;
      c.child_args.push_back(a);
      continue;
    }
    if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
    const std::string& value = args[++i];
    if (name == "seeds") {
      c.seeds_text = value;
      c.seeds_given = true;
      continue;
    }
    if (name == "jobs") {
      c.jobs = ParseJobs(value, "--");
      continue;
    }
    if (name != "out") {
      c.child_args.push_back(a);
      c.child_args.push_back(value);
    }
    if (name == "preset") c.preset = value;
    else if (name == "config") c.config = value;
    else c.given.emplace_back(name, value);
    c.seed_given |= name == "seed";
  }
  return c;
}

// The preset, --quick, the config, then the command line's options (precedence in that order).
void ApplyCommandLine(CommandLine& c, std::vector<Option>& table, ExperimentOptions* options) {
  const ConfigFile file = c.config.empty() ? ConfigFile{} : ParseConfig(ReadJsonFile(c.config), c.config);
  ApplyPreset(!c.preset.empty() ? c.preset : !file.preset.empty() ? file.preset : "paper", options);
  if (c.quick || file.quick) ApplyQuick(options);
  for (const auto& [name, value] : file.entries) {
    // "seeds" and "jobs" in a config as on the command line; a --seed on the command line wins
    // (precedence), which is also how each --seeds process runs its one seed.
    if (name == "seeds") {
      if (c.seeds_text.empty()) c.seeds_text = value;
    } else if (name == "jobs") {
      c.jobs = ParseJobs(value, c.config + ": ");
    } else {
      SetExperimentOption(table, name, value);
    }
  }
  if (c.seed_given && !c.seeds_given) c.seeds_text.clear();  // the config's seeds yield to the command line's one seed
  for (const auto& [name, value] : c.given) SetExperimentOption(table, name, value);
}

void PrintHelp(const std::vector<Option>& table) {
  std::cout << "usage: scenic experiment [--preset paper|ground] [--quick] [--config FILE.json] [options]\n"
               "  --preset NAME        paper (section 4.1.1, default) or ground (section 5)\n"
               "  --quick              a small run (under a minute) for tests\n"
               "  --config FILE        JSON object of options, e.g. {\"pairs\": 50, \"gamma\": [0, 0.7]}; it may hold\n"
               "                       \"preset\" and \"quick\": true as well\n"
               "  --seeds LIST         run each seed (1-5, or 1,3,7) as its own process into DIR/seed<k>/, then\n"
               "                       write DIR/aggregate.csv and aggregate.json (mean, 95 % CI, paired differences)\n"
               "  --jobs N             --seeds processes at a time (2)\n"
               "  --aggregate-only     with --seeds: aggregate the seed folders already in --out, run nothing\n"
               "options (current values, after the preset, --quick and the config):\n";
  PrintOptions(std::cout, table);
  std::cout << "Writes metrics.csv, summary.json and PLY files to --out; scripts/plot_experiment.py DIR draws\n"
               "the figures (scripts/run does both).\n";
}

// Each run's last row, as a table on stdout.
void PrintResults(const std::vector<MetricsRow>& rows, const ExperimentOptions& options) {
  std::cout << std::left << std::setw(18) << "planner" << std::right << std::setw(7) << "pairs" << std::setw(10)
            << "coverage" << std::setw(12) << "mean_err_mm" << std::setw(10) << "outliers" << std::setw(9) << "points"
            << std::setw(9) << "path_m" << std::setw(9) << "seconds" << "\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const bool last_of_run = i + 1 == rows.size() || rows[i + 1].planner != rows[i].planner ||
                             rows[i + 1].gamma != rows[i].gamma;
    if (!last_of_run) continue;
    const MetricsRow& r = rows[i];
    std::ostringstream name;
    name << r.planner;
    if (options.gammas.size() > 1 && !IsBatch(r.planner)) name << " g=" << r.gamma;
    std::cout << std::left << std::setw(18) << name.str() << std::right << std::setw(7) << r.pairs << std::fixed
              << std::setprecision(3) << std::setw(10) << r.coverage << std::setprecision(2) << std::setw(12)
              << r.mean_error * 1000 << std::setprecision(3) << std::setw(10) << r.outlier_ratio << std::setw(9) << r.points
              << std::setprecision(1) << std::setw(9) << r.path_length << std::setw(9) << r.seconds << "\n";
  }
  std::cout << "results in " << options.out.string() << " (metrics.csv, summary.json, *.ply)\n";
}

// One experiment in this process, on `threads` worker threads (0: all).
int RunOne(ExperimentOptions& options, const SceneChoice& scene, int threads) {
  const TriangleMesh mesh = IsBuiltInScene(scene.name) ? MakeBuiltInScene(scene.name) : LoadMesh(scene.name, scene.mesh);
  std::optional<tbb::global_control> thread_limit;
  if (threads > 0) {  // TBB (ray casting, metrics) and OpenCV (image matching) alike
    thread_limit.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    cv::setNumThreads(threads);
  }
  options.scene_name = scene.name;
  const std::vector<MetricsRow> rows = RunExperiment(mesh, options);
  if (const std::optional<std::uint64_t> house = HouseSceneSeed(scene.name))  // which room is where
    WriteFileAtomically(options.out / "house_plan.json", HousePlanToJson(MakeHousePlan(*house)).dump(1) + "\n");
  PrintResults(rows, options);
  return 0;
}

}  // namespace

int RunExperimentCommand(const std::vector<std::string>& args) {
  ExperimentOptions options;
  options.world_cache = DefaultWorldCache();
  SceneChoice scene;
  int threads = 0;
  std::vector<Option> table = MakeOptions(&options, &scene, &threads);
  CommandLine c = ParseCommandLine(args);
  ApplyCommandLine(c, table, &options);
  if (c.help) {
    PrintHelp(table);
    return 0;
  }
  options.Check();
  if (c.aggregate_only && c.seeds_text.empty()) throw std::invalid_argument("--aggregate-only needs --seeds");
  if (!c.seeds_text.empty()) {
    if (c.seed_given) throw std::invalid_argument("--seed and --seeds exclude each other");
    return RunSeeds(c.child_args, ParseSeeds(c.seeds_text), c.jobs, options.out, c.aggregate_only);
  }
  return RunOne(options, scene, threads);
}

}  // namespace scenic::cli
