#include "cli/experiment_options.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "cli/args.h"

namespace scenic::cli {
std::vector<std::string> Split(const std::string& list) {
  std::vector<std::string> items;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}


std::string JoinText(const std::vector<std::string>& items) {
  std::string joined;
  for (const std::string& item : items) {
    if (!joined.empty()) joined.push_back(',');
    joined.append(item);
  }
  return joined;
}

namespace {

std::string Join(const std::vector<double>& values) {
  std::ostringstream out;
  for (std::size_t i = 0; i < values.size(); ++i) out << (i ? "," : "") << values[i];
  return out.str();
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

// An on|off option's setter and current value.
std::function<void(const std::string&)> SetOnOff(bool* field) {
  return [field](const std::string& v) {
    if (v != "on" && v != "off") throw std::invalid_argument("must be on or off");
    *field = v == "on";
  };
}
std::function<std::string()> ShowOnOff(const bool* field) {
  return [field]() { return std::string(*field ? "on" : "off"); };
}

// Setters and current values of the table's plain fields.
std::function<void(const std::string&)> Number(double* field) {
  return [field](const std::string& v) { *field = ParseNumber("value", v); };
}
std::function<void(const std::string&)> Integer(int* field) {
  return [field](const std::string& v) { *field = ParseInt("value", v); };
}
template <typename T>
std::function<std::string()> Show(T* field) {
  return [field]() { std::ostringstream s; s << *field; return s.str(); };
}
std::function<void(const std::string&)> Space(StateSpace* field) {
  return [field](const std::string& v) { *field = StateSpaceFromString(v); };
}
std::function<std::string()> ShowSpace(StateSpace* field) {
  return [field]() { return std::string(ToString(*field)); };
}

// The run's planners and pairs, the dataset and the world.
std::vector<Option> RunAndWorldOptions(ExperimentOptions* o) {
  return {
      {"planners", "LIST", "comma-separated of " + JoinText(ExperimentPlannerNames()),
       [o](const std::string& v) { o->planners = Split(v); },
       [o]() { return JoinText(o->planners); }},
      {"pairs", "N", "stereo pairs per active planner", Integer(&o->pairs), Show(&o->pairs)},
      {"agents", "N", "cameras (2 in the paper)", Integer(&o->agents), Show(&o->agents)},
      {"batch-pairs", "N", "pairs of the batch baseline", Integer(&o->batch_pairs), Show(&o->batch_pairs)},
      {"dataset-poses", "N", "poses of the dense dataset (evenly spaced along its route)", Integer(&o->dataset.poses), Show(&o->dataset.poses)},
      {"dataset-sweeps", "N", "passes of the dataset route over the whole scene", Integer(&o->dataset.sweeps), Show(&o->dataset.sweeps)},
      {"dataset-scaling", "on|off", "grow the dataset until random poses snap within 0.12 m / 20 deg (median)",
       SetOnOff(&o->dataset_scaling), ShowOnOff(&o->dataset_scaling)},
      {"bounds", "X0,Y0,Z0,X1,Y1,Z1", "the region to reconstruct and explore, metres in the scene's frame after --up (default: the mesh's box)",
       [o](const std::string& v) { o->mission.region = ParseBounds(v); },
       [o]() {
         if (!o->mission.region) return std::string("mesh");
         const AlignedBox& b = *o->mission.region;
         return ShowNumbers({b.min.x(), b.min.y(), b.min.z(), b.max.x(), b.max.y(), b.max.z()}, 6);
       }},
      {"start", "X,Y,Z,YAW[;...]", "each agent's start pose, metres and degrees (default: the dataset pose nearest the centre)",
       [o](const std::string& v) { o->start = ParseStartPoses(v); },
       [o]() {
         if (o->start.empty()) return std::string("auto");
         std::vector<double> v;
         for (const Pose& p : o->start) {
           v.insert(v.end(), {p.position.x(), p.position.y(), p.position.z(), p.Yaw() * 180 / M_PI});
         }
         return ShowNumbers(v, 4);
       }},
      {"snap-rotation-weight", "W", "metres per radian of the snap metric", Number(&o->snap_rotation_weight), Show(&o->snap_rotation_weight)},
      {"visibility-cell", "M", "cell size of the visible surface (metres)", Number(&o->visibility_cell), Show(&o->visibility_cell)},
      {"poses", "dataset|free", "snap planned poses to the dataset, or not",
       [o](const std::string& v) {
         if (v != "dataset" && v != "free") throw std::invalid_argument("must be dataset or free");
         o->snap_to_dataset = v == "dataset";
       },
       [o]() { return std::string(o->snap_to_dataset ? "dataset" : "free"); }},
  };
}

// The mission: the SMC goal, the costs, the planners, the sensor, the outputs' sampling.
std::vector<Option> MissionOptionsOf(ExperimentOptions* o) {
  return {
      {"particles", "N", "SMC particles per agent", Integer(&o->mission.particles), Show(&o->mission.particles)},
      {"voxel-size", "M", "the map's voxel edge, metres", Number(&o->mission.resolution), Show(&o->mission.resolution)},
      {"gamma", "G[,G...]", "NBV cost of unobserved rays; a list runs the figure-7 sweep",
       [o](const std::string& v) {
         o->gammas.clear();
         for (const std::string& g : Split(v)) o->gammas.push_back(ParseNumber("gamma", g));
       },
       [o]() { return Join(o->gammas); }},
      {"lambda-unit", "U", "unit of lambda in eq. 2, m^2 (1: covariances in m^2, the paper's literal reading; 0: the squared voxel size)",
       Number(&o->mission.lambda_unit), Show(&o->mission.lambda_unit)},
      {"min-covisible", "S", "least share of a collaborative mover's view its partner must be predicted to see (0: no check)",
       Number(&o->mission.min_covisible_share), Show(&o->mission.min_covisible_share)},
      {"look-through", "M", "depth (m) before which the NBV cost's rays look through unobserved space (0: the first non-empty voxel)",
       Number(&o->mission.look_through), Show(&o->mission.look_through)},
      {"never-sit", "on|off", "exclude a goal the agent has reached or sat at for more than 3 iterations, and estimate it again",
       SetOnOff(&o->mission.never_sit), ShowOnOff(&o->mission.never_sit)},
      {"nearest-tie", "on|off", "of SMC goals of equal cost, the one nearest the agent (off: the first in the particle set)",
       SetOnOff(&o->mission.nearest_tie), ShowOnOff(&o->mission.nearest_tie)},
      {"alpha", "A", "stereo baseline ratio of eq. 5", Number(&o->mission.alpha), Show(&o->mission.alpha)},
      {"weight-baseline", "W", "sigma_1 of eq. 9", Number(&o->mission.weight_baseline), Show(&o->mission.weight_baseline)},
      {"weight-vergence", "W", "sigma_2 of eq. 9", Number(&o->mission.weight_vergence), Show(&o->mission.weight_vergence)},
      {"weight-intersection", "W", "sigma_3 of eq. 9", Number(&o->mission.weight_intersection), Show(&o->mission.weight_intersection)},
      {"inlier-threshold", "D", "d_i of the metrics, metres", Number(&o->inlier_threshold), Show(&o->inlier_threshold)},
      {"goal-space", "yaw|se2|se3", "state space of the SMC particles", Space(&o->mission.goal_space), ShowSpace(&o->mission.goal_space)},
      {"plan-space", "yaw|se2|se3", "state space of the planners", Space(&o->mission.plan_space), ShowSpace(&o->mission.plan_space)},
      {"camera-height", "H", "SE(2): fixed camera height, metres", Number(&o->mission.camera_height), Show(&o->mission.camera_height)},
      {"step", "S", "planner step Delta_q, metres", Number(&o->mission.step), Show(&o->mission.step)},
      {"gain", "NAME", "the SMC goal's view cost: " + ViewGainNames(),
       [o](const std::string& v) {
         const std::optional<ViewGain> gain = ParseViewGain(v);
         if (!gain) throw std::invalid_argument("--gain must be one of " + ViewGainNames() + ", got " + v);
         o->mission.gain = *gain;
       },
       [o]() { return std::string(ToString(o->mission.gain)); }},
      {"robot-radius", "R", "radius of each agent's body (navigability, cleared space), metres", Number(&o->mission.robot_radius),
       Show(&o->mission.robot_radius)},
      {"max-angle-step", "R", "largest rotation of one executed move, radians", Number(&o->mission.max_angle_step), Show(&o->mission.max_angle_step)},
      {"plan-iterations", "N", "work budget of each planning call (the same seed gives the same run)", Integer(&o->mission.plan_iterations), Show(&o->mission.plan_iterations)},
      {"baseline-rounds", "N", "RRT* and PRM: rounds of --plan-iterations while no path reaches the goal", Integer(&o->mission.baseline_budget_rounds),
       Show(&o->mission.baseline_budget_rounds)},
      {"plan-seconds", "T", "safety cap on each planning call (a capped call is machine-dependent)", Number(&o->mission.plan_seconds), Show(&o->mission.plan_seconds)},
      {"sensor", "images|synthetic", "render and match, or the synthetic sensor",
       [o](const std::string& v) {
         if (v != "images" && v != "synthetic") throw std::invalid_argument("must be images or synthetic");
         o->synthetic_sensor = v == "synthetic";
       },
       [o]() { return std::string(o->synthetic_sensor ? "synthetic" : "images"); }},
      {"map-depths", "on|off", "the stereo disparity range from the map's depth in view, where it is known",
       SetOnOff(&o->map_depths), ShowOnOff(&o->map_depths)},
      {"feature-families", "N", "sweeping directions the plane sweep may take from the pair's sparse features (0: none)",
       Integer(&o->feature_families), Show(&o->feature_families)},
      {"metrics-every", "N", "pairs between metric rows", Integer(&o->metrics_every), Show(&o->metrics_every)},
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
  };
}

// The scene and this process: threads, seed, output folder, world cache.
std::vector<Option> SceneAndProcessOptions(ExperimentOptions* o, SceneChoice* scene, int* threads) {
  return {
      {"scene", "NAME|MESH", "built-in scene (room, gallery, house, house:SEED) or an OBJ/PLY/OFF file (metres)",
       [scene](const std::string& v) { scene->name = v; }, [scene]() { return scene->name; }},
      {"scale", "S", "scale of a --scene mesh", Number(&scene->mesh.scale), Show(&scene->mesh.scale)},
      {"up", "y|z", "up axis of a --scene mesh",
       [scene](const std::string& v) { scene->mesh.up = v.size() == 1 ? v[0] : '?'; },
       [scene]() { return std::string(1, scene->mesh.up); }},
      {"threads", "N", "worker threads of this process (0: all; the same seed gives the same numbers with any)",
       [threads](const std::string& v) {
         *threads = ParseInt("threads", v);
         if (*threads < 0 || *threads > 1024) throw std::invalid_argument("must be in [0, 1024]");
       },
       Show(threads)},
      {"seed", "S", "random seed", [o](const std::string& v) { o->mission.seed = std::uint64_t(ParseInt("seed", v)); }, Show(&o->mission.seed)},
      {"out", "DIR", "output directory", [o](const std::string& v) { o->out = v; }, [o]() { return o->out.string(); }},
      {"cache", "DIR|off", "the world cache: dataset and ground truth kept per scene and options, reused by later runs",
       [o](const std::string& v) {
         if (v.empty()) throw std::invalid_argument("must be a folder or off");
         o->world_cache = v == "off" ? std::filesystem::path() : std::filesystem::path(v);
       },
       [o]() { return o->world_cache.empty() ? std::string("off") : o->world_cache.string(); }},

  };
}

}  // namespace

std::vector<Option> MakeOptions(ExperimentOptions* o, SceneChoice* scene, int* threads) {
  std::vector<Option> table = RunAndWorldOptions(o);
  for (const std::vector<Option>& group : {MissionOptionsOf(o), SceneAndProcessOptions(o, scene, threads)})
    table.insert(table.end(), group.begin(), group.end());
  return table;
}

void ApplyQuick(ExperimentOptions* o) {
  o->pairs = 8;
  o->batch_pairs = 8;
  o->mission.particles = 200;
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

}  // namespace scenic::cli
