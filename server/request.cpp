#include "server/request.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "io/json_io.h"
#include "mission/mission_option_table.h"

namespace scenic::server {
namespace {

StateSpace ParseSpace(const std::string& field, const std::string& name) {
  try {
    return StateSpaceFromString(name);
  } catch (const std::invalid_argument&) {
    Invalid(field + " must be yaw, se2 or se3");
  }
}

GrayImage FromMat(const cv::Mat& image) {
  GrayImage gray{image.cols, image.rows, {}};
  gray.pixels.resize(std::size_t(image.cols) * std::size_t(image.rows));
  for (int v = 0; v < image.rows; ++v)
    std::copy(image.ptr(v), image.ptr(v) + image.cols, gray.pixels.begin() + std::ptrdiff_t(v) * image.cols);
  return gray;
}


// A configure field, read as its member's kind takes it (mission/mission_option_table.h) by the
// request's own readers (NumberOr, IntOr, BoolOr, StringOr); the ranges are MissionOptions::Check's,
// after every field is read.
struct MissionJson {
  const nlohmann::json& request;
  const char* name;
  MissionOptions* o;
  void operator()(double MissionOptions::*m) const { o->*m = NumberOr(request, name, o->*m); }
  void operator()(int MissionOptions::*m) const { o->*m = IntOr(request, name, o->*m); }
  void operator()(std::uint64_t MissionOptions::*m) const {
    const int v = IntOr(request, name, 0);
    if (v < 0) Invalid(std::string("field \"") + name + "\" must be >= 0");
    o->*m = std::uint64_t(v);
  }
  void operator()(bool MissionOptions::*m) const { o->*m = BoolOr(request, name, o->*m); }
  void operator()(StateSpace MissionOptions::*m) const { o->*m = ParseSpace(name, StringOr(request, name, "")); }
  void operator()(ViewGain MissionOptions::*m) const {
    const std::string text = StringOr(request, name, "");
    const std::optional<ViewGain> gain = ParseViewGain(text);
    if (!gain) Invalid(std::string(name) + " must be one of " + ViewGainNames() + ", got \"" + text + "\"");
    o->*m = *gain;
  }
};

nlohmann::json MissionOptionJson(const MissionOptionField& field, const MissionOptions& o) {
  struct Visitor {
    const MissionOptions& o;
    nlohmann::json operator()(double MissionOptions::*m) const { return o.*m; }
    nlohmann::json operator()(int MissionOptions::*m) const { return o.*m; }
    nlohmann::json operator()(std::uint64_t MissionOptions::*m) const { return o.*m; }
    nlohmann::json operator()(bool MissionOptions::*m) const { return o.*m; }
    nlohmann::json operator()(StateSpace MissionOptions::*m) const { return ToString(o.*m); }
    nlohmann::json operator()(ViewGain MissionOptions::*m) const { return ToString(o.*m); }
  };
  return std::visit(Visitor{o}, field.member);
}

}  // namespace

void Invalid(const std::string& message) { throw RequestError("invalid_field", message); }

void CheckFinite(const nlohmann::json& j, const std::string& where) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) Invalid(where + ": numbers must be finite");
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) CheckFinite(j[i], where);
  if (j.is_object())
    for (const auto& [k, v] : j.items()) CheckFinite(v, where + "." + k);
}

const nlohmann::json* Field(const nlohmann::json& r, const char* name) {
  const auto it = r.find(name);
  return it == r.end() ? nullptr : &*it;
}

const nlohmann::json& Required(const nlohmann::json& r, const char* name) {
  const nlohmann::json* f = Field(r, name);
  if (!f) throw RequestError("missing_field", std::string("missing field \"") + name + "\"");
  return *f;
}

double NumberOr(const nlohmann::json& r, const char* name, double fallback) {
  const nlohmann::json* f = Field(r, name);
  if (!f) return fallback;
  if (!f->is_number()) Invalid(std::string("field \"") + name + "\" must be a number");
  return f->get<double>();
}

