#pragma once
/// Small blocking clients for the viewer tests (Boost.Beast): an HTTP GET, a WebSocket client
/// (the viewer's stream, Chromium's DevTools protocol), a raw TCP socket, and a free port.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace parallax::test {

struct HttpReply {
  int status = 0;
  std::string content_type;
  std::string body;
};
/// GET http://127.0.0.1:port/target. Throws on a connection or protocol error.
HttpReply http_get(std::uint16_t port, const std::string& target);

/// A TCP port nobody listens on right now (bound to port 0, then released).
std::uint16_t free_port();

class WsClient {
 public:
  /// Connects to ws://127.0.0.1:port/target. Throws on failure.
  WsClient(std::uint16_t port, const std::string& target);
  ~WsClient();
  /// The next text message, or nullopt on timeout or when the server closed the stream.
  std::optional<std::string> read(std::chrono::milliseconds timeout);
  void write(const std::string& text);
  bool closed() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A plain TCP connection (for sending what no WebSocket client would).
class RawSocket {
 public:
  explicit RawSocket(std::uint16_t port);
  ~RawSocket();
  void send(const std::string& bytes);
  /// Bytes until `marker` arrived (included), the peer closes or `timeout` passes.
  std::string receive_until(const std::string& marker, std::chrono::milliseconds timeout);
  /// Bytes until the peer closes or `timeout` passes; `closed` tells which.
  std::string receive_until_closed(std::chrono::milliseconds timeout, bool& closed);

 private:
  int fd_ = -1;
};

}  // namespace parallax::test
