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
#include "io/json_io.h"
#include "geometry/file_io.h"
#include "geometry/scenes.h"

namespace scenic::cli {
namespace {

std::vector<std::string> Split(const std::string& list) {
  std::vector<std::string> items;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}

struct SceneChoice {
  std::string name = "room";  // a built-in scene (geometry/scenes.h) or a mesh file
  MeshLoadOptions mesh;
};

struct Option {
  std::string name, argument, help;
  std::function<void(const std::string&)> set;
  std::function<std::string()> current;
};

std::string Join(const std::vector<double>& values) {
  std::ostringstream out;
  for (std::size_t i = 0; i < values.size(); ++i) out << (i ? "," : "") << values[i];
  return out.str();
}

std::string JoinText(const std::vector<std::string>& items) {
  std::string joined;
  for (const std::string& item : items) {
    if (!joined.empty()) joined.push_back(',');
    joined.append(item);
  }
  return joined;
}

// Numbers separated by commas or semicolons, `count` of them or a multiple when `multiple`.
std::vector<double> ParseNumbers(const std::string& text, std::size_t count, bool multiple, const char* what) {
  std::vector<double> numbers;
  std::string item;
  std::stringstream in(text);
  while (std::getline(in, item, ';'))
    for (const std::string& n : Split(item)) numbers.push_back(ParseNumber(what, n));
  if (numbers.empty() || (multiple ? numbers.size() % count != 0 : numbers.size() != count))
    throw std::invalid_argument(std::string("must be ") + what + ", got '" + text + "'");
  for (double v : numbers)
    if (!std::isfinite(v)) throw std::invalid_argument(std::string("must be finite numbers, got '") + text + "'");
  return numbers;
}

AlignedBox ParseBounds(const std::string& text) {
  const std::vector<double> v = ParseNumbers(text, 6, false, "xmin,ymin,zmin,xmax,ymax,zmax");
  AlignedBox box{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}};
  if (!(box.min.array() < box.max.array()).all())
    throw std::invalid_argument("must have each min below its max, got '" + text + "'");
  return box;
}

std::vector<Pose> ParseStartPoses(const std::string& text) {
  const std::vector<double> v = ParseNumbers(text, 4, true, "x,y,z,yaw_deg[;x,y,z,yaw_deg...]");
  std::vector<Pose> poses;
  for (std::size_t i = 0; i < v.size(); i += 4)
    poses.push_back(Pose::FromPositionYawPitch({v[i], v[i + 1], v[i + 2]}, v[i + 3] * M_PI / 180, 0));
  return poses;
}

std::string ShowNumbers(const std::vector<double>& v, std::size_t group) {
  std::ostringstream s;
  for (std::size_t i = 0; i < v.size(); ++i) s << (i == 0 ? "" : i % group == 0 ? ";" : ",") << v[i];
  return s.str();
}

std::vector<Option> MakeOptions(ExperimentOptions* o, SceneChoice* scene, int* threads) {
  auto number = [](double* field) {
    return [field](const std::string& v) { *field = ParseNumber("value", v); };
  };
  auto integer = [](int* field) {
    return [field](const std::string& v) { *field = ParseInt("value", v); };
  };
  auto show = [](auto* field) {
    return [field]() { std::ostringstream s; s << *field; return s.str(); };
  };
  auto space = [](StateSpace* field) {
    return [field](const std::string& v) { *field = StateSpaceFromString(v); };
  };
  auto show_space = [](StateSpace* field) { return [field]() { return std::string(ToString(*field)); }; };
  return {
      {"planners", "LIST", "comma-separated of " + JoinText(ExperimentPlannerNames()),
       [o](const std::string& v) { o->planners = Split(v); },
       [o]() { return JoinText(o->planners); }},
      {"pairs", "N", "stereo pairs per active planner", integer(&o->pairs), show(&o->pairs)},
      {"agents", "N", "cameras (2 in the paper)", integer(&o->agents), show(&o->agents)},
      {"batch-pairs", "N", "pairs of the batch baseline", integer(&o->batch_pairs), show(&o->batch_pairs)},
      {"dataset-poses", "N", "poses of the dense dataset (evenly spaced along its route)", integer(&o->dataset.poses), show(&o->dataset.poses)},
      {"dataset-sweeps", "N", "passes of the dataset route over the whole scene", integer(&o->dataset.sweeps), show(&o->dataset.sweeps)},
      {"dataset-scaling", "on|off", "grow the dataset until random poses snap within 0.12 m / 20 deg (median)",
       [o](const std::string& v) {
         if (v != "on" && v != "off") throw std::invalid_argument("must be on or off");
         o->dataset_scaling = v == "on";
       },
       [o]() { return std::string(o->dataset_scaling ? "on" : "off"); }},
      {"bounds", "X0,Y0,Z0,X1,Y1,Z1", "the region to reconstruct and explore, metres in the scene's frame after --up (default: the mesh's box)",
       [o](const std::string& v) { o->bounds = ParseBounds(v); },
       [o]() {
         if (!o->bounds) return std::string("mesh");
         const AlignedBox& b = *o->bounds;
         return ShowNumbers({b.min.x(), b.min.y(), b.min.z(), b.max.x(), b.max.y(), b.max.z()}, 6);
       }},
      {"start", "X,Y,Z,YAW[;...]", "each agent's start pose, metres and degrees (default: the dataset pose nearest the centre)",
       [o](const std::string& v) { o->start = ParseStartPoses(v); },
       [o]() {
         if (o->start.empty()) return std::string("auto");
         std::vector<double> v;
         for (const Pose& p : o->start) {
           const Eigen::Vector3d f = p.rotation * Eigen::Vector3d::UnitZ();
           v.insert(v.end(), {p.position.x(), p.position.y(), p.position.z(), std::atan2(f.y(), f.x()) * 180 / M_PI});
         }
         return ShowNumbers(v, 4);
       }},
      {"snap-rotation-weight", "W", "metres per radian of the snap metric", number(&o->snap_rotation_weight), show(&o->snap_rotation_weight)},
      {"visibility-cell", "M", "cell size of the visible surface (metres)", number(&o->visibility_cell), show(&o->visibility_cell)},
      {"poses", "dataset|free", "snap planned poses to the dataset, or not",
       [o](const std::string& v) {
         if (v != "dataset" && v != "free") throw std::invalid_argument("must be dataset or free");
         o->snap_to_dataset = v == "dataset";
       },
       [o]() { return std::string(o->snap_to_dataset ? "dataset" : "free"); }},
      {"particles", "N", "SMC particles per agent", integer(&o->particles), show(&o->particles)},
      {"voxel-size", "M", "the map's voxel edge, metres", number(&o->resolution), show(&o->resolution)},
      {"gamma", "G[,G...]", "NBV cost of unobserved rays; a list runs the figure-7 sweep",
       [o](const std::string& v) {
         o->gammas.clear();
         for (const std::string& g : Split(v)) o->gammas.push_back(ParseNumber("gamma", g));
       },
       [o]() { return Join(o->gammas); }},
      {"lambda-unit", "U", "unit of lambda in eq. 2, m^2 (1: covariances in m^2, the paper's literal reading; 0: the squared voxel size)",
       number(&o->lambda_unit), show(&o->lambda_unit)},
      {"min-covisible", "S", "least share of a collaborative mover's view its partner must be predicted to see (0: no check)",
       number(&o->min_covisible_share), show(&o->min_covisible_share)},
      {"look-through", "M", "depth (m) before which the NBV cost's rays look through unobserved space (0: the first non-empty voxel)",
       number(&o->look_through), show(&o->look_through)},
      {"never-sit", "on|off", "exclude a goal the agent has reached or sat at for more than 3 iterations, and estimate it again",
       [o](const std::string& v) {
         if (v != "on" && v != "off") throw std::invalid_argument("must be on or off");
         o->never_sit = v == "on";
       },
       [o]() { return std::string(o->never_sit ? "on" : "off"); }},
      {"alpha", "A", "stereo baseline ratio of eq. 5", number(&o->alpha), show(&o->alpha)},
      {"weight-baseline", "W", "sigma_1 of eq. 9", number(&o->weight_baseline), show(&o->weight_baseline)},
      {"weight-vergence", "W", "sigma_2 of eq. 9", number(&o->weight_vergence), show(&o->weight_vergence)},
      {"weight-intersection", "W", "sigma_3 of eq. 9", number(&o->weight_intersection), show(&o->weight_intersection)},
      {"inlier-threshold", "D", "d_i of the metrics, metres", number(&o->inlier_threshold), show(&o->inlier_threshold)},
      {"goal-space", "yaw|se2|se3", "state space of the SMC particles", space(&o->goal_space), show_space(&o->goal_space)},
      {"plan-space", "yaw|se2|se3", "state space of the planners", space(&o->plan_space), show_space(&o->plan_space)},
      {"camera-height", "H", "SE(2): fixed camera height, metres", number(&o->camera_height), show(&o->camera_height)},
      {"step", "S", "planner step Delta_q, metres", number(&o->step), show(&o->step)},
      {"gain", "NAME", "the SMC goal's view cost: " + ViewGainNames(),
       [o](const std::string& v) {
         const std::optional<ViewGain> gain = ParseViewGain(v);
         if (!gain) throw std::invalid_argument("--gain must be one of " + ViewGainNames() + ", got " + v);
         o->gain = *gain;
       },
       [o]() { return std::string(ToString(o->gain)); }},
      {"robot-radius", "R", "radius of each agent's body (navigability, cleared space), metres", number(&o->robot_radius),
       show(&o->robot_radius)},
      {"max-angle-step", "R", "largest rotation of one executed move, radians", number(&o->max_angle_step), show(&o->max_angle_step)},
      {"plan-iterations", "N", "work budget of each planning call (the same seed gives the same run)", integer(&o->plan_iterations), show(&o->plan_iterations)},
      {"baseline-rounds", "N", "RRT* and PRM: rounds of --plan-iterations while no path reaches the goal", integer(&o->baseline_budget_rounds),
       show(&o->baseline_budget_rounds)},
      {"plan-seconds", "T", "safety cap on each planning call (a capped call is machine-dependent)", number(&o->plan_seconds), show(&o->plan_seconds)},
      {"sensor", "images|synthetic", "render and match, or the synthetic sensor",
       [o](const std::string& v) {
         if (v != "images" && v != "synthetic") throw std::invalid_argument("must be images or synthetic");
         o->synthetic_sensor = v == "synthetic";
       },
       [o]() { return std::string(o->synthetic_sensor ? "synthetic" : "images"); }},
      {"map-depths", "on|off", "the stereo disparity range from the map's depth in view, where it is known",
       [o](const std::string& v) {
         if (v != "on" && v != "off") throw std::invalid_argument("must be on or off");
         o->map_depths = v == "on";
       },
       [o]() { return std::string(o->map_depths ? "on" : "off"); }},
      {"feature-families", "N", "sweeping directions the plane sweep may take from the pair's sparse features (0: none)",
       integer(&o->feature_families), show(&o->feature_families)},
      {"metrics-every", "N", "pairs between metric rows", integer(&o->metrics_every), show(&o->metrics_every)},
      {"particle-snapshots", "K[,K...]", "iterations whose particle sets are written as PLY",
       [o](const std::string& v) {
         o->particle_snapshots.clear();
         for (const std::string& k : Split(v)) o->particle_snapshots.push_back(ParseInt("particle-snapshots", k));
       },
       [o]() {
         std::vector<std::string> items;
         for (int k : o->particle_snapshots) items.push_back(std::to_string(k));
         return JoinText(items);
       }},
      {"scene", "NAME|MESH", "built-in scene (room, gallery, house, house:SEED) or an OBJ/PLY/OFF file (metres)",
       [scene](const std::string& v) { scene->name = v; }, [scene]() { return scene->name; }},
      {"scale", "S", "scale of a --scene mesh", number(&scene->mesh.scale), show(&scene->mesh.scale)},
      {"up", "y|z", "up axis of a --scene mesh",
       [scene](const std::string& v) { scene->mesh.up = v.size() == 1 ? v[0] : '?'; },
       [scene]() { return std::string(1, scene->mesh.up); }},
      {"threads", "N", "worker threads of this process (0: all; the same seed gives the same numbers with any)",
       [threads](const std::string& v) {
         *threads = ParseInt("threads", v);
         if (*threads < 0 || *threads > 1024) throw std::invalid_argument("must be in [0, 1024]");
       },
       show(threads)},
      {"seed", "S", "random seed", [o](const std::string& v) { o->seed = std::uint64_t(ParseInt("seed", v)); }, show(&o->seed)},
      {"out", "DIR", "output directory", [o](const std::string& v) { o->out = v; }, [o]() { return o->out.string(); }},
  };
}

void ApplyQuick(ExperimentOptions* o) {
  o->pairs = 8;
  o->batch_pairs = 8;
  o->particles = 200;
  o->synthetic_sensor = true;
  o->metrics_every = 2;
  o->particle_snapshots = {1};
}

void Set(std::vector<Option>& options, const std::string& name, const std::string& value) {
  for (Option& option : options)
    if (option.name == name) {
      try {
        option.set(value);
      } catch (const std::exception& e) {
        throw std::invalid_argument("--" + name + ": " + e.what());
      }
      return;
    }
  throw std::invalid_argument("unknown option --" + name + " (see scenic experiment --help)");
}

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
      Set(table, name, value);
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

int RunExperimentCommand(const std::vector<std::string>& args) {
  ExperimentOptions options;
  SceneChoice scene;
  int threads = 0;
  std::vector<Option> table = MakeOptions(&options, &scene, &threads);
  // First pass: the preset, --quick, --config and --help; the rest in order afterwards.
  std::string preset, config, seeds_text;
  int jobs = 2;
  bool quick = false, help = false, aggregate_only = false;
  std::vector<std::pair<std::string, std::string>> given;
  std::vector<std::string> child_args;  // what each --seeds process gets: all but --seeds, --jobs and --out
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0) throw std::invalid_argument("unexpected argument '" + a + "'");
    const std::string name = a.substr(2);
    if (name == "aggregate-only") {
      aggregate_only = true;
      continue;
    }
    if (name == "quick" || name == "help") {
      (name == "quick" ? quick : help) = true;
      child_args.push_back(a);
      continue;
    }
    if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
    const std::string& value = args[++i];
    if (name == "seeds") {
      seeds_text = value;
      continue;
    }
    if (name == "jobs") {
      jobs = ParseInt("jobs", value);
      if (jobs < 1 || jobs > 64) throw std::invalid_argument("--jobs must be in [1, 64]");
      continue;
    }
    if (name != "out") {
      child_args.push_back(a);
      child_args.push_back(value);
    }
    if (name == "preset") preset = value;
    else if (name == "config") config = value;
    else given.emplace_back(name, value);
  }
  const ConfigFile file = config.empty() ? ConfigFile{} : ParseConfig(ReadJsonFile(config), config);
  ApplyPreset(!preset.empty() ? preset : !file.preset.empty() ? file.preset : "paper", &options);
  if (quick || file.quick) ApplyQuick(&options);
  for (const auto& [name, value] : file.entries) {
    // "seeds" and "jobs" in a config as on the command line; a --seed on the command line wins
    // (precedence), which is also how each --seeds process runs its one seed.
    if (name == "seeds") {
      if (seeds_text.empty()) seeds_text = value;
    } else if (name == "jobs") {
      jobs = ParseInt("jobs", value);
      if (jobs < 1 || jobs > 64) throw std::invalid_argument(config + ": jobs must be in [1, 64]");
    } else {
      Set(table, name, value);
    }
  }
  bool seed_on_command_line = false;
  for (const auto& [name, value] : given) seed_on_command_line |= name == "seed";
  if (seed_on_command_line && !seeds_text.empty() &&
      std::find(args.begin(), args.end(), "--seeds") == args.end())
    seeds_text.clear();  // the config's seeds yield to the command line's one seed
  for (const auto& [name, value] : given) Set(table, name, value);
  if (help) {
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
    for (const Option& o : table)
      std::cout << "  --" << std::left << std::setw(20) << (o.name + " " + o.argument) << " " << o.help << " ("
                << o.current() << ")\n";
    std::cout << "Writes metrics.csv, summary.json and PLY files to --out; scripts/plot_experiment.py DIR draws\n"
                 "the figures (scripts/run does both).\n";
    return 0;
  }
  options.Check();
  if (aggregate_only && seeds_text.empty()) throw std::invalid_argument("--aggregate-only needs --seeds");
  if (!seeds_text.empty()) {
    if (seed_on_command_line) throw std::invalid_argument("--seed and --seeds exclude each other");
    return RunSeeds(child_args, ParseSeeds(seeds_text), jobs, options.out, aggregate_only);
  }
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
    if (options.gammas.size() > 1 && r.planner != "batch") name << " g=" << r.gamma;
    std::cout << std::left << std::setw(18) << name.str() << std::right << std::setw(7) << r.pairs << std::fixed
              << std::setprecision(3) << std::setw(10) << r.coverage << std::setprecision(2) << std::setw(12)
              << r.mean_error * 1000 << std::setprecision(3) << std::setw(10) << r.outlier_ratio << std::setw(9) << r.points
              << std::setprecision(1) << std::setw(9) << r.path_length << std::setw(9) << r.seconds << "\n";
  }
  std::cout << "results in " << options.out.string() << " (metrics.csv, summary.json, *.ply)\n";
  return 0;
}

}  // namespace scenic::cli
