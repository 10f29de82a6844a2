#include "parallax/view/web_server.hpp"

#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>  // before Boost 1.74: asio/awaitable.hpp uses std::exchange without it (GCC 12, C++20)

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"

namespace parallax::view {
namespace {
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Message = std::shared_ptr<const std::string>;

constexpr std::size_t kHeaderLimit = 8192;
constexpr std::size_t kClientMessageMax = 1024;
constexpr auto kRequestTimeout = std::chrono::seconds(10);
constexpr auto kHandshakeTimeout = std::chrono::seconds(2);  ///< opening and closing handshakes
}  // namespace

class WsSession;

struct WebServer::Impl {
  ServerOptions options;
  std::map<std::string, StaticFile> files;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread thread;
  bool started = false, stopped = false;
  std::uint16_t port = 0;  ///< the bound one
  // I/O thread only.
  Message latest;
  std::set<WsSession*> sessions;
  // Any thread.
  mutable std::mutex stats_mutex;
  ServerStats stats;

  template <class F>
  void count(F&& f) {
    std::lock_guard lock(stats_mutex);
    f(stats);
  }
  void do_accept();
};

/// One WebSocket client: server → client messages only.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(WebServer::Impl& server, tcp::socket&& socket) : server_(server), ws_(std::move(socket)) {}

  void run(http::request<http::empty_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    // A client that broke the protocol gets a close frame and this long to answer it (the
    // suggested 30 s would keep a misbehaving client's socket that long).
    auto timeouts = websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.handshake_timeout = kHandshakeTimeout;
    ws_.set_option(timeouts);
    ws_.read_message_max(kClientMessageMax);
    ws_.auto_fragment(false);  // one frame per message
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) { self->on_accept(ec); });
  }

  void send(const Message& m) {
    if (closed_) return;
    if (writing_) {
      if (pending_) server_.count([](ServerStats& s) { ++s.messages_superseded; });
      pending_ = m;
      return;
    }
    write(m);
  }

  /// Server shutdown: closes the socket (pending operations end with operation_aborted).
  void abort() {
    closed_ = true;
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  void on_accept(beast::error_code ec) {
    if (ec) {
      log().debug("viewer: WebSocket handshake failed: {}", ec.message());
      return;
    }
    server_.sessions.insert(this);
    server_.count([&](ServerStats& s) {
      ++s.clients_connected;
      s.clients_open = server_.sessions.size();
    });
    if (server_.latest) write(server_.latest);
    do_read();
  }

  void do_read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (closed_) return;
    if (ec == websocket::error::closed || ec == net::error::operation_aborted || ec == net::error::eof ||
        ec == net::error::connection_reset || ec == beast::error::timeout) {  // the client went away
      finish(false);
      return;
    }
    if (ec) {  // a broken frame, a message over the limit
      log().warn("viewer: WebSocket client disconnected: {}", ec.message());
      finish(true);
      return;
    }
    // The stream is one-way: whatever a client sends is not part of the protocol.
    log().warn("viewer: a WebSocket client sent a {}-byte message; disconnecting it", buffer_.size());
    finish(true);
    ws_.async_close(websocket::close_reason(websocket::close_code::policy_error, "the stream is one-way"),
                    [self = shared_from_this()](beast::error_code) {});
  }

  void write(const Message& m) {
    writing_ = m;
    ws_.text(true);
    ws_.async_write(net::buffer(*writing_),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_write(ec); });
  }

  void on_write(beast::error_code ec) {
    writing_.reset();
    if (closed_) return;
    if (ec) {
      finish(false);
      return;
    }
    server_.count([](ServerStats& s) { ++s.messages_sent; });
    if (pending_) write(std::exchange(pending_, nullptr));
  }

  void finish(bool dropped) {
    if (closed_) return;
    closed_ = true;
    pending_.reset();
    server_.sessions.erase(this);
    server_.count([&](ServerStats& s) {
      s.clients_open = server_.sessions.size();
      if (dropped) ++s.clients_dropped;
    });
  }

  WebServer::Impl& server_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  Message writing_, pending_;
  bool closed_ = false;
};

