// The server over real sockets on 127.0.0.1 (ephemeral ports): static files and nothing outside
// them, the JSON API, the WebSocket stream, and strict handling of bad client messages, none of
// which may reach or stall the session's loop.
#include "angioforce/web/server.hpp"

#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "angioforce/web/protocol.hpp"
#include "fake_session.hpp"
#include "test_assets.hpp"

namespace af::web {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using nlohmann::json;
using namespace std::chrono_literals;

struct WebServer : ::testing::Test {
  test::AssetTree assets;
  test::FakeLiveSession session;
  std::unique_ptr<Server> server;
  void SetUp() override {
    ServerOptions o;
    o.port = 0;
    o.asset_dir = assets.root.string();
    o.stream_hz = 50.0;
    o.max_errors_per_client = 8;
    server = std::make_unique<Server>(session, o);
    // the fake loop publishes its first snapshot within a few ms
    for (int i = 0; i < 200 && session.ticks < 5; ++i) std::this_thread::sleep_for(5ms);
  }
  std::string host() const { return "127.0.0.1:" + std::to_string(server->port()); }

  // sends `raw` bytes as they are (no client-side normalisation) and reads to the end
  std::string raw_http(const std::string& raw) {
    asio::io_context ioc;
    tcp::socket s(ioc);
    s.connect({asio::ip::make_address("127.0.0.1"), server->port()});
    asio::write(s, asio::buffer(raw));
    std::string out;
    boost::system::error_code ec;
    char buf[4096];
    for (;;) {
      const std::size_t n = s.read_some(asio::buffer(buf), ec);
      out.append(buf, n);
      if (ec) break;
    }
    return out;
  }
  std::string get(const std::string& target, const std::string& method = "GET") {
    return raw_http(method + " " + target + " HTTP/1.1\r\nHost: " + host() +
                    "\r\nConnection: close\r\n\r\n");
  }

  // a connected WebSocket client
  struct Ws {
    asio::io_context ioc;
    websocket::stream<tcp::socket> ws{ioc};
  };
  std::unique_ptr<Ws> connect_ws(const std::string& origin = "") {
    auto c = std::make_unique<Ws>();
    c->ws.next_layer().connect({asio::ip::make_address("127.0.0.1"), server->port()});
    c->ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(http::field::origin, origin);
    }));
    c->ws.handshake(host(), "/ws");
    return c;
  }
  // next text message (binary state frames are skipped)
  static json next_text(Ws& c) {
    for (;;) {
      beast::flat_buffer b;
      c.ws.read(b);
      if (c.ws.got_text()) return json::parse(beast::buffers_to_string(b.data()));
    }
  }
  static json next_of_type(Ws& c, const std::string& type) {
    for (;;) {
      json j = next_text(c);
      if (j["type"] == type) return j;
    }
  }
};

int status_of(const std::string& response) {
  return response.size() > 12 ? std::stoi(response.substr(9, 3)) : -1;
}

TEST_F(WebServer, ServesAssetsWithTheirContentType) {
  std::string r = get("/");
  EXPECT_EQ(status_of(r), 200);
  EXPECT_NE(r.find("Content-Type: text/html; charset=utf-8"), std::string::npos);
  EXPECT_NE(r.find("<title>ok</title>"), std::string::npos);
  r = get("/js/app.js");
  EXPECT_EQ(status_of(r), 200);
  EXPECT_NE(r.find("Content-Type: text/javascript"), std::string::npos);
  EXPECT_NE(r.find("X-Content-Type-Options: nosniff"), std::string::npos);
  r = get("/style.css", "HEAD");
  EXPECT_EQ(status_of(r), 200);
  EXPECT_NE(r.find("Content-Length: 6"), std::string::npos);
  EXPECT_EQ(r.find("body{}"), std::string::npos);  // HEAD: no body
}

TEST_F(WebServer, ServesNothingOutsideTheAssetFolder) {
  for (const char* target :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E%2Fsecret.txt", "/js/../../secret.txt",
        "/link-out", "/dir-out/secret.txt", "/..%5csecret.txt", "/.env",
        "/%2e%2e/%2e%2e/etc/passwd", "/../../../../../../etc/passwd"}) {
    const std::string r = get(target);
    const int status = status_of(r);
    EXPECT_TRUE(status == 400 || status == 404) << target << " -> " << status;
    EXPECT_EQ(r.find("TOP-SECRET"), std::string::npos) << target;
    EXPECT_EQ(r.find("root:"), std::string::npos) << target;
    EXPECT_EQ(r.find("do-not-serve"), std::string::npos) << target;
  }
  // absolute-form and asterisk targets are refused too
  EXPECT_EQ(status_of(get("http://127.0.0.1/../secret.txt")), 400);
  EXPECT_EQ(status_of(get("*")), 400);
}

