#include "server/http_server.h"

#include <algorithm>
#include <atomic>
#include <deque>
#include <iostream>
#include <map>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace scenic::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

// "a/b/c.js?x=1" -> "a/b/c.js"; percent-escapes are not decoded (none of the served names has one).
std::string_view PathOf(std::string_view target) { return target.substr(0, target.find_first_of("?#")); }

bool Inside(const std::filesystem::path& root, const std::filesystem::path& p) {
  const std::string r = root.string(), s = p.string();
  return s.compare(0, r.size(), r) == 0 && s.size() > r.size() && s[r.size()] == '/';
}

bool HasDotParts(const std::string& relative) {
  std::size_t begin = 0;
  while (begin <= relative.size()) {
    const std::size_t end = std::min(relative.find('/', begin), relative.size());
    const std::string_view part(relative.data() + begin, end - begin);
    if (part.empty() || part == "." || part == "..") return true;
    begin = end + 1;
  }
  return false;
}

}  // namespace

std::optional<std::filesystem::path> ResolveRoute(const std::vector<FileRoute>& routes, std::string_view target) {
  std::string path(PathOf(target));
  if (path == "/") path = "/index.html";
  for (const FileRoute& route : routes) {
    if (path.compare(0, route.url_prefix.size(), route.url_prefix) != 0) continue;
    const std::string relative = path.substr(route.url_prefix.size());
    if (relative.empty() || HasDotParts(relative) || !std::regex_match(relative, route.pattern)) continue;
    std::error_code error;
    const std::filesystem::path root = std::filesystem::canonical(route.dir, error);
    if (error) continue;
    const std::filesystem::path file = std::filesystem::canonical(root / relative, error);
    if (error || !Inside(root, file) || !std::filesystem::is_regular_file(file, error)) continue;
    return file;
  }
  return std::nullopt;
}

FileRoute ViewerRoute(const std::filesystem::path& dir) {
  return {"/", dir, std::regex("(vendor/)?[A-Za-z0-9_][A-Za-z0-9_.-]*\\.(html|js|css)")};
}

