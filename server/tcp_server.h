// The socket side of `scenic serve`: a TCP acceptor and JSON-lines connections on one I/O thread
// (Asio), requests handled on a worker pool, one request at a time per connection so replies stay
// in order. SIGINT/SIGTERM: stop accepting, finish in-flight requests, autosave, return.
#pragma once

#include <functional>

#include "server/protocol.h"

namespace scenic::server {

// Runs until SIGINT or SIGTERM. `on_listening(port, http_port)` is called once the sockets listen
// (http_port -1 without ServerOptions::http_port). With an HTTP port, the viewer's page is served
// at / and the protocol's WebSocket transport at /ws (server/http_server.h), on the same sessions.
// Returns the process exit status (0 after a graceful stop). Throws std::runtime_error if it
// cannot bind.
int RunServer(const ServerOptions& options, const std::function<void(int port, int http_port)>& on_listening);

}  // namespace scenic::server