int IntOr(const nlohmann::json& r, const char* name, int fallback) {
  const nlohmann::json* f = Field(r, name);
  if (!f) return fallback;
  if (!f->is_number_integer() && !(f->is_number_unsigned()))
    Invalid(std::string("field \"") + name + "\" must be an integer");
  const long long v = f->get<long long>();
  if (v < -1'000'000'000 || v > 1'000'000'000) Invalid(std::string("field \"") + name + "\" is out of range");
  return int(v);
}

std::string StringOr(const nlohmann::json& r, const char* name, const std::string& fallback) {
  const nlohmann::json* f = Field(r, name);
  if (!f) return fallback;
  if (!f->is_string()) Invalid(std::string("field \"") + name + "\" must be a string");
  return f->get<std::string>();
}

bool BoolOr(const nlohmann::json& r, const char* name, bool fallback) {
  const nlohmann::json* f = Field(r, name);
  if (!f) return fallback;
  if (!f->is_boolean()) Invalid(std::string("field \"") + name + "\" must be true or false");
  return f->get<bool>();
}

Pose ParsePose(const nlohmann::json& j, const std::string& where) {
  try {
    return PoseFromJson(j, where);
  } catch (const std::invalid_argument& e) {
    throw RequestError("invalid_pose", e.what());
  }
}

std::vector<Pose> ParsePoses(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array()) Invalid(where + " must be an array of poses");
  std::vector<Pose> poses;
  poses.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) poses.push_back(ParsePose(j[i], where + "[" + std::to_string(i) + "]"));
  return poses;
}

Eigen::Vector3d ParseVector(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) Invalid(where + " must be [x, y, z]");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!j[std::size_t(k)].is_number()) Invalid(where + " must hold numbers");
    v[k] = j[std::size_t(k)].get<double>();
  }
  return v;
}

std::vector<Eigen::Vector3d> ParseVectors(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array()) Invalid(where + " must be an array");
  std::vector<Eigen::Vector3d> vectors;
  vectors.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) vectors.push_back(ParseVector(j[i], where + "[" + std::to_string(i) + "]"));
  return vectors;
}

std::vector<Eigen::Matrix3d> ParseCovariances(const nlohmann::json& covs) {
  if (!covs.is_array()) Invalid("covariances must be an array");
  std::vector<Eigen::Matrix3d> covariances;
  for (std::size_t i = 0; i < covs.size(); ++i) {
    const nlohmann::json& c = covs[i];
    if (!c.is_array() || c.size() != 6) Invalid("covariances[" + std::to_string(i) + "] must be [xx, xy, xz, yy, yz, zz]");
    double v[6];
    for (std::size_t k = 0; k < 6; ++k) {
      if (!c[k].is_number()) Invalid("covariances[" + std::to_string(i) + "] must hold numbers");
      v[k] = c[k].get<double>();
    }
    Eigen::Matrix3d m;
    m << v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5];
    covariances.push_back(m);
  }
  return covariances;
}

PlannerKind ParsePlanner(const std::string& name) {
  const std::optional<PlannerKind> kind = ParsePlannerKind(name);
  if (!kind) Invalid("planner must be one of " + PlannerKindNames() + ", got \"" + name + "\"");
  return *kind;
}

TreeMode ParseTreeMode(const std::string& name) {
  if (name != "sfm" && name != "collaborative") Invalid("mode must be sfm or collaborative");
  return name == "sfm" ? TreeMode::kSfm : TreeMode::kCollaborative;
}