std::vector<std::string> ListRoute(const FileRoute& route) {
  std::vector<std::string> names;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(route.dir, error)) {
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, route.pattern) && ResolveRoute({route}, route.url_prefix + name)) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string ContentType(const std::filesystem::path& path) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},         {".csv", "text/csv; charset=utf-8"},       {".png", "image/png"},
      {".ply", "application/octet-stream"}};
  const auto it = types.find(path.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

void HttpOptions::Check() const {
  if (port < 0 || port > 65535) throw std::invalid_argument("the HTTP port must be in [0, 65535], not " + std::to_string(port));
  for (const FileRoute& r : routes)
    if (r.url_prefix.empty() || r.url_prefix.front() != '/' || r.url_prefix.back() != '/')
      throw std::invalid_argument("a route's URL prefix must begin and end with '/': " + r.url_prefix);
  if ((protocol == nullptr) != (protocol_options == nullptr))
    throw std::invalid_argument("the WebSocket transport needs both the protocol and its options");
  if (!(watch_interval > 0)) throw std::invalid_argument("watch_interval must be positive");
  if (threads < 1) throw std::invalid_argument("the HTTP server needs at least one worker thread");
}

struct HttpServer::Impl {
  explicit Impl(HttpOptions o) : options(std::move(o)), acceptor(io), workers(std::size_t(options.threads)) {}

  HttpOptions options;
  asio::io_context io;
  tcp::acceptor acceptor;
  asio::thread_pool workers;
  std::atomic<int> websockets{0};
  std::atomic<bool> stopping{false};

  void Accept();
};

namespace {

// One WebSocket connection: one request at a time (replies in order, as on TCP), and pushed
// events while it watches. Everything but the request itself runs on the I/O thread.
class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(HttpServer::Impl& server, tcp::socket socket)
      : server_(server), ws_(std::move(socket)), timer_(ws_.get_executor()), idle_(ws_.get_executor()) {
    state_.can_push = true;
  }

  void Start(http::request<http::string_body> request) {
    ++server_.websockets;
    ws_.read_message_max(0);  // no limit of Beast's own: OnPiece applies max_line_bytes
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code error) {
      if (error) return self->Close();
      self->Read();
      self->Poll();
    });
  }

 private:
  // A message is read in pieces so that one longer than max_line_bytes gets the protocol's error
  // reply (as on TCP) before the connection closes, rather than a bare close frame.
  void Read() {
    if (closed_) return;
    ArmIdle();
    ws_.async_read_some(buffer_, 64 * 1024, [self = shared_from_this()](beast::error_code error, std::size_t) {
      self->OnPiece(error);
    });
  }

  void OnPiece(beast::error_code error) {
    if (error) return Close();
    const std::size_t limit = server_.options.protocol_options->max_line_bytes;
    if (buffer_.size() > limit) {
      idle_.cancel();
      close_after_send_ = true;
      return Send(Protocol::ErrorReply(nullptr, "line_too_long", "message longer than " + std::to_string(limit) + " bytes"));
    }
    if (!ws_.is_message_done()) {
      ws_.async_read_some(buffer_, 64 * 1024, [self = shared_from_this()](beast::error_code e, std::size_t) { self->OnPiece(e); });
      return;
    }
    idle_.cancel();
    std::string line = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    busy_ = true;
    const auto received = std::chrono::steady_clock::now();
    asio::post(server_.workers, [self = shared_from_this(), line = std::move(line), received] {
      std::string reply = self->server_.options.protocol->HandleLine(line, &self->state_, received);
      asio::post(self->ws_.get_executor(), [self, reply = std::move(reply)]() mutable {
        self->busy_ = false;
        self->Send(std::move(reply));
        self->Read();
      });
    });
  }

  // The idle timeout between messages, as on TCP; a watching connection may stay silent.
  void ArmIdle() {
    idle_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(server_.options.protocol_options->idle_timeout)));
    idle_.async_wait([self = shared_from_this()](beast::error_code error) {
      if (error || self->closed_) return;
      if (self->state_.watching) self->ArmIdle();
      else self->Close();
    });
  }

  // Watch events, polled every watch_interval while no request runs (the request owns the state).
  void Poll() {
    if (closed_) return;
    timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(server_.options.watch_interval)));
    timer_.async_wait([self = shared_from_this()](beast::error_code error) {
      if (error || self->closed_) return;
      if (!self->busy_)
        for (std::string& e : self->server_.options.protocol->WatchEvents(&self->state_)) self->Send(std::move(e));
      self->Poll();
    });
  }

  void Send(std::string text) {
    if (closed_) return;
    outbox_.push_back(std::move(text));
    if (outbox_.size() == 1) Write();
  }

  void Write() {
    ws_.text(true);
    ws_.async_write(asio::buffer(outbox_.front()), [self = shared_from_this()](beast::error_code error, std::size_t) {
      self->outbox_.pop_front();
      if (error) return self->Close();
      if (!self->outbox_.empty()) self->Write();
      else if (self->close_after_send_) self->Close();
    });
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    --server_.websockets;
    timer_.cancel();
    idle_.cancel();
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).shutdown(tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).close(ignored);
  }

  HttpServer::Impl& server_;
  websocket::stream<tcp::socket> ws_;
  asio::steady_timer timer_, idle_;
  beast::flat_buffer buffer_;
  std::deque<std::string> outbox_;
  ConnectionState state_;
  bool busy_ = false, closed_ = false, close_after_send_ = false;
};

http::response<http::string_body> TextResponse(const http::request<http::string_body>& request, http::status status,
                                               const std::string& text, const std::string& type = "text/plain; charset=utf-8") {
  http::response<http::string_body> response{status, request.version()};
  response.set(http::field::content_type, type);
  response.set(http::field::cache_control, "no-store");
  response.keep_alive(request.keep_alive());
  response.body() = text;
  response.prepare_payload();
  return response;
}

