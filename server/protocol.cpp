#include "server/protocol.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "scenic/version.h"
#include "server/json_io.h"

namespace scenic::server {
namespace {


// A request error with its code (the reply's error.code).
struct RequestError : std::runtime_error {
  std::string code;
  RequestError(std::string c, const std::string& message) : std::runtime_error(message), code(std::move(c)) {}
};

[[noreturn]] void Invalid(const std::string& message) { throw RequestError("invalid_field", message); }

// Rejects NaN/inf anywhere in the request (nlohmann parses 1e999 as inf).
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

Eigen::Vector3d ParseVector(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) Invalid(where + " must be [x, y, z]");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!j[std::size_t(k)].is_number()) Invalid(where + " must hold numbers");
    v[k] = j[std::size_t(k)].get<double>();
  }
  return v;
}

nlohmann::json PoseJson(const Pose& p) {
  const Eigen::Quaterniond& q = p.rotation;
  return {{"position", {p.position.x(), p.position.y(), p.position.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

nlohmann::json PathJson(const PlanResult& r) {
  nlohmann::json poses = nlohmann::json::array();
  for (const Pose& p : r.path) poses.push_back(PoseJson(p));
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
                           {"degenerate_reason", o.reconstruction->degenerate_reason}};
  }
  return j;
}

StateSpace ParseSpace(const std::string& name) {
  try {
    return StateSpaceFromString(name);
  } catch (const std::invalid_argument&) {
    Invalid("state_space must be yaw, se2 or se3");
  }
}

// An image: {"png_base64": "..."} or {"path": "<inside data root>"}.
GrayImage DecodeImage(const std::vector<unsigned char>& bytes, const std::string& where) {
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw RequestError("invalid_image", where + ": not a decodable image");
  GrayImage gray{image.cols, image.rows, {}};
  gray.pixels.resize(std::size_t(image.cols) * std::size_t(image.rows));
  for (int v = 0; v < image.rows; ++v)
    std::copy(image.ptr(v), image.ptr(v) + image.cols, gray.pixels.begin() + std::ptrdiff_t(v) * image.cols);
  return gray;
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

}  // namespace

void ServerOptions::Check() const {
  if (port < 0 || port > 65535) throw std::invalid_argument("--port must be in [0, 65535]");
  if (max_line_bytes < 1024) throw std::invalid_argument("--max-line-bytes must be at least 1024");
  if (!(idle_timeout > 0)) throw std::invalid_argument("--idle-timeout must be positive");
  if (!(request_budget > 0) || !(max_request_budget >= request_budget))
    throw std::invalid_argument("--request-budget must be positive and at most --max-request-budget");
  if (max_connections < 1) throw std::invalid_argument("--max-connections must be >= 1");
  if (threads < 0) throw std::invalid_argument("--threads must be >= 0");
  if (compute_threads < 0) throw std::invalid_argument("--compute-threads must be >= 0");
  if (!data_root.empty() && !std::filesystem::is_directory(data_root))
    throw std::invalid_argument("--data-root " + data_root.string() + " is not a directory");
}

Protocol::Protocol(const ServerOptions& options) : options_(options) { options_.Check(); }

std::string Protocol::ErrorReply(const nlohmann::json& id, const std::string& code, const std::string& message) {
  return nlohmann::json{{"id", id}, {"ok", false}, {"error", {{"code", code}, {"message", message}}}}.dump(
      -1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::size_t Protocol::sessions() const {
  std::lock_guard lock(sessions_mutex_);
  return sessions_.size();
}

bool Protocol::SaveDefault(const std::filesystem::path& path) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(sessions_mutex_);
    const auto it = sessions_.find("default");
    if (it == sessions_.end()) return false;
    session = it->second;
  }
  session->Save(path);
  return true;
}

std::shared_ptr<Session> Protocol::SessionOf(const nlohmann::json& request) const {
  const std::string name = StringOr(request, "session", "default");
  std::lock_guard lock(sessions_mutex_);
  const auto it = sessions_.find(name);
  if (it == sessions_.end()) throw RequestError("not_configured", "session \"" + name + "\" does not exist: send configure first");
  return it->second;
}

std::filesystem::path Protocol::ResolveDataPath(const nlohmann::json& request, bool must_exist) const {
  if (options_.data_root.empty()) throw RequestError("forbidden_path", "the server has no --data-root: file operations are off");
  const std::string name = StringOr(request, "file", "");
  if (name.empty()) throw RequestError("missing_field", "missing field \"file\"");
  const std::filesystem::path relative(name);
  if (relative.is_absolute()) throw RequestError("forbidden_path", "file must be relative to the data root");
  for (const auto& part : relative)
    if (part == "..") throw RequestError("forbidden_path", "file must not contain ..");
  const std::filesystem::path root = std::filesystem::canonical(options_.data_root);
  const std::filesystem::path full = root / relative;
  // Symlinks: the resolved directory, and the resolved file when it exists, must stay inside.
  const std::string r = root.string();
  auto inside = [&r](const std::filesystem::path& p) {
    const std::string s = p.string();
    return s.compare(0, r.size(), r) == 0 && (s.size() == r.size() || s[r.size()] == '/');
  };
  std::error_code error;
  const std::filesystem::path directory = std::filesystem::canonical(full.parent_path(), error);
  if (!error && !inside(directory)) throw RequestError("forbidden_path", "file resolves outside the data root");
  if (error) throw RequestError("not_found", "no such directory for " + name);
  std::filesystem::path resolved = directory / full.filename();
  if (std::filesystem::exists(resolved)) {
    resolved = std::filesystem::canonical(resolved);
    if (!inside(resolved)) throw RequestError("forbidden_path", "file resolves outside the data root");
  } else if (must_exist) {
    throw RequestError("not_found", "no such file: " + name);
  }
  return resolved;
}

std::string Protocol::HandleLine(const std::string& line, ConnectionState* connection,
                                 std::chrono::steady_clock::time_point received) {
  nlohmann::json id = nullptr;
  try {
    nlohmann::json request;
    try {
      request = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      return ErrorReply(nullptr, "parse_error", std::string("malformed JSON: ") + e.what());
    }
    if (!request.is_object()) return ErrorReply(nullptr, "invalid_request", "a request must be a JSON object");
    if (const nlohmann::json* i = Field(request, "id")) id = *i;
    CheckFinite(request, "request");
    const nlohmann::json* op_field = Field(request, "op");
    if (!op_field) return ErrorReply(id, "missing_field", "missing field \"op\"");
    if (!op_field->is_string()) return ErrorReply(id, "invalid_field", "field \"op\" must be a string");
    const std::string op = op_field->get<std::string>();
    if (!options_.token.empty() && !connection->authenticated && op != "auth")
      return ErrorReply(id, "unauthorized", "authenticate first: {\"op\": \"auth\", \"token\": ...}");
    const double budget = NumberOr(request, "time_budget", options_.request_budget);
    if (!(budget > 0) || budget > options_.max_request_budget)
      return ErrorReply(id, "invalid_field", "time_budget must be in (0, " + std::to_string(options_.max_request_budget) + "] s");
    const auto deadline = received + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(budget));
    nlohmann::json result = Dispatch(op, request, connection, deadline);
    return nlohmann::json{{"id", id}, {"ok", true}, {"result", std::move(result)}}.dump(-1, ' ', false,
                                                                                      nlohmann::json::error_handler_t::replace);
  } catch (const RequestError& e) {
    return ErrorReply(id, e.code, e.what());
  } catch (const TimeoutError& e) {
    return ErrorReply(id, "timeout", e.what());
  } catch (const PreconditionError& e) {
    return ErrorReply(id, "precondition_failed", e.what());
  } catch (const std::invalid_argument& e) {
    return ErrorReply(id, "invalid_field", e.what());
  } catch (const nlohmann::json::exception& e) {
    return ErrorReply(id, "invalid_field", e.what());
  } catch (const std::bad_alloc&) {
    return ErrorReply(id, "resource_exhausted", "out of memory");
  } catch (const std::exception& e) {
    return ErrorReply(id, "internal_error", e.what());
  }
}

nlohmann::json Protocol::Dispatch(const std::string& op, const nlohmann::json& r, ConnectionState* connection,
                                  std::chrono::steady_clock::time_point deadline) {
  if (op == "auth") {
    if (options_.token.empty()) return {{"authenticated", true}};
    if (StringOr(r, "token", "") != options_.token) throw RequestError("unauthorized", "wrong token");
    connection->authenticated = true;
    return {{"authenticated", true}};
  }
  if (op == "health") {
    return {{"version", kVersion},
            {"uptime", std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()},
            {"sessions", sessions()}};
  }
  if (op == "configure") {
    SessionConfig c;
    c.resolution = NumberOr(r, "resolution", c.resolution);
    if (const nlohmann::json* camera = Field(r, "camera")) c.camera = CameraFromJson(*camera, "camera");
    const nlohmann::json& agents = Required(r, "agents");
    if (!agents.is_array()) Invalid("agents must be an array of poses");
    for (std::size_t i = 0; i < agents.size(); ++i) c.agents.push_back(ParsePose(agents[i], "agents[" + std::to_string(i) + "]"));
    c.alpha = NumberOr(r, "alpha", c.alpha);
    c.gamma = NumberOr(r, "gamma", c.gamma);
    if (const nlohmann::json* w = Field(r, "weights")) {
      if (!w->is_array() || w->size() != 3) Invalid("weights must be [baseline, vergence, intersection]");
      for (const auto& v : *w)
        if (!v.is_number()) Invalid("weights must be numbers");
      c.weight_baseline = (*w)[0].get<double>();
      c.weight_vergence = (*w)[1].get<double>();
      c.weight_intersection = (*w)[2].get<double>();
    }
    c.state_space = ParseSpace(StringOr(r, "state_space", "yaw"));
    c.se2_height = NumberOr(r, "se2_height", c.se2_height);
    c.particles = IntOr(r, "particles", c.particles);
    c.robot_radius = NumberOr(r, "robot_radius", c.robot_radius);
    c.step = NumberOr(r, "step", c.step);
    const int seed = IntOr(r, "seed", 1);
    if (seed < 0) Invalid("seed must be >= 0");
    c.seed = std::uint64_t(seed);
    auto session = std::make_shared<Session>(c);  // validates before anything is replaced
    const std::string name = StringOr(r, "session", "default");
    if (name.empty() || name.size() > 64) Invalid("session must be a name of 1 to 64 characters");
    {
      std::lock_guard lock(sessions_mutex_);
      if (sessions_.size() >= 64 && !sessions_.count(name)) throw RequestError("resource_exhausted", "at most 64 sessions");
      sessions_[name] = session;
    }
    return {{"session", name}, {"agents", c.agents.size()}, {"resolution", c.resolution},
            {"state_space", ToString(c.state_space)}, {"particles", c.particles}};
  }
  if (op == "observe_points") {
    const std::shared_ptr<Session> session = SessionOf(r);
    const nlohmann::json& pts = Required(r, "points");
    const nlohmann::json& covs = Required(r, "covariances");
    if (!pts.is_array() || !covs.is_array()) Invalid("points and covariances must be arrays");
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix3d> covariances;
    for (std::size_t i = 0; i < pts.size(); ++i) points.push_back(ParseVector(pts[i], "points[" + std::to_string(i) + "]"));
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
    std::vector<Eigen::Vector3d> origins;
    if (const nlohmann::json* o = Field(r, "origin")) origins.push_back(ParseVector(*o, "origin"));
    if (const nlohmann::json* os = Field(r, "origins")) {
      if (!os->is_array()) Invalid("origins must be an array");
      for (std::size_t i = 0; i < os->size(); ++i) origins.push_back(ParseVector((*os)[i], "origins[" + std::to_string(i) + "]"));
    }
    return ReportJson(session->ObservePoints(points, covariances, origins));
  }
  if (op == "observe_images") {
    const std::shared_ptr<Session> session = SessionOf(r);
    GrayImage images[2];
    Pose poses[2];
    const char* sides[2] = {"left", "right"};
    for (int s = 0; s < 2; ++s) {
      const nlohmann::json& view = Required(r, sides[s]);
      if (!view.is_object()) Invalid(std::string(sides[s]) + " must be an object");
      poses[s] = ParsePose(Required(view, "pose"), std::string(sides[s]) + ".pose");
      const nlohmann::json& image = Required(view, "image");
      if (!image.is_object()) Invalid(std::string(sides[s]) + ".image must be {\"png_base64\": ...} or {\"path\": ...}");
      if (const nlohmann::json* b64 = Field(image, "png_base64")) {
        if (!b64->is_string()) Invalid(std::string(sides[s]) + ".image.png_base64 must be a string");
        images[s] = DecodeImage(Base64Decode(b64->get<std::string>(), sides[s]), sides[s]);
      } else if (Field(image, "path")) {
        nlohmann::json file_request = {{"file", StringOr(image, "path", "")}};
        const std::filesystem::path path = ResolveDataPath(file_request, true);
        const cv::Mat m = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
        if (m.empty()) throw RequestError("invalid_image", std::string(sides[s]) + ": cannot read image " + path.string());
        std::vector<unsigned char> bytes;
        cv::imencode(".png", m, bytes);
        images[s] = DecodeImage(bytes, sides[s]);
      } else {
        Invalid(std::string(sides[s]) + ".image needs png_base64 or path");
      }
    }
    std::vector<int> agents;
    if (const nlohmann::json* a = Field(r, "agents")) {
      if (!a->is_array()) Invalid("agents must be an array of agent indices [left, right]");
      for (const auto& v : *a) {
        if (!v.is_number_integer()) Invalid("agents must hold integers");
        agents.push_back(v.get<int>());
      }
    }
    return ReportJson(session->ObserveImages(images[0], images[1], poses[0], poses[1], agents));
  }
  if (op == "goal") {
    const std::shared_ptr<Session> session = SessionOf(r);
    const int agent = IntOr(r, "agent", 0);
    if (const nlohmann::json* pose = Field(r, "pose")) session->SetAgentPose(agent, ParsePose(*pose, "pose"));
    const GoalResult g = session->Goal(agent, BoolOr(r, "refine", false), deadline);
    return {{"pose", PoseJson(g.goal.pose)}, {"cost", g.goal.cost}, {"iterated", g.iterated},
            {"particles", {{"count", g.particles}, {"best_weight", g.best_weight}, {"mean_weight", g.mean_weight},
                           {"mean_position", {g.particle_mean.x(), g.particle_mean.y(), g.particle_mean.z()}},
                           {"spread", g.report.spread}, {"fraction_near_goal", g.report.fraction_near_goal}}}};
  }
  if (op == "path") {
    const std::shared_ptr<Session> session = SessionOf(r);
    PathQuery q;
    q.agent = IntOr(r, "agent", 0);
    if (const nlohmann::json* p = Field(r, "start")) q.start = ParsePose(*p, "start");
    if (const nlohmann::json* p = Field(r, "goal")) q.goal = ParsePose(*p, "goal");
    q.planner = StringOr(r, "planner", "scenic");
    const std::string mode = StringOr(r, "mode", "sfm");
    if (mode != "sfm" && mode != "collaborative") Invalid("mode must be sfm or collaborative");
    q.mode = mode == "sfm" ? TreeMode::kSfm : TreeMode::kCollaborative;
    q.other_agent = IntOr(r, "other_agent", -1);
    nlohmann::json result = PathJson(session->Path(q, deadline));
    result["planner"] = q.planner;
    result["mode"] = mode;
    return result;
  }
  if (op == "plan_joint") {
    const std::shared_ptr<Session> session = SessionOf(r);
    if (const nlohmann::json* poses = Field(r, "poses")) {
      if (!poses->is_array() || poses->size() != session->agents()) Invalid("poses must list one pose per agent");
      std::vector<Pose> parsed;
      for (std::size_t i = 0; i < poses->size(); ++i) parsed.push_back(ParsePose((*poses)[i], "poses[" + std::to_string(i) + "]"));
      for (std::size_t i = 0; i < parsed.size(); ++i) session->SetAgentPose(int(i), parsed[i]);
    }
    const CollaborationDecision d = session->PlanJoint(deadline);
    nlohmann::json next = nlohmann::json::array(), paths = nlohmann::json::array(), sfm = nlohmann::json::array(),
                   collaborative = nlohmann::json::array();
    for (const Pose& p : d.next_poses) next.push_back(PoseJson(p));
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
  if (op == "cost") {
    const std::shared_ptr<Session> session = SessionOf(r);
    const nlohmann::json& poses = Required(r, "poses");
    if (!poses.is_array()) Invalid("poses must be an array");
    if (poses.size() > options_.max_poses)
      throw RequestError("too_large", "at most " + std::to_string(options_.max_poses) + " poses per request");
    std::vector<Pose> parsed;
    parsed.reserve(poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i) parsed.push_back(ParsePose(poses[i], "poses[" + std::to_string(i) + "]"));
    return {{"costs", session->Cost(parsed, deadline)}};
  }
  if (op == "map_stats") {
    const MapStats s = SessionOf(r)->Stats();
    return {{"occupied", s.occupied}, {"empty", s.empty}, {"frontier", s.frontier}, {"points", s.points},
            {"resolution", s.resolution}, {"version", s.version}, {"agents", s.agents}};
  }
  if (op == "save_map") {
    const std::shared_ptr<Session> session = SessionOf(r);
    const std::filesystem::path path = ResolveDataPath(r, false);
    try {
      session->Save(path);
    } catch (const std::runtime_error& e) {
      throw RequestError("io_error", e.what());
    }
    return {{"file", StringOr(r, "file", "")}, {"bytes", std::filesystem::file_size(path)}};
  }
  if (op == "load_map") {
    const std::shared_ptr<Session> session = SessionOf(r);
    const std::filesystem::path path = ResolveDataPath(r, true);
    try {
      session->Load(path);
    } catch (const std::runtime_error& e) {
      throw RequestError("invalid_file", e.what());
    }
    const MapStats s = session->Stats();
    return {{"file", StringOr(r, "file", "")}, {"occupied", s.occupied}, {"points", s.points}, {"version", s.version}};
  }
  (void)connection;
  throw RequestError("unknown_op", "unknown op \"" + op + "\"");
}

}  // namespace scenic::server
