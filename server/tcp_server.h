// The socket side of `scenic serve`: a TCP acceptor and JSON-lines connections on one I/O thread
// (Asio), requests handled on a worker pool, one request at a time per connection so replies stay
// in order. SIGINT/SIGTERM: stop accepting, finish in-flight requests, autosave, return.
#pragma once

#include <functional>

#include "server/protocol.h"

namespace scenic::server {

// Runs until SIGINT or SIGTERM. `on_listening(port)` is called once the socket listens. Returns
// the process exit status (0 after a graceful stop). Throws std::runtime_error if it cannot bind.
int RunServer(const ServerOptions& options, const std::function<void(int port)>& on_listening);

}  // namespace scenic::server
