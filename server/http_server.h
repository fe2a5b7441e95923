// The browser side of Scenic: a small HTTP server (Boost.Beast) that serves the viewer's static page
// and a read-only folder of results (`scenic view`), and, for `scenic serve --http-port`, the
// WebSocket transport of the JSON-lines protocol at /ws: each text message is one request line and
// gets one reply message, through the same handler as TCP (Protocol::HandleLine), and a
// connection that sent `watch` is also pushed event messages (Protocol::WatchEvents).
//
// What it serves is closed by construction: a request target maps to a file only through a
// FileRoute whose pattern the whole relative path matches, and which resolves (symlinks included)
// inside the route's folder. Nothing else is listed or read: everything else is 404. GET and HEAD
// only, except the one POST route a caller registers (the screenshot's upload).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <string_view>
#include <vector>

#include "server/protocol.h"

namespace scenic::server {

// Files under `dir` served at `url_prefix` + relative path, for relative paths that match
// `pattern` in full (e.g. "[a-z_]+\\.csv": no folders, no "..").
struct FileRoute {
  std::string url_prefix;  // begins and ends with '/'
  std::filesystem::path dir;
  std::regex pattern;
};

// The file a GET of `target` (path and query) reads, or nullopt (404): no route matches, the
// relative path fails the route's pattern or holds "." or ".." parts, the file does not exist, is
// not a regular file, or resolves outside the route's folder. "/" reads "/index.html".
std::optional<std::filesystem::path> ResolveRoute(const std::vector<FileRoute>& routes, std::string_view target);

// The viewer's own files: index.html, its scripts and styles, and vendor/ (three.js), in `dir`.
FileRoute ViewerRoute(const std::filesystem::path& dir);

// The names (relative paths) of `route`'s folder's top-level regular files that its pattern
// accepts, sorted: what a page may ask for, and nothing more.
std::vector<std::string> ListRoute(const FileRoute& route);

// The MIME type served for a file name (by extension; application/octet-stream otherwise).
std::string ContentType(const std::filesystem::path& path);

struct HttpOptions {
  std::string bind = "127.0.0.1";
  int port = 0;  // 0: any free port
  std::vector<FileRoute> routes;
  // GET /api/manifest: what the page is looking at (a results folder or a live session).
  std::function<nlohmann::json()> manifest;
  // One POST target and its handler (the body, in full; at most max_post_bytes). It returns the
  // reply's status (200, 400, ...) and text. Empty: POST is refused (405).
  std::string post_target;
  std::function<std::pair<int, std::string>(const std::string& body)> post;
  std::size_t max_post_bytes = 64u << 20;
  // The WebSocket transport at /ws (nullptr: /ws is 404). Its ServerOptions' limits apply:
  // max_line_bytes per message, idle_timeout between messages, max_connections.
  Protocol* protocol = nullptr;
  const ServerOptions* protocol_options = nullptr;
  double watch_interval = 0.25;  // seconds between a watching connection's event polls (the rate limit)
  int threads = 2;               // workers that run the WebSocket requests
  void Check() const;
};

// Serves on its own I/O thread. Listen binds (std::runtime_error if it cannot); Run blocks until
// Stop (thread-safe, any thread, idempotent), then finishes in-flight requests and returns.
class HttpServer {
 public:
  explicit HttpServer(HttpOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int Listen();  // the port it listens on
  void Run();
  void Stop();

  struct Impl;  // the I/O state (http_server.cpp), opaque here

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace scenic::server