SessionRequest ParseConfigure(const nlohmann::json& r) {
  SessionRequest s;
  MissionOptions& o = s.options;
  s.name = StringOr(r, "session", s.name);
  if (s.name.empty() || s.name.size() > 64) Invalid("session must be a name of 1 to 64 characters");
  if (const nlohmann::json* camera = Field(r, "camera")) {
    try {
      o.camera = CameraFromJson(*camera, "camera");
    } catch (const std::invalid_argument& e) {
      Invalid(e.what());
    }
  }
  s.agents = ParsePoses(Required(r, "agents"), "agents");  // their number: Mission's check
  // One space for goals and paths unless one of them is given: a controller names the space its
  // robot moves in once (the mission's own default for goals, MissionOptions::goal_space).
  o.goal_space = o.plan_space = ParseSpace("state_space", StringOr(r, "state_space", ToString(o.goal_space)));
  // Renamed when every option took the name mission/mission_option_table.h declares: refused with
  // the new name, not ignored, so a client still sending one does not silently get the default.
  if (Field(r, "se2_height")) Invalid("se2_height is now camera_height (as the experiment's --camera-height)");
  if (Field(r, "weights")) Invalid("weights is now weight_baseline, weight_vergence and weight_intersection");
  for (const MissionOptionField& field : MissionOptionFields())
    if (Field(r, field.name.c_str())) std::visit(MissionJson{r, field.name.c_str(), &o}, field.member);
  try {
    o.Check();
  } catch (const std::invalid_argument& e) {
    Invalid(std::string("configure: ") + e.what());
  }
  return s;
}

nlohmann::json ConfigureJson(const SessionRequest& s) {
  nlohmann::json reply = {{"session", s.name}, {"agents", s.agents.size()},
                          {"state_space", ToString(s.options.goal_space)}};
  for (const MissionOptionField& field : MissionOptionFields()) reply[field.name] = MissionOptionJson(field, s.options);
  return reply;
}

GrayImage DecodeImage(const std::vector<unsigned char>& bytes, const std::string& where) {
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw RequestError("invalid_image", where + ": not a decodable image");
  return FromMat(image);
}

GrayImage ReadImage(const std::filesystem::path& path, const std::string& where) {
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw RequestError("invalid_image", where + ": cannot read image " + path.string());
  return FromMat(image);
}

std::vector<unsigned char> Base64Decode(const std::string& text, const std::string& where) {
  static const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<unsigned char> out;
  out.reserve(text.size() * 3 / 4);
  std::uint32_t buffer = 0;
  int bits = 0;
  std::size_t padding = 0;
  for (char c : text) {
    if (c == '=') {
      ++padding;
      continue;
    }
    if (c == '\n' || c == '\r') continue;
    const std::size_t v = alphabet.find(c);
    if (v == std::string::npos || padding > 0) throw RequestError("invalid_image", where + ": not base64");
    buffer = (buffer << 6) | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<unsigned char>((buffer >> bits) & 0xff));
    }
  }
  if (padding > 2) throw RequestError("invalid_image", where + ": not base64");
  return out;
}

nlohmann::json PathJson(const PlanResult& r) {
  nlohmann::json poses = nlohmann::json::array();
  for (const Pose& p : r.path) poses.push_back(PoseToJson(p));
  return {{"status", ToString(r.status)}, {"path", poses}, {"cost", r.cost}, {"length", r.length},
          {"iterations", r.iterations}, {"seconds", r.seconds}};
}

nlohmann::json ReportJson(const ObservationResult& o) {
  const IntegrationReport& r = o.report;
  nlohmann::json j = {{"points_in", r.points_in}, {"points_accepted", r.points_accepted},
                      {"points_fused", r.points_fused}, {"points_added", r.points_added},
                      {"voxels_changed", r.state_changes.size()}, {"map_version", o.map_version}};
  if (o.reconstruction) {
    j["reconstruction"] = {{"kept", o.reconstruction->kept}, {"matched", o.reconstruction->matched},
                           {"pixels_sampled", o.reconstruction->pixels_sampled},
                           {"degenerate_reason", o.reconstruction->degenerate_reason},
                           {"matcher", o.reconstruction->matcher}, {"matcher_reason", o.reconstruction->matcher_reason}};
  }
  return j;
}

nlohmann::json GoalJson(const GoalResult& g) {
  return {{"pose", PoseToJson(g.goal.pose)}, {"cost", g.goal.cost}, {"iterated", g.iterated},
          {"particles", {{"count", g.particles}, {"best_weight", g.best_weight}, {"mean_weight", g.mean_weight},
                         {"mean_position", {g.particle_mean.x(), g.particle_mean.y(), g.particle_mean.z()}},
                         {"spread", g.report.spread}, {"fraction_near_goal", g.report.fraction_near_goal}}}};
}