TEST_F(WebServer, RefusesOtherMethodsHostsAndGarbage) {
  std::string r = get("/", "POST");
  EXPECT_EQ(status_of(r), 405);
  EXPECT_NE(r.find("Allow: GET, HEAD"), std::string::npos);
  EXPECT_EQ(status_of(get("/", "DELETE")), 405);
  // a DNS-rebinding page would send its own host name
  r = raw_http("GET / HTTP/1.1\r\nHost: evil.example:" + std::to_string(server->port()) +
               "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(r), 403);
  EXPECT_EQ(status_of(raw_http("THIS IS NOT HTTP\r\n\r\n")), 400);
  EXPECT_EQ(status_of(raw_http("GET / HTTP/1.1\r\nHost: " + host() +
                               "\r\nX: " + std::string(20000, 'a') + "\r\n\r\n")),
            400);  // header larger than the limit
  EXPECT_EQ(status_of(get("/api/nothing")), 404);
  EXPECT_EQ(status_of(get("/nothing.html")), 404);
  // the server is still fine
  EXPECT_EQ(status_of(get("/")), 200);
}

TEST_F(WebServer, ApiReportsStateAndMetrics) {
  std::string r = get("/api/state");
  ASSERT_EQ(status_of(r), 200);
  const json state = json::parse(r.substr(r.find("\r\n\r\n") + 4));
  EXPECT_EQ(state["run"], "running");
  EXPECT_EQ(state["link"], "virtual");
  EXPECT_GT(state["tick"].get<std::uint64_t>(), 0u);
  r = get("/api/metrics");
  ASSERT_EQ(status_of(r), 200);
  EXPECT_NE(r.find("attachment; filename=\"session-metrics.json\""), std::string::npos);
  EXPECT_EQ(json::parse(r.substr(r.find("\r\n\r\n") + 4))["scenario"], "aortic-arch");
  r = get("/api/metrics.csv");
  ASSERT_EQ(status_of(r), 200);
  EXPECT_NE(r.find("Content-Type: text/csv"), std::string::npos);
  EXPECT_NE(r.find("\"aortic-arch\","), std::string::npos);
}

TEST_F(WebServer, StreamsHelloSceneAndStateAtTheConfiguredRate) {
  auto c = connect_ws();
  const json hello = next_text(*c);
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["scenarios"], json({"aortic-arch", "straight"}));
  const json scene = next_of_type(*c, "scene");
  EXPECT_EQ(scene["scenario"], "aortic-arch");
  EXPECT_EQ(scene["branches"].size(), 5u);

  // state frames for 2 s: at 50 Hz about 100; require an average above 30 Hz
  int frames = 0;
  std::uint64_t last_tick = 0;
  const auto end = std::chrono::steady_clock::now() + 2s;
  while (std::chrono::steady_clock::now() < end) {
    beast::flat_buffer b;
    c->ws.read(b);
    if (c->ws.got_text()) continue;
    const auto s = decode_state(beast::buffers_to_string(b.data()));
    ASSERT_TRUE(s.has_value());
    EXPECT_GE(s->tick, last_tick);
    EXPECT_EQ(s->n_nodes, 120);
    last_tick = s->tick;
    ++frames;
  }
  EXPECT_GE(frames, 60);
  EXPECT_LE(frames, 110);
}

TEST_F(WebServer, ForwardsValidCommandsToTheSession) {
  auto c = connect_ws();
  EXPECT_EQ(next_of_type(*c, "scene")["scenario"], "aortic-arch");
  c->ws.text(true);
  c->ws.write(asio::buffer(std::string(R"({"type":"scenario","name":"straight"})")));
  c->ws.write(asio::buffer(
      std::string(R"({"type":"keys","push":true,"pull":false,"ccw":false,"cw":false})")));
  c->ws.write(asio::buffer(std::string(R"({"type":"pause"})")));
  // both acks (keys are not acknowledged) and the new scene, in whatever order they come
  std::vector<std::string> acks;
  std::string scene;
  while (acks.size() < 2 || scene.empty()) {
    const json j = next_text(*c);
    if (j["type"] == "ack") acks.push_back(j["command"]);
    if (j["type"] == "scene") scene = j["scenario"];
  }
  EXPECT_EQ(acks, (std::vector<std::string>{"scenario", "pause"}));
  EXPECT_EQ(scene, "straight");
  const auto posted = session.posted();
  ASSERT_EQ(posted.size(), 3u);
  EXPECT_EQ(posted[0].type, UiCommand::Type::kScenario);
  EXPECT_STREQ(posted[0].scenario.data(), "straight");
  EXPECT_EQ(posted[1].type, UiCommand::Type::kKeys);
  EXPECT_TRUE(posted[1].push);
  EXPECT_EQ(posted[2].type, UiCommand::Type::kPause);
}

