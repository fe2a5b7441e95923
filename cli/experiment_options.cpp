#include "cli/experiment_options.h"

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "cli/args.h"
#include "mission/mission_option_table.h"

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
      {"pairs", "N", "stereo pairs per active planner", SetInteger(&o->pairs, ExperimentRanges::kPairs), Show(&o->pairs)},
      {"agents", "N", "cameras (2 in the paper)", SetInteger(&o->agents, ExperimentRanges::kAgents), Show(&o->agents)},
      {"batch-pairs", "N", "pairs of the batch baseline", SetInteger(&o->batch_pairs, ExperimentRanges::kBatchPairs), Show(&o->batch_pairs)},
      {"dataset-poses", "N", "poses of the dense dataset (evenly spaced along its route)", SetInteger(&o->dataset.poses, ExperimentRanges::kDatasetPoses), Show(&o->dataset.poses)},
      {"dataset-sweeps", "N", "passes of the dataset route over the whole scene", SetInteger(&o->dataset.sweeps), Show(&o->dataset.sweeps)},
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
      {"snap-rotation-weight", "W", "metres per radian of the snap metric", SetNumber(&o->snap_rotation_weight, ExperimentRanges::kSnapRotationWeight), Show(&o->snap_rotation_weight)},
      {"visibility-cell", "M", "cell size of the visible surface (metres)", SetNumber(&o->visibility_cell, ExperimentRanges::kVisibilityCell), Show(&o->visibility_cell)},
      {"poses", "dataset|free", "snap planned poses to the dataset, or not",
       [o](const std::string& v) {
         if (v != "dataset" && v != "free") throw std::invalid_argument("must be dataset or free");
         o->snap_to_dataset = v == "dataset";
       },
       [o]() { return std::string(o->snap_to_dataset ? "dataset" : "free"); }},
  };
}

// The command line's name of a mission option: its declared name with dashes.
std::string CommandLineName(const std::string& name) {
  std::string dashed = name;
  for (char& c : dashed)
    if (c == '_') c = '-';
  return dashed;
}

// A mission option's setter and current value in text, by the kind of its member.
struct MissionText {
  MissionOptions* o;
  std::optional<OptionRange> range;  // the declared one: refused when parsed, as every command's are
  std::function<void(const std::string&)> Setter(double MissionOptions::*m) const { return SetNumber(&(o->*m), range); }
  std::function<void(const std::string&)> Setter(int MissionOptions::*m) const { return SetInteger(&(o->*m), range); }
  std::function<void(const std::string&)> Setter(std::uint64_t MissionOptions::*m) const { return SetCount(&(o->*m), range); }
  std::function<void(const std::string&)> Setter(bool MissionOptions::*m) const { return SetOnOff(&(o->*m)); }
  std::function<void(const std::string&)> Setter(StateSpace MissionOptions::*m) const { return Space(&(o->*m)); }
  std::function<void(const std::string&)> Setter(ViewGain MissionOptions::*m) const {
    return [o = o, m](const std::string& v) {
      const std::optional<ViewGain> gain = ParseViewGain(v);
      if (!gain) throw std::invalid_argument("must be one of " + ViewGainNames() + ", got " + v);
      o->*m = *gain;
    };
  }
  template <typename T>
  std::function<std::string()> Shower(T MissionOptions::*m) const { return Show(&(o->*m)); }
  std::function<std::string()> Shower(bool MissionOptions::*m) const { return ShowOnOff(&(o->*m)); }
  std::function<std::string()> Shower(StateSpace MissionOptions::*m) const { return ShowSpace(&(o->*m)); }
  std::function<std::string()> Shower(ViewGain MissionOptions::*m) const {
    return [o = o, m]() { return std::string(ToString(o->*m)); };
  }
};

// The help line of a mission option: its help, then the values it takes and what a special value
// means ("in [0, 1], 0: no check").
std::string MissionHelp(const MissionOptionField& field) {
  std::string help = field.help;
  // The rule without its "must be "; "finite" alone says nothing a number does not.
  std::string rule = field.range ? field.range->Rule().substr(std::string("must be ").size()) : "";
  if (rule == "finite") rule.clear();
  if (!rule.empty()) help += "; " + rule;
  if (!field.note.empty()) help += (rule.empty() ? "; " : ", ") + field.note;
  return help;
}

