#include "server/tcp_server.h"

#include <atomic>
#include <csignal>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "server/http_server.h"
#include "server/request_queue.h"

namespace scenic::server {
namespace {

namespace asio = boost::asio;  // one networking stack with the HTTP server's Beast
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

class Server;

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(Server& server, tcp::socket socket, std::size_t max_line)
      : server_(server), socket_(std::move(socket)), buffer_(max_line + 1), timer_(socket_.get_executor()) {}
  void Start() { Read(); }
  void Close();
  bool busy() const { return busy_; }

 private:
  void Read();
  void OnLine(const boost::system::error_code& error, std::size_t bytes);
  void Write(std::string reply, bool close_after);

  Server& server_;
  tcp::socket socket_;
  asio::streambuf buffer_;
  asio::steady_timer timer_;
  ConnectionState state_;
  bool busy_ = false;
  bool closed_ = false;
};

class Server {
 public:
  Server(const ServerOptions& options)
      : options_(options), protocol_(options), acceptor_(io_), signals_(io_, SIGINT, SIGTERM),
        workers_(options.threads > 0 ? std::size_t(options.threads) : std::max(2u, std::thread::hardware_concurrency())),
        queue_(std::chrono::duration_cast<RequestQueue::Clock::duration>(std::chrono::duration<double, std::milli>(options.yield_ms))) {}

  int Run(const std::function<void(int, int)>& on_listening) {
    const tcp::endpoint endpoint(asio::ip::make_address(options_.bind), static_cast<unsigned short>(options_.port));
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(tcp::acceptor::reuse_address(true));
    acceptor_.bind(endpoint);
    acceptor_.listen();
    signals_.async_wait([this](const boost::system::error_code& error, int) {
      if (!error) Stop();
    });
    Accept();
    int http_port = -1;
    std::thread http_thread;
    if (options_.http_port >= 0) {
      http_.emplace(LiveViewOptions());
      http_port = http_->Listen();
      http_thread = std::thread([this] { http_->Run(); });
    }
    on_listening(acceptor_.local_endpoint().port(), http_port);
    io_.run();
    if (http_) {
      http_->Stop();
      http_thread.join();
    }
    workers_.join();
    return exit_status_;
  }

  // The live view: the viewer's page at / and the protocol over WebSocket at /ws.
  HttpOptions LiveViewOptions() {
    HttpOptions o;
    o.bind = options_.bind;
    o.port = options_.http_port;
    o.routes = {ViewerRoute(options_.viewer_dir)};
    const bool token = !options_.token.empty();
    o.manifest = [token] { return nlohmann::json{{"mode", "live"}, {"token_required", token}}; };
    o.protocol = &protocol_;
    o.protocol_options = &options_;
    o.threads = std::max(2, options_.threads);  // 0 (the hardware's) counts as 2 here: WebSocket requests are few
    return o;
  }

  Protocol& protocol() { return protocol_; }
  const ServerOptions& options() const { return options_; }
  asio::io_context& io() { return io_; }
  asio::thread_pool& workers() { return workers_; }
  RequestQueue& queue() { return queue_; }
  bool stopping() const { return stopping_; }

  void Closed(Connection* c) {
    connections_.erase(c);
    if (stopping_) MaybeFinish();
  }

 private:
  void Accept() {
    acceptor_.async_accept([this](const boost::system::error_code& error, tcp::socket socket) {
      if (error) {
        if (!stopping_) Accept();
        return;
      }
      if (int(connections_.size()) >= options_.max_connections) {
        auto s = std::make_shared<tcp::socket>(std::move(socket));
        auto reply = std::make_shared<std::string>(
            Protocol::ErrorReply(nullptr, "busy", "connection limit reached (" + std::to_string(options_.max_connections) + ")") + "\n");
        asio::async_write(*s, asio::buffer(*reply), [s, reply](const boost::system::error_code&, std::size_t) {
          boost::system::error_code ignored;
          s->shutdown(tcp::socket::shutdown_both, ignored);
          s->close(ignored);
        });
      } else {
        auto connection = std::make_shared<Connection>(*this, std::move(socket), options_.max_line_bytes);
        connections_.emplace(connection.get(), connection);
        connection->Start();
      }
      Accept();
    });
  }

  void Stop() {
    if (stopping_) return;
    stopping_ = true;
    std::cerr << "[serve] stopping: finishing in-flight requests\n";
    boost::system::error_code ignored;
    acceptor_.close(ignored);
    std::vector<std::shared_ptr<Connection>> idle;
    for (auto& [raw, weak] : connections_)
      if (auto c = weak.lock(); c && !c->busy()) idle.push_back(c);
    for (auto& c : idle) c->Close();  // busy ones close after their reply
    MaybeFinish();
  }

