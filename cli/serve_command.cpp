// `scenic serve`: the goal and path query server for robot controllers (docs/protocol.md).
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "server/tcp_server.h"

namespace scenic::cli {

int RunServe(const std::vector<std::string>& args) {
  server::ServerOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help") {
      std::cout << "usage: scenic serve [options]\n"
                   "  --bind ADDRESS        (default 127.0.0.1)\n"
                   "  --port N              (default 7878; 0 picks a free port, printed on stdout)\n"
                   "  --token SECRET        connections must send {\"op\": \"auth\", \"token\": SECRET} first\n"
                   "  --data-root DIR       directory of save_map/load_map files and image paths (default: file ops off)\n"
                   "  --autosave FILE       save the default session's map here on SIGINT/SIGTERM\n"
                   "  --max-line-bytes N    (default 67108864)\n"
                   "  --idle-timeout S      seconds before a connection without a complete line closes (default 30)\n"
                   "  --request-budget S    default time budget of a request (default 5)\n"
                   "  --max-request-budget S  (default 60)\n"
                   "  --max-connections N   (default 64)\n"
                   "  --threads N           worker threads (default: hardware threads)\n"
                   "  --max-poses N         poses per cost request (default 200000)\n"
                   "  --compute-threads N   TBB threads for ray casting inside a request (default: TBB's)\n"
                   "  --http-port N         also serve the live view at http://BIND:N/ and the protocol over\n"
                   "                        WebSocket at /ws (0 picks a free port; default: off)\n"
                   "Protocol: docs/protocol.md\n";
      return 0;
    }
    if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
    const std::string& v = args[++i];
    if (a == "--bind") o.bind = v;
    else if (a == "--port") o.port = ParseInt(a, v);
    else if (a == "--token") o.token = v;
    else if (a == "--data-root") o.data_root = v;
    else if (a == "--autosave") o.autosave = v;
    else if (a == "--max-line-bytes") o.max_line_bytes = ParseCount(a, v);
    else if (a == "--idle-timeout") o.idle_timeout = ParseNumber(a, v);
    else if (a == "--request-budget") o.request_budget = ParseNumber(a, v);
    else if (a == "--max-request-budget") o.max_request_budget = ParseNumber(a, v);
    else if (a == "--max-connections") o.max_connections = ParseInt(a, v);
    else if (a == "--threads") o.threads = ParseInt(a, v);
    else if (a == "--compute-threads") o.compute_threads = ParseInt(a, v);
    else if (a == "--max-poses") o.max_poses = ParseCount(a, v);
    else if (a == "--http-port") o.http_port = ParseInt(a, v);
    else throw std::invalid_argument("unknown option " + a);
  }
  if (o.http_port >= 0) o.viewer_dir = Installed("viewer");
  return server::RunServer(o, [&o](int port, int http_port) {
    std::cout << "scenic serve: listening on " << o.bind << ":" << port << std::endl;
    if (http_port >= 0)
      std::cout << "scenic serve: live view at http://" << o.bind << ":" << http_port << "/ (WebSocket at /ws)" << std::endl;
  });
}

}  // namespace scenic::cli