TEST_F(WebServer, MalformedMessagesGetAnErrorAndNeverReachTheLoop) {
  auto c = connect_ws();
  const std::uint64_t ticks_before = session.ticks;
  const std::vector<std::string> bad{
      "hello", R"({"type":"launch"})", R"({"type":"start","extra":1})",
      R"({"type":"keys","push":"yes"})", R"({"type":"scenario","name":"/etc/passwd"})"};
  for (std::size_t i = 0; i < bad.size(); ++i) {
    c->ws.text(true);
    c->ws.write(asio::buffer(bad[i]));
    const json e = next_of_type(*c, "error");
    EXPECT_EQ(e["count"], i + 1);
    EXPECT_FALSE(e["message"].get<std::string>().empty());
  }
  c->ws.binary(true);
  c->ws.write(asio::buffer(std::string("\x01\x02\x03", 3)));
  EXPECT_NE(next_of_type(*c, "error")["message"].get<std::string>().find("binary"),
            std::string::npos);
  // the connection is kept and still answers
  c->ws.text(true);
  c->ws.write(asio::buffer(std::string(R"({"type":"ping"})")));
  EXPECT_EQ(next_of_type(*c, "pong")["type"], "pong");
  EXPECT_EQ(session.n_post, 0u);
  EXPECT_EQ(server->stats().messages_rejected, 6u);
  // the loop kept ticking and was never held up by the server
  std::this_thread::sleep_for(50ms);
  EXPECT_GT(session.ticks, ticks_before);
  EXPECT_LT(session.worst_gap_s, 0.25);
}

TEST_F(WebServer, TooManyMalformedMessagesCloseTheConnection) {
  auto c = connect_ws();
  c->ws.text(true);
  for (int i = 0; i < 8; ++i) c->ws.write(asio::buffer(std::string("{")));
  boost::system::error_code ec;
  for (int i = 0; i < 1000 && !ec; ++i) {
    beast::flat_buffer b;
    c->ws.read(b, ec);
  }
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(c->ws.reason().code, websocket::close_code::policy_error);
  EXPECT_EQ(session.n_post, 0u);
}

TEST_F(WebServer, OversizeFramesAreRefusedAndTheServerCarriesOn) {
  auto c = connect_ws();
  c->ws.text(true);
  c->ws.write(asio::buffer(std::string(64 * 1024, 'x')));
  boost::system::error_code ec;
  for (int i = 0; i < 1000 && !ec; ++i) {
    beast::flat_buffer b;
    c->ws.read(b, ec);
  }
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(c->ws.reason().code, websocket::close_code::too_big);
  // the server counts it once its side of the close handshake completes
  for (int i = 0; i < 200 && server->stats().frames_oversize == 0; ++i)
    std::this_thread::sleep_for(5ms);
  EXPECT_EQ(server->stats().frames_oversize, 1u);
  EXPECT_EQ(session.n_post, 0u);
  // a new client is served as before
  auto d = connect_ws();
  EXPECT_EQ(next_text(*d)["type"], "hello");
  EXPECT_EQ(status_of(get("/")), 200);
}

TEST_F(WebServer, RefusesWebSocketsFromOtherOrigins) {
  EXPECT_THROW(connect_ws("http://evil.example"), boost::system::system_error);
  auto ok = connect_ws("http://" + host());
  EXPECT_EQ(next_text(*ok)["type"], "hello");
  EXPECT_EQ(server->stats().ws_rejected, 1u);
}

TEST_F(WebServer, AClientLeavingWithAKeyHeldReleasesIt) {
  {
    auto c = connect_ws();
    c->ws.text(true);
    c->ws.write(asio::buffer(
        std::string(R"({"type":"keys","push":true,"pull":false,"ccw":false,"cw":false})")));
    c->ws.write(asio::buffer(std::string(R"({"type":"ping"})")));
    next_of_type(*c, "pong");
  }  // the socket closes without a close frame
  for (int i = 0; i < 200 && session.posted().size() < 2; ++i) std::this_thread::sleep_for(5ms);
  const auto posted = session.posted();
  ASSERT_EQ(posted.size(), 2u);
  EXPECT_EQ(posted[1].type, UiCommand::Type::kKeys);
  EXPECT_FALSE(posted[1].push || posted[1].pull || posted[1].rotate_ccw || posted[1].rotate_cw);
}

TEST(WebServerLifecycle, ReportsAnAddressItCannotUse) {
  test::FakeLiveSession session(false);
  ServerOptions o;
  o.port = 0;
  Server first(session, o);
  o.port = first.port();
  try {
    Server second(session, o);
    FAIL() << "a second server bound the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(o.port)), std::string::npos) << e.what();
  }
  o.host = "not-an-address";
  EXPECT_THROW(Server(session, o), std::runtime_error);
}

TEST(WebServerLifecycle, WithoutClientsItLeavesTheSessionAlone) {
  test::FakeLiveSession session;
  ServerOptions o;
  o.port = 0;
  {
    Server server(session, o);
    std::this_thread::sleep_for(300ms);
  }
  EXPECT_EQ(session.n_read_snapshot, 0u);
  EXPECT_EQ(session.n_post, 0u);
}

}  // namespace
}  // namespace af::web
