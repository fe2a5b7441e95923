// `scenic serve`: the goal and path query server for robot controllers (docs/protocol.md).
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "server/tcp_server.h"

namespace scenic::cli {

namespace {

// The table over the server's options; their ranges are ServerOptions::Check's.
std::vector<Option> ServeOptions(server::ServerOptions* o) {
  return {
      {"bind", "ADDRESS", "the address to listen on", SetText(&o->bind), Show(&o->bind)},
      {"port", "N", "TCP port (0 picks a free port, printed on stdout)", SetInteger(&o->port), Show(&o->port)},
      {"token", "SECRET", "connections must send {\"op\": \"auth\", \"token\": SECRET} first", SetText(&o->token)},
      {"data-root", "DIR", "directory of save_map/load_map files and image paths (default: file ops off)", SetPath(&o->data_root)},
      {"autosave", "FILE", "save the default session's map here on SIGINT/SIGTERM", SetPath(&o->autosave)},
      {"max-line-bytes", "N", "longest request line", SetCount(&o->max_line_bytes), Show(&o->max_line_bytes)},
      {"idle-timeout", "S", "seconds before a connection without a complete line closes", SetNumber(&o->idle_timeout),
       Show(&o->idle_timeout)},
      {"request-budget", "S", "default time budget of a request", SetNumber(&o->request_budget), Show(&o->request_budget)},
      {"max-request-budget", "S", "the most a request may ask for", SetNumber(&o->max_request_budget), Show(&o->max_request_budget)},
      {"max-connections", "N", "connections at a time", SetInteger(&o->max_connections), Show(&o->max_connections)},
      {"threads", "N", "worker threads (0: hardware threads)", SetInteger(&o->threads), Show(&o->threads)},
      {"max-poses", "N", "poses per cost request", SetCount(&o->max_poses), Show(&o->max_poses)},
      {"compute-threads", "N", "TBB threads for ray casting inside a request (0: TBB's)", SetInteger(&o->compute_threads),
       Show(&o->compute_threads)},
      {"yield-ms", "MS", "how long other requests give way to goal, path and plan_joint requests queued or running (0: they are only taken first)",
       SetNumber(&o->yield_ms), Show(&o->yield_ms)},
      {"http-port", "N", "also serve the live view at http://BIND:N/ and the protocol over WebSocket at /ws (0 picks a free port; -1: off)",
       SetInteger(&o->http_port), Show(&o->http_port)},
  };
}

}  // namespace

int RunServe(const std::vector<std::string>& args) {
  server::ServerOptions o;
  std::vector<Option> table = ServeOptions(&o);
  if (!ParseArguments(table, "serve", args)) {
    std::cout << "usage: scenic serve [options]\n";
    PrintOptions(std::cout, table);
    std::cout << "Protocol: docs/protocol.md\n";
    return 0;
  }
  if (o.http_port >= 0) o.viewer_dir = Installed("viewer");
  return server::RunServer(o, [&o](int port, int http_port) {
    std::cout << "scenic serve: listening on " << o.bind << ":" << port << std::endl;
    if (http_port >= 0)
      std::cout << "scenic serve: live view at http://" << o.bind << ":" << http_port << "/ (WebSocket at /ws)" << std::endl;
  });
}

}  // namespace scenic::cli
