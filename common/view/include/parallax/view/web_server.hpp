#pragma once
/// The live viewer's HTTP + WebSocket server (Boost.Beast, one I/O thread).
///
///  * GET (or HEAD) of a path in `files` serves that file; anything else is 404 (405 for other
///    methods). Requests are bounded (8 KiB of header, no body) and time out after 10 s.
///  * GET /ws with a WebSocket upgrade opens a stream of JSON text messages from the server:
///    the latest message published at connect, then every later one. The protocol is
///    one-way: a client that sends anything (a message, a broken frame, more than 1 KiB) is
///    disconnected and counted in Stats::clients_dropped; the server goes on.
///  * Never blocks the publisher: publish() hands the message to the I/O thread; a client that
///    still writes the previous message gets only the newest one afterwards (at most one
///    message queued per client; the superseded ones are counted).
///  * At most `max_clients` WebSocket clients; more are refused (HTTP 503).
#include <cstdint>
#include <map>
#include <memory>
#include <string>

namespace parallax::view {

struct StaticFile {
  std::string content_type;
  std::string body;
};

struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 8090;  ///< 0: any free port (see WebServer::port())
  std::size_t max_clients = 16;
};

struct ServerStats {
  std::uint64_t http_requests = 0;
  std::uint64_t clients_connected = 0;  ///< WebSocket clients accepted in total
  std::uint64_t clients_open = 0;
  std::uint64_t clients_dropped = 0;  ///< disconnected for sending anything, or a broken frame
  std::uint64_t messages_sent = 0;
  std::uint64_t messages_superseded = 0;  ///< not sent to a slow client: a newer one replaced it
};

class WebServer {
 public:
  /// Binds and listens. Throws parallax::ConfigError naming the address and port when the
  /// port is in use or the address cannot be bound (no I/O thread is running then).
  WebServer(ServerOptions options, std::map<std::string, StaticFile> files);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  /// Starts the I/O thread (accepting connections). Idempotent.
  void start();
  /// Closes every connection and joins the I/O thread. Idempotent; the destructor calls it.
  void stop();

  /// The port listened on (the one chosen when ServerOptions::port was 0).
  std::uint16_t port() const;
  const std::string& address() const;
  /// Sends `message` (a text frame) to every WebSocket client; thread-safe, never blocks.
  void publish(std::string message);
  ServerStats stats() const;

  struct Impl;  ///< opaque (web_server.cpp): the I/O context, acceptor and sessions

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace parallax::view
