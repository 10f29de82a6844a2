// The viewer's web server with real sockets on 127.0.0.1: files, the WebSocket stream, a
// client that sends garbage (disconnected; the server goes on), a port in use.
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ws_client.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/view/web_server.hpp"

namespace parallax::view {
namespace {
using namespace std::chrono_literals;
using ::testing::HasSubstr;

std::map<std::string, StaticFile> files() {
  return {{"/", {"text/html; charset=utf-8", "<html>viewer</html>"}}, {"/a.js", {"text/javascript", "let a = 1;"}}};
}

template <class F>
bool eventually(F&& f, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return f();
}

TEST(WebServer, ServesFilesAndStreamsTheLatestMessage) {
  WebServer server(ServerOptions{"127.0.0.1", 0}, files());
  server.start();
  ASSERT_GT(server.port(), 0);
  const auto index = test::http_get(server.port(), "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.body, "<html>viewer</html>");
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(test::http_get(server.port(), "/a.js?v=2").body, "let a = 1;");
  EXPECT_EQ(test::http_get(server.port(), "/missing").status, 404);

  server.publish(R"({"seq":1})");
  test::WsClient a(server.port(), "/ws");
  EXPECT_EQ(a.read(3s).value_or("none"), R"({"seq":1})");  // the latest one, at connect
  server.publish(R"({"seq":2})");
  EXPECT_EQ(a.read(3s).value_or("none"), R"({"seq":2})");
  EXPECT_TRUE(eventually([&] { return server.stats().clients_open == 1; }));
  EXPECT_EQ(server.stats().clients_dropped, 0u);
}

TEST(WebServer, AClientSendingGarbageIsDisconnectedAndTheServerGoesOn) {
  WebServer server(ServerOptions{"127.0.0.1", 0}, files());
  server.start();
  server.publish(R"({"seq":1})");
  test::WsClient good(server.port(), "/ws");
  ASSERT_EQ(good.read(3s).value_or("none"), R"({"seq":1})");

  {  // 1. A proper handshake, then bytes that are no WebSocket frame (unmasked, reserved bits).
    test::RawSocket raw(server.port());
    raw.send(
        "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
    // The upgrade answered first: the garbage goes into the WebSocket stream.
    EXPECT_NE(raw.receive_until("\r\n\r\n", 5s).find("101 Switching Protocols"), std::string::npos);
    bool closed = false;
    raw.send(std::string("\xff\xff\xff\xff garbage \x00\x01\x02", 17));
    raw.receive_until_closed(5s, closed);
    EXPECT_TRUE(closed) << "the server kept a client that sent garbage";
  }
  {  // 2. A valid WebSocket client that sends a message: the stream is one-way.
    test::WsClient chatty(server.port(), "/ws");
    ASSERT_TRUE(chatty.read(3s).has_value());
    chatty.write("{\"please\":\"send more\"}");
    EXPECT_FALSE(chatty.read(5s).has_value());  // closed by the server
    EXPECT_TRUE(chatty.closed());
  }
  {  // 3. Not even HTTP.
    test::RawSocket raw(server.port());
    raw.send(std::string(100, '\0') + "\r\n\r\n");
    bool closed = false;
    raw.receive_until_closed(5s, closed);
    EXPECT_TRUE(closed);
  }
  EXPECT_TRUE(eventually([&] { return server.stats().clients_dropped == 2; })) << server.stats().clients_dropped;
  // The server goes on: the first client still gets messages, a new one connects.
  server.publish(R"({"seq":2})");
  EXPECT_EQ(good.read(3s).value_or("none"), R"({"seq":2})");
  test::WsClient later(server.port(), "/ws");
  EXPECT_EQ(later.read(3s).value_or("none"), R"({"seq":2})");
  EXPECT_EQ(test::http_get(server.port(), "/").status, 200);
}

TEST(WebServer, APortInUseIsAConfigErrorNamingThePort) {
  WebServer first(ServerOptions{"127.0.0.1", 0}, files());
  const std::uint16_t port = first.port();
  try {
    WebServer second(ServerOptions{"127.0.0.1", port}, files());
    FAIL() << "a second server bound port " << port;
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "port " + std::to_string(port) + " on 127.0.0.1 is already in use; choose another one with --port");
  }
  EXPECT_THROW(WebServer(ServerOptions{"not-an-address", 0}, files()), ConfigError);
}

TEST(WebServer, ASlowClientGetsOnlyTheNewestMessages) {
  WebServer server(ServerOptions{"127.0.0.1", 0}, files());
  server.start();
  test::WsClient slow(server.port(), "/ws");
  ASSERT_TRUE(eventually([&] { return server.stats().clients_open == 1; }));
  const std::string big(4u << 20, 'x');  // larger than the socket buffers: writes back up
  for (int i = 0; i < 20; ++i) server.publish(big + std::to_string(i));
  EXPECT_TRUE(eventually([&] { return server.stats().messages_superseded > 0; }));
  std::string last;
  while (auto m = slow.read(3s)) last = *m;
  EXPECT_EQ(last, big + "19");  // the newest always arrives
  EXPECT_LT(server.stats().messages_sent, 20u);
}

}  // namespace
}  // namespace parallax::view