/// One HTTP connection: static files, or the upgrade to a WsSession at /ws.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(WebServer::Impl& server, tcp::socket&& socket) : server_(server), stream_(std::move(socket)) {}

  void do_read() {
    parser_.emplace();
    parser_->header_limit(kHeaderLimit);
    stream_.expires_after(kRequestTimeout);
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream) {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      return;
    }
    if (ec) return;  // malformed request, timeout: the connection closes
    server_.count([](ServerStats& s) { ++s.http_requests; });
    auto req = parser_->release();
    if (websocket::is_upgrade(req) && req.target() == "/ws") {
      if (server_.sessions.size() >= server_.options.max_clients) {
        respond(req, http::status::service_unavailable, "text/plain", "too many viewer clients\n");
        return;
      }
      std::make_shared<WsSession>(server_, stream_.release_socket())->run(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      respond(req, http::status::method_not_allowed, "text/plain", "only GET\n");
      return;
    }
    std::string target(req.target());
    if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
    const auto it = server_.files.find(target);
    if (it == server_.files.end()) {
      respond(req, http::status::not_found, "text/plain", "not found\n");
      return;
    }
    respond(req, http::status::ok, it->second.content_type, it->second.body);
  }

  void respond(const http::request<http::empty_body>& req, http::status status, const std::string& type,
               const std::string& body) {
    auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
    res->set(http::field::server, "parallax-view");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->keep_alive(req.keep_alive());
    if (req.method() != http::verb::head) res->body() = body;
    res->prepare_payload();
    if (req.method() == http::verb::head) res->content_length(body.size());
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec) return;
      if (!res->keep_alive()) {
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
        return;
      }
      self->do_read();
    });
  }

  WebServer::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> parser_;
};

void WebServer::Impl::do_accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    if (!ec) std::make_shared<HttpSession>(*this, std::move(socket))->do_read();
    do_accept();
  });
}

WebServer::WebServer(ServerOptions options, std::map<std::string, StaticFile> files) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->files = std::move(files);
  const auto& o = impl_->options;
  beast::error_code ec;
  const auto address = net::ip::make_address(o.address, ec);
  if (ec) throw ConfigError("--address", "'" + o.address + "' is not an IP address");
  const tcp::endpoint endpoint(address, o.port);
  auto& a = impl_->acceptor;
  a.open(endpoint.protocol(), ec);
  if (!ec) a.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(endpoint, ec);
  if (ec == net::error::address_in_use)
    throw ConfigError("port " + std::to_string(o.port) + " on " + o.address +
                      " is already in use; choose another one with --port");
  if (!ec) a.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw ConfigError("cannot listen on " + o.address + " port " + std::to_string(o.port) + ": " + ec.message());
  impl_->port = a.local_endpoint().port();
}

WebServer::~WebServer() {
  stop();
}

void WebServer::start() {
  if (impl_->started) return;
  impl_->started = true;
  impl_->do_accept();
  impl_->thread = std::thread([impl = impl_.get()] {
    try {
      impl->ioc.run();
    } catch (const std::exception& e) {
      log().error("viewer: web server stopped: {}", e.what());
    }
  });
}

void WebServer::stop() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  if (!impl_->started) return;
  net::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    const auto sessions = impl->sessions;
    for (WsSession* s : sessions) s->abort();
    impl->sessions.clear();
    impl->ioc.stop();
  });
  impl_->thread.join();
}

std::uint16_t WebServer::port() const {
  return impl_->port;
}

const std::string& WebServer::address() const {
  return impl_->options.address;
}

void WebServer::publish(std::string message) {
  auto m = std::make_shared<const std::string>(std::move(message));
  net::post(impl_->ioc, [impl = impl_.get(), m] {
    impl->latest = m;
    const auto sessions = impl->sessions;  // send() may end a session
    for (WsSession* s : sessions) s->send(m);
  });
}

ServerStats WebServer::stats() const {
  std::lock_guard lock(impl_->stats_mutex);
  return impl_->stats;
}

}  // namespace parallax::view