// The mission, every option as mission/mission_option_table.h declares it, but gamma: the
// experiment takes a list of them (one run each, the figure-7 sweep).
std::vector<Option> MissionOptionsOf(ExperimentOptions* o) {
  std::vector<Option> table;
  for (const MissionOptionField& field : MissionOptionFields()) {
    const std::string name = CommandLineName(field.name);
    if (field.name == "gamma") {
      table.push_back({"gamma", "G[,G...]", MissionHelp(field) + "; a list runs the figure-7 sweep",
                       [o, range = field.range](const std::string& v) {
                         o->gammas.clear();
                         for (const std::string& g : Split(v)) {
                           double gamma = 0;
                           SetNumber(&gamma, range)(g);
                           o->gammas.push_back(gamma);
                         }
                       },
                       [o]() { return Join(o->gammas); }});
      continue;
    }
    const MissionText text{&o->mission, field.range};
    table.push_back({name, field.argument, MissionHelp(field),
                     std::visit([&text](auto m) { return text.Setter(m); }, field.member),
                     std::visit([&text](auto m) { return text.Shower(m); }, field.member)});
  }
  return table;
}

// The experiment's own: the metrics, the sensor, the outputs' sampling.
std::vector<Option> ExperimentOwnOptions(ExperimentOptions* o) {
  return {
      {"inlier-threshold", "D", "d_i of the metrics, metres", SetNumber(&o->inlier_threshold, ExperimentRanges::kInlierThreshold), Show(&o->inlier_threshold)},
      {"sensor", "images|synthetic", "render and match, or the synthetic sensor",
       [o](const std::string& v) {
         if (v != "images" && v != "synthetic") throw std::invalid_argument("must be images or synthetic");
         o->synthetic_sensor = v == "synthetic";
       },
       [o]() { return std::string(o->synthetic_sensor ? "synthetic" : "images"); }},
      {"map-depths", "on|off", "the stereo disparity range from the map's depth in view, where it is known",
       SetOnOff(&o->map_depths), ShowOnOff(&o->map_depths)},
      {"feature-families", "N", "sweeping directions the plane sweep may take from the pair's sparse features (0: none)",
       SetInteger(&o->feature_families, ExperimentRanges::kFeatureFamilies), Show(&o->feature_families)},
      {"sweep-families", "all|found|fronto-parallel",
       "the plane sweep's families where the fronto-parallel one leaves the point budget unmet: the world's horizontal planes, "
       "then the pair's feature planes and its matches' dominant normals (all); those found in the pair (found); none",
       [o](const std::string& v) { o->sweep_families = ParseSweepFamilies(v); },
       [o]() { return SweepFamiliesName(o->sweep_families); }},
      {"metrics-every", "N", "pairs between metric rows", SetInteger(&o->metrics_every, ExperimentRanges::kMetricsEvery), Show(&o->metrics_every)},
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
      {"scene", "NAME|MESH", "built-in scene (" + BuiltInSceneList() + ") or an OBJ/PLY/OFF file (metres)",
       [scene](const std::string& v) { scene->name = v; }, [scene]() { return scene->name; }},
      {"scale", "S", "scale of a --scene mesh", SetNumber(&scene->mesh.scale), Show(&scene->mesh.scale)},
      {"up", "y|z", "up axis of a --scene mesh",
       [scene](const std::string& v) { scene->mesh.up = v.size() == 1 ? v[0] : '?'; },
       [scene]() { return std::string(1, scene->mesh.up); }},
      {"threads", "N", "worker threads of this process (0: all; the same seed gives the same numbers with any)",
       [threads](const std::string& v) {
         *threads = ParseInt("threads", v);
         if (*threads < 0 || *threads > 1024) throw std::invalid_argument("must be in [0, 1024]");
       },
       Show(threads)},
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
  for (const std::vector<Option>& group : {MissionOptionsOf(o), ExperimentOwnOptions(o), SceneAndProcessOptions(o, scene, threads)})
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

void SetExperimentOption(std::vector<Option>& table, const std::string& name, const std::string& value) {
  // Renamed when every mission option took its declared name (mission/mission_option_table.h):
  // refused with the new name rather than read as unknown.
  static const std::pair<const char*, const char*> renamed[] = {
      {"voxel-size", "resolution"}, {"min-covisible", "min-covisible-share"}, {"baseline-rounds", "baseline-budget-rounds"}};
  for (const auto& [old_name, new_name] : renamed)
    if (name == old_name) throw std::invalid_argument("--" + name + " is now --" + new_name);
  Set(table, "experiment", name, value);
}

}  // namespace scenic::cli
