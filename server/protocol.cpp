#include "server/protocol.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "scenic/version.h"
#include "server/request.h"

namespace scenic::server {

void ServerOptions::Check() const {
  // Named by the command-line option a user types (`scenic serve`), with the rule and the value.
  auto fail = [](const char* option, const char* rule, const auto& value) {
    std::ostringstream message;
    message << "--" << option << ": " << rule << ", got " << value;
    throw std::invalid_argument(message.str());
  };
  if (port < 0 || port > 65535) fail("port", "must be in [0, 65535]", port);
  if (max_line_bytes < 1024) fail("max-line-bytes", "must be >= 1024", max_line_bytes);
  if (!(idle_timeout > 0)) fail("idle-timeout", "must be positive", idle_timeout);
  if (!(request_budget > 0)) fail("request-budget", "must be positive", request_budget);
  if (!(max_request_budget >= request_budget))
    fail("max-request-budget", ("must be at least --request-budget (" + std::to_string(request_budget) + ")").c_str(), max_request_budget);
  if (max_connections < 1) fail("max-connections", "must be >= 1", max_connections);
  if (threads < 0) fail("threads", "must be >= 0 (0: hardware threads)", threads);
  if (compute_threads < 0) fail("compute-threads", "must be >= 0 (0: TBB's)", compute_threads);
  if (!(yield_ms >= 0 && yield_ms <= 60000)) fail("yield-ms", "must be in [0, 60000]", yield_ms);
  if (http_port < -1 || http_port > 65535) fail("http-port", "must be in [0, 65535] (-1: off)", http_port);
  if (http_port >= 0 && !std::filesystem::is_regular_file(viewer_dir / "index.html"))
    throw std::invalid_argument("the viewer's page is missing (" + (viewer_dir / "index.html").string() +
                                "): build with the viewer's packages (scripts/setup installs them)");
  if (!data_root.empty() && !std::filesystem::is_directory(data_root))
    fail("data-root", "must be a directory", data_root.string());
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

std::shared_ptr<Session> Protocol::FindSession(const std::string& name) const {
  std::lock_guard lock(sessions_mutex_);
  const auto it = sessions_.find(name);
  return it == sessions_.end() ? nullptr : it->second;
}

std::shared_ptr<Session> Protocol::SessionOf(const nlohmann::json& request) const {
  const std::string name = StringOr(request, "session", "default");
  std::shared_ptr<Session> session = FindSession(name);
  if (!session) throw RequestError("not_configured", "session \"" + name + "\" does not exist: send configure first");
  return session;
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
    nlohmann::json result = Handle(op, request, connection, deadline, received);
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

const std::map<std::string, Protocol::Handler>& Protocol::Table() {
  static const std::map<std::string, Handler> table = {
      {"auth", &Protocol::Auth},
      {"health", &Protocol::Health},
      {"configure", &Protocol::Configure},
      {"observe_points", &Protocol::ObservePoints},
      {"observe_images", &Protocol::ObserveImages},
      {"goal", &Protocol::Goal},
      {"path", &Protocol::Path},
      {"plan_joint", &Protocol::PlanJoint},
      {"cost", &Protocol::Cost},
      {"map_stats", &Protocol::MapStatsOf},
      {"save_map", &Protocol::SaveMap},
      {"load_map", &Protocol::LoadMap},
      {"snapshot", &Protocol::SnapshotOf},
      {"watch", &Protocol::Watch},
  };
  return table;
}

std::vector<std::string> Protocol::Ops() {
  return {"auth", "health", "configure", "observe_points", "observe_images", "goal",
          "path", "plan_joint", "cost", "map_stats", "save_map", "load_map", "snapshot", "watch"};
}

nlohmann::json Protocol::Handle(const std::string& op, const nlohmann::json& request, ConnectionState* connection,
                                Deadline deadline, std::chrono::steady_clock::time_point received) {
  const auto it = Table().find(op);
  if (it == Table().end()) throw RequestError("unknown_op", "unknown op \"" + op + "\"");
  return (this->*(it->second))(Call{request, connection, deadline, received});
}

nlohmann::json Protocol::Auth(const Call& call) {
  if (options_.token.empty()) return {{"authenticated", true}};
  if (StringOr(call.request, "token", "") != options_.token) throw RequestError("unauthorized", "wrong token");
  call.connection->authenticated = true;
  return {{"authenticated", true}};
}

nlohmann::json Protocol::Health(const Call&) {
  return {{"version", kVersion},
          {"uptime", std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()},
          {"sessions", sessions()}};
}

nlohmann::json Protocol::Configure(const Call& call) {
  const SessionRequest request = ParseConfigure(call.request);
  auto session = std::make_shared<Session>(request.options, request.agents);  // before anything is replaced
  {
    std::lock_guard lock(sessions_mutex_);
    if (sessions_.size() >= 64 && !sessions_.count(request.name))
      throw RequestError("resource_exhausted", "at most 64 sessions");
    sessions_[request.name] = session;
  }
  return ConfigureJson(request);
}

nlohmann::json Protocol::ObservePoints(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  const std::vector<Eigen::Vector3d> points = ParseVectors(Required(r, "points"), "points");
  const std::vector<Eigen::Matrix3d> covariances = ParseCovariances(Required(r, "covariances"));
  std::vector<Eigen::Vector3d> origins;
  if (const nlohmann::json* o = Field(r, "origin")) origins.push_back(ParseVector(*o, "origin"));
  if (const nlohmann::json* os = Field(r, "origins")) {
    const std::vector<Eigen::Vector3d> more = ParseVectors(*os, "origins");
    origins.insert(origins.end(), more.begin(), more.end());
  }
  return ReportJson(session->ObservePoints(points, covariances, origins));
}

nlohmann::json Protocol::ObserveImages(const Call& call) {
  const nlohmann::json& r = call.request;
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
      images[s] = ReadImage(ResolveDataPath({{"file", StringOr(image, "path", "")}}, true), sides[s]);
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

nlohmann::json Protocol::Goal(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  const int agent = IntOr(r, "agent", 0);
  if (const nlohmann::json* pose = Field(r, "pose")) session->SetAgentPose(agent, ParsePose(*pose, "pose"));
  const auto start = std::chrono::steady_clock::now();
  const GoalResult goal = session->Goal(agent, BoolOr(r, "refine", false), call.deadline);
  nlohmann::json result = GoalJson(goal);
  // Where this reply's latency went, for the load test's decomposition of the p99: queued before a
  // worker took the request, waiting for the locks, the scene update, the SMC iteration, and the
  // whole handler (the rest of it: the goal's bookkeeping).
  const auto ms = [](double seconds) { return std::round(seconds * 1e4) / 10; };
  result["timing"] = {{"queued_ms", ms(std::chrono::duration<double>(start - call.received).count())},
                      {"lock_ms", ms(goal.lock_seconds)},
                      {"scene_ms", ms(goal.scene_seconds)},
                      {"smc_ms", ms(goal.smc_seconds)},
                      {"handler_ms", ms(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count())}};
  return result;
}

nlohmann::json Protocol::Path(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  PathQuery q;
  q.agent = IntOr(r, "agent", 0);
  if (const nlohmann::json* p = Field(r, "start")) q.start = ParsePose(*p, "start");
  if (const nlohmann::json* p = Field(r, "goal")) q.goal = ParsePose(*p, "goal");
  q.planner = ParsePlanner(StringOr(r, "planner", "scenic"));
  const std::string mode = StringOr(r, "mode", "sfm");
  q.mode = ParseTreeMode(mode);
  q.other_agent = IntOr(r, "other_agent", -1);
  nlohmann::json result = PathJson(session->Path(q, call.deadline));
  result["planner"] = ToString(q.planner);
  result["mode"] = mode;
  return result;
}

nlohmann::json Protocol::PlanJoint(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  if (const nlohmann::json* poses = Field(r, "poses")) {
    const std::vector<Pose> parsed = ParsePoses(*poses, "poses");
    if (parsed.size() != session->agents()) Invalid("poses must list one pose per agent");
    for (std::size_t i = 0; i < parsed.size(); ++i) session->SetAgentPose(int(i), parsed[i]);
  }
  return DecisionJson(session->PlanJoint(call.deadline));
}

nlohmann::json Protocol::Cost(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  const nlohmann::json& poses = Required(r, "poses");
  if (!poses.is_array()) Invalid("poses must be an array");
  if (poses.size() > options_.max_poses)
    throw RequestError("too_large", "at most " + std::to_string(options_.max_poses) + " poses per request");
  return {{"costs", session->Cost(ParsePoses(poses, "poses"), call.deadline)}};
}

nlohmann::json Protocol::MapStatsOf(const Call& call) { return StatsJson(SessionOf(call.request)->Stats()); }

nlohmann::json Protocol::SaveMap(const Call& call) {
  const std::shared_ptr<Session> session = SessionOf(call.request);
  const std::filesystem::path path = ResolveDataPath(call.request, false);
  try {
    session->Save(path);
  } catch (const std::runtime_error& e) {
    throw RequestError("io_error", e.what());
  }
  return {{"file", StringOr(call.request, "file", "")}, {"bytes", std::filesystem::file_size(path)}};
}

nlohmann::json Protocol::LoadMap(const Call& call) {
  const std::shared_ptr<Session> session = SessionOf(call.request);
  const std::filesystem::path path = ResolveDataPath(call.request, true);
  try {
    session->Load(path);
  } catch (const std::runtime_error& e) {
    throw RequestError("invalid_file", e.what());
  }
  const MapStats s = session->Stats();
  return {{"file", StringOr(call.request, "file", "")}, {"occupied", s.occupied}, {"points", s.points}, {"version", s.version}};
}

nlohmann::json Protocol::SnapshotOf(const Call& call) {
  const nlohmann::json& r = call.request;
  const std::shared_ptr<Session> session = SessionOf(r);
  SnapshotOptions o;
  auto count = [&r](const char* name, std::size_t fallback) {
    const nlohmann::json* f = Field(r, name);
    if (!f) return fallback;
    if (!f->is_number_integer() || f->get<long long>() < 0) Invalid(std::string(name) + " must be a non-negative integer");
    return std::size_t(f->get<long long>());
  };
  o.max_voxels = count("max_voxels", o.max_voxels);
  o.max_points = count("max_points", o.max_points);
  o.max_particles = count("max_particles", o.max_particles);
  o.particles = BoolOr(r, "particles", o.particles);
  return SnapshotJson(session->TakeSnapshot(o, call.deadline));
}

nlohmann::json Protocol::Watch(const Call& call) {
  ConnectionState* c = call.connection;
  if (!c->can_push)
    throw RequestError("unsupported", "watch pushes events, which needs the WebSocket transport (scenic serve --http-port, /ws)");
  if (!BoolOr(call.request, "enable", true)) {
    c->watching = false;
    return {{"watching", false}};
  }
  const std::string name = StringOr(call.request, "session", "default");
  const std::shared_ptr<Session> session = SessionOf(call.request);
  c->watching = true;
  c->watched_session = name;
  c->watched_identity = session;
  c->seen_version = session->version();
  c->seen_activity = session->activity();
  return {{"watching", true}, {"session", name}, {"version", c->seen_version}, {"activity", c->seen_activity}};
}

std::vector<std::string> Protocol::WatchEvents(ConnectionState* c) {
  std::vector<std::string> events;
  if (!c->watching) return events;
  auto event = [&](nlohmann::json e) {
    e["session"] = c->watched_session;
    events.push_back(e.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  };
  const std::shared_ptr<Session> session = FindSession(c->watched_session);
  if (!session) {
    event({{"event", "session_gone"}});
    c->watching = false;
    return events;
  }
  if (session != c->watched_identity) {  // configure made a new session under the same name
    c->watched_identity = session;
    c->seen_version = session->version();
    c->seen_activity = session->activity();
    event({{"event", "session_replaced"}, {"version", c->seen_version}});
    return events;
  }
  if (const std::uint64_t v = session->version(); v != c->seen_version) {
    c->seen_version = v;
    event({{"event", "map_changed"}, {"version", v}});
  }
  if (const std::uint64_t a = session->activity(); a != c->seen_activity) {
    c->seen_activity = a;
    event({{"event", "agents_changed"}, {"activity", a}});
  }
  return events;
}

}  // namespace scenic::server
