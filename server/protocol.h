// The JSON-lines protocol (docs/protocol.md): one request object per line, one reply per request.
// Turns requests into Session calls and results into replies; every failure becomes an error reply
// with a machine-readable code, and a rejected request changes nothing. Each op is one handler in
// a table (Ops() lists them), so that each can be called and tested on its own (Handle).
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/session.h"

namespace scenic::server {

struct ServerOptions {
  std::string bind = "127.0.0.1";
  int port = 7878;                          // 0: any free port (printed at start)
  std::string token;                        // non-empty: connections must authenticate first
  std::filesystem::path data_root;          // file ops stay inside it; empty: file ops refused
  std::size_t max_line_bytes = 64u << 20;   // longer lines: error reply, then the connection closes
  double idle_timeout = 30.0;               // seconds without a complete line before a connection closes
  double request_budget = 5.0;              // default time budget of a request (seconds)
  double max_request_budget = 60.0;         // the most a request may ask for
  int max_connections = 64;
  int threads = 0;                          // query worker threads; 0 = hardware threads
  int compute_threads = 0;                  // TBB threads inside a query (ray casting); 0 = TBB's default
  // How long (ms) a request other than goal, path and plan_joint gives way to those queued or
  // running before it starts anyway (server/request_queue.h); 0: the priority lanes only.
  double yield_ms = 250;
  std::size_t max_poses = 200000;           // per cost request
  std::filesystem::path autosave;           // on SIGINT/SIGTERM, save the default session's map here
  int http_port = -1;                       // >= 0: the live view and WebSocket transport (0: any free port)
  std::filesystem::path viewer_dir;         // the viewer's page, served with http_port
  void Check() const;
};

// Per-connection protocol state.
struct ConnectionState {
  bool authenticated = false;
  bool can_push = false;  // the transport can push event messages (WebSocket): `watch` is allowed
  // `watch`: the session watched and what its last events said.
  bool watching = false;
  std::string watched_session;
  std::shared_ptr<const void> watched_identity;  // the session object watched (a new configure is a new one)
  std::uint64_t seen_version = 0, seen_activity = 0;
};

class Protocol {
 public:
  explicit Protocol(const ServerOptions& options);

  // Handles one line (without its '\n'). Never throws; the reply is one JSON object (no newline).
  std::string HandleLine(const std::string& line, ConnectionState* connection,
                         std::chrono::steady_clock::time_point received);
  // An error reply for situations outside a request (oversized line, connection limit).
  static std::string ErrorReply(const nlohmann::json& id, const std::string& code, const std::string& message);

  // The ops the protocol answers, in the order docs/protocol.md lists them.
  static std::vector<std::string> Ops();
  // One op's result for a parsed request object, without the reply envelope. Throws what
  // HandleLine turns into error replies: RequestError (its code), TimeoutError,
  // PreconditionError, std::invalid_argument ("invalid_field").
  // `received`: when the request arrived (a goal reply's timing counts the wait from it).
  nlohmann::json Handle(const std::string& op, const nlohmann::json& request, ConnectionState* connection,
                        Deadline deadline, std::chrono::steady_clock::time_point received = std::chrono::steady_clock::now());

  // The events a watching connection is owed since its last call (none if it does not watch):
  // {"event": "map_changed", "session", "version"} when the map version moved, {"event":
  // "agents_changed", "session", "activity"} when a pose, goal or path did, {"event":
  // "session_replaced"} or {"event": "session_gone"} when configure replaced the session or it is
  // gone. The transport calls it at most every HttpOptions::watch_interval (the rate limit).
  // Never throws.
  std::vector<std::string> WatchEvents(ConnectionState* connection);

  std::size_t sessions() const;
  // Saves the default session's map (autosave); false if there is none.
  bool SaveDefault(const std::filesystem::path& path);

 private:
  struct Call {
    const nlohmann::json& request;
    ConnectionState* connection;
    Deadline deadline;
    std::chrono::steady_clock::time_point received;  // when the request's line was read
  };
  using Handler = nlohmann::json (Protocol::*)(const Call&);
  static const std::map<std::string, Handler>& Table();
  nlohmann::json Auth(const Call& call);
  nlohmann::json Health(const Call& call);
  nlohmann::json Configure(const Call& call);
  nlohmann::json ObservePoints(const Call& call);
  nlohmann::json ObserveImages(const Call& call);
  nlohmann::json Goal(const Call& call);
  nlohmann::json Path(const Call& call);
  nlohmann::json PlanJoint(const Call& call);
  nlohmann::json Cost(const Call& call);
  nlohmann::json MapStatsOf(const Call& call);
  nlohmann::json SaveMap(const Call& call);
  nlohmann::json LoadMap(const Call& call);
  nlohmann::json SnapshotOf(const Call& call);
  nlohmann::json Watch(const Call& call);

  std::shared_ptr<Session> SessionOf(const nlohmann::json& request) const;
  std::shared_ptr<Session> FindSession(const std::string& name) const;  // nullptr if none
  std::filesystem::path ResolveDataPath(const nlohmann::json& request, bool must_exist) const;

  ServerOptions options_;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  mutable std::mutex sessions_mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
};

}  // namespace scenic::server