  void MaybeFinish() {
    if (!connections_.empty() || finished_) return;
    finished_ = true;
    if (!options_.autosave.empty()) {
      try {
        if (protocol_.SaveDefault(options_.autosave)) std::cerr << "[serve] map saved to " << options_.autosave.string() << "\n";
        else std::cerr << "[serve] nothing to autosave: no default session\n";
      } catch (const std::exception& e) {
        std::cerr << "[serve] autosave failed: " << e.what() << "\n";
        exit_status_ = 1;
      }
    }
    io_.stop();
  }

  ServerOptions options_;
  Protocol protocol_;
  std::optional<HttpServer> http_;
  asio::io_context io_;
  tcp::acceptor acceptor_;
  asio::signal_set signals_;
  asio::thread_pool workers_;
  RequestQueue queue_;
  std::map<Connection*, std::weak_ptr<Connection>> connections_;  // I/O thread only
  bool stopping_ = false, finished_ = false;
  int exit_status_ = 0;
};

void Connection::Close() {
  if (closed_) return;
  closed_ = true;
  boost::system::error_code ignored;
  timer_.cancel();
  socket_.shutdown(tcp::socket::shutdown_both, ignored);
  socket_.close(ignored);
  server_.Closed(this);
}

void Connection::Read() {
  if (closed_) return;
  if (server_.stopping()) {
    Close();
    return;
  }
  // The idle timeout: a client that sends half a line and stalls is disconnected.
  timer_.expires_after(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(server_.options().idle_timeout)));
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& error) {
    if (!error) self->Close();
  });
  asio::async_read_until(socket_, buffer_, '\n', [self = shared_from_this()](const boost::system::error_code& error, std::size_t bytes) {
    self->OnLine(error, bytes);
  });
}

void Connection::OnLine(const boost::system::error_code& error, std::size_t bytes) {
  timer_.cancel();
  if (closed_) return;
  if (error == asio::error::not_found) {  // the buffer filled up without a newline
    Write(Protocol::ErrorReply(nullptr, "line_too_long",
                               "request line longer than " + std::to_string(server_.options().max_line_bytes) + " bytes"),
          true);
    return;
  }
  if (error) {  // end of file, reset, or closed by the timer
    Close();
    return;
  }
  std::string line(asio::buffers_begin(buffer_.data()), asio::buffers_begin(buffer_.data()) + std::ptrdiff_t(bytes) - 1);
  buffer_.consume(bytes);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.find_first_not_of(" \t") == std::string::npos) {  // blank lines are ignored
    Read();
    return;
  }
  busy_ = true;
  const Clock::time_point received = Clock::now();
  const bool urgent = IsUrgentRequest(line);
  server_.queue().Push(
      [self = shared_from_this(), line = std::move(line), received]() mutable {
        std::string reply = self->server_.protocol().HandleLine(line, &self->state_, received);
        asio::post(self->server_.io(), [self, reply = std::move(reply)]() mutable { self->Write(std::move(reply), false); });
      },
      urgent);
  // One worker turn per queued request; the turn takes whichever request goes first (RequestQueue).
  asio::post(server_.workers(), [&queue = server_.queue()] { queue.RunNext(); });
}

void Connection::Write(std::string reply, bool close_after) {
  if (closed_) return;
  auto text = std::make_shared<std::string>(std::move(reply));
  text->push_back('\n');
  busy_ = true;
  asio::async_write(socket_, asio::buffer(*text), [self = shared_from_this(), text, close_after](const boost::system::error_code& error, std::size_t) {
    self->busy_ = false;
    if (error || close_after) self->Close();
    else self->Read();
  });
}

}  // namespace

bool IsUrgentRequest(std::string_view line) {
  const std::size_t key = line.find("\"op\"");
  if (key == std::string_view::npos) return false;
  std::size_t i = key + 4;
  const auto skip_blanks = [&] {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
  };
  skip_blanks();
  if (i >= line.size() || line[i] != ':') return false;
  ++i;
  skip_blanks();
  if (i >= line.size() || line[i] != '"') return false;
  const std::size_t end = line.find('"', i + 1);
  if (end == std::string_view::npos) return false;
  const std::string_view op = line.substr(i + 1, end - i - 1);
  return op == "goal" || op == "path" || op == "plan_joint";
}

int RunServer(const ServerOptions& options, const std::function<void(int, int)>& on_listening) {
  options.Check();
  std::optional<tbb::global_control> compute;  // e.g. 1 under ThreadSanitizer: TBB's own scheduler is not instrumented
  if (options.compute_threads > 0) compute.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(options.compute_threads));
  Server server(options);
  return server.Run(on_listening);
}

}  // namespace scenic::server