// One HTTP connection: requests in turn (keep-alive), or an upgrade to a WebSocket at /ws.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(HttpServer::Impl& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}

  void Read() {
    parser_.emplace();
    parser_->body_limit(server_.options.max_post_bytes);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code error, std::size_t) {
      if (error) return self->Close();
      self->Handle(self->parser_->release());
    });
  }

 private:
  void Handle(http::request<http::string_body> request) {
    const std::string target(request.target());
    if (websocket::is_upgrade(request)) {
      if (PathOf(target) != "/ws" || !server_.options.protocol) return Reply(TextResponse(request, http::status::not_found, "no WebSocket here\n"));
      if (server_.websockets.load() >= server_.options.protocol_options->max_connections)
        return Reply(TextResponse(request, http::status::service_unavailable, "connection limit reached\n"));
      stream_.expires_never();
      std::make_shared<WebSocketSession>(server_, stream_.release_socket())->Start(std::move(request));
      return;
    }
    if (request.method() == http::verb::post) {
      if (server_.options.post_target.empty() || PathOf(target) != server_.options.post_target)
        return Reply(TextResponse(request, http::status::method_not_allowed, "read-only\n"));
      const auto [status, text] = server_.options.post(request.body());
      return Reply(TextResponse(request, http::status(status), text));
    }
    if (request.method() != http::verb::get && request.method() != http::verb::head)
      return Reply(TextResponse(request, http::status::method_not_allowed, "read-only: GET and HEAD\n"));
    if (PathOf(target) == "/api/manifest" && server_.options.manifest)
      return Reply(TextResponse(request, http::status::ok, server_.options.manifest().dump(), "application/json"));
    const std::optional<std::filesystem::path> file = ResolveRoute(server_.options.routes, target);
    if (!file) return Reply(TextResponse(request, http::status::not_found, "not found\n"));
    http::file_body::value_type body;
    beast::error_code error;
    body.open(file->c_str(), beast::file_mode::scan, error);
    if (error) return Reply(TextResponse(request, http::status::not_found, "not found\n"));
    const std::uint64_t size = body.size();
    if (request.method() == http::verb::head) {
      http::response<http::empty_body> response{http::status::ok, request.version()};
      response.set(http::field::content_type, ContentType(*file));
      response.content_length(size);
      response.keep_alive(request.keep_alive());
      return Reply(std::move(response));
    }
    http::response<http::file_body> response{std::piecewise_construct, std::make_tuple(std::move(body)),
                                             std::make_tuple(http::status::ok, request.version())};
    response.set(http::field::content_type, ContentType(*file));
    response.set(http::field::cache_control, "no-store");
    response.set("X-Content-Type-Options", "nosniff");
    response.content_length(size);
    response.keep_alive(request.keep_alive());
    Reply(std::move(response));
  }

  template <class Body>
  void Reply(http::response<Body>&& response) {
    auto shared = std::make_shared<http::response<Body>>(std::move(response));
    http::async_write(stream_, *shared, [self = shared_from_this(), shared](beast::error_code error, std::size_t) {
      if (error || !shared->keep_alive() || self->server_.stopping) return self->Close();
      self->Read();
    });
  }

  void Close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  }

  HttpServer::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

void HttpServer::Impl::Accept() {
  acceptor.async_accept(asio::make_strand(io), [this](beast::error_code error, tcp::socket socket) {
    if (stopping) return;
    if (!error) std::make_shared<HttpSession>(*this, std::move(socket))->Read();
    Accept();
  });
}

HttpServer::HttpServer(HttpOptions options) {
  options.Check();
  impl_ = std::make_unique<Impl>(std::move(options));
}

HttpServer::~HttpServer() {
  Stop();
  impl_->workers.join();
}

int HttpServer::Listen() {
  const tcp::endpoint endpoint(asio::ip::make_address(impl_->options.bind), static_cast<unsigned short>(impl_->options.port));
  beast::error_code error;
  impl_->acceptor.open(endpoint.protocol(), error);
  if (!error) impl_->acceptor.set_option(asio::socket_base::reuse_address(true), error);
  if (!error) impl_->acceptor.bind(endpoint, error);
  if (!error) impl_->acceptor.listen(asio::socket_base::max_listen_connections, error);
  if (error)
    throw std::runtime_error("cannot listen on " + impl_->options.bind + ":" + std::to_string(impl_->options.port) + ": " +
                             error.message());
  impl_->Accept();
  return impl_->acceptor.local_endpoint().port();
}

void HttpServer::Run() { impl_->io.run(); }

void HttpServer::Stop() {
  asio::post(impl_->io, [impl = impl_.get()] {
    impl->stopping = true;
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    impl->io.stop();
  });
}

}  // namespace scenic::server