nlohmann::json DecisionJson(const CollaborationDecision& d) {
  nlohmann::json next = nlohmann::json::array(), paths = nlohmann::json::array(), sfm = nlohmann::json::array(),
                 collaborative = nlohmann::json::array();
  for (const Pose& p : d.next_poses) next.push_back(PoseToJson(p));
  for (const PlanResult& p : d.paths) paths.push_back(PathJson(p));
  for (const PlanResult& p : d.sfm_paths) sfm.push_back(p.cost);
  for (const auto& row : d.collaborative_paths) {
    nlohmann::json costs = nlohmann::json::array();
    for (const PlanResult& p : row) costs.push_back(p.path.empty() ? nlohmann::json(nullptr) : nlohmann::json(p.cost));
    collaborative.push_back(costs);
  }
  return {{"mode", d.mode == CollaborationDecision::Mode::kCollaborativeStereo ? "collaborative" : "sfm"},
          {"mover", d.mover}, {"partner", d.partner}, {"next_poses", next}, {"paths", paths},
          {"costs", {{"sfm", sfm}, {"collaborative", collaborative}}}};
}

nlohmann::json StatsJson(const MapStats& s) {
  return {{"occupied", s.occupied}, {"empty", s.empty}, {"frontier", s.frontier}, {"points", s.points},
          {"resolution", s.resolution}, {"version", s.version}, {"agents", s.agents}};
}

namespace {

double Millimetres(double metres) { return std::round(metres * 1000.0) / 1000.0; }

nlohmann::json Flat(const std::vector<Eigen::Vector3d>& positions) {
  nlohmann::json flat = nlohmann::json::array();
  flat.get_ref<nlohmann::json::array_t&>().reserve(3 * positions.size());
  for (const Eigen::Vector3d& p : positions)
    for (int i = 0; i < 3; ++i) flat.push_back(Millimetres(p[i]));
  return flat;
}

}  // namespace

nlohmann::json SnapshotJson(const Snapshot& s) {
  nlohmann::json agents = nlohmann::json::array(), goals = nlohmann::json::array(), particles = nlohmann::json::array(),
                 paths = nlohmann::json::array();
  for (const Pose& p : s.agents) agents.push_back(PoseToJson(p));
  for (const auto& g : s.goals)
    goals.push_back(g ? nlohmann::json{{"pose", PoseToJson(g->pose)}, {"cost", g->cost}} : nlohmann::json(nullptr));
  for (const auto& set : s.particles) {
    // [x, y, z, weight] per particle, the weights relative to the set's best.
    double best = 0;
    for (const Particle& p : set) best = std::max(best, p.weight);
    nlohmann::json flat = nlohmann::json::array();
    for (const Particle& p : set) {
      for (int i = 0; i < 3; ++i) flat.push_back(Millimetres(p.pose.position[i]));
      flat.push_back(best > 0 ? std::round(p.weight / best * 1000.0) / 1000.0 : 0.0);
    }
    particles.push_back(flat);
  }
  for (const auto& path : s.paths) {
    nlohmann::json poses = nlohmann::json::array();
    for (const Pose& p : path) poses.push_back(PoseToJson(p));
    paths.push_back(poses);
  }
  return {{"version", s.version},
          {"resolution", s.resolution},
          {"cell", s.cell},
          {"level", s.level},
          {"occupied", Flat(s.occupied)},
          {"frontier", Flat(s.frontier)},
          {"points", Flat(s.points)},
          {"totals", {{"occupied", s.occupied_total}, {"frontier", s.frontier_total}, {"points", s.points_total}}},
          {"point_stride", s.point_stride},
          {"agents", agents},
          {"goals", goals},
          {"particles", particles},
          {"paths", paths}};
}

}  // namespace scenic::server
