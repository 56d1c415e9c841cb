// Web clients that never read against a real haptic session: the server drops them with
// bounded queues, a client that reads keeps its stream, and the haptic loop keeps ticking,
// also while the server's thread is frozen (docs/runtime.md "Web clients").
#include <gtest/gtest.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include "angioforce/runtime/session.hpp"
#include "angioforce/web/server.hpp"

namespace af::web {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

SessionOptions session_options() {
  SessionOptions o;
  o.scenario = "aortic-arch";  // 200 nodes: ~3 KB state frames
  o.realtime = false;
  return o;
}

std::uint64_t ticks_of(const LiveSession& s) {
  Snapshot snap;
  return s.read_snapshot(snap) ? snap.tick : 0;
}

// a client that upgrades to WebSocket and then never reads (a 4 KB receive buffer)
struct Mute {
  asio::io_context ioc;
  tcp::socket s{ioc};
  explicit Mute(std::uint16_t port) {
    s.open(tcp::v4());
    s.set_option(asio::socket_base::receive_buffer_size(4096));
    s.connect({asio::ip::make_address("127.0.0.1"), port});
    const std::string req = "GET /ws HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                            "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                            "Sec-WebSocket-Version: 13\r\n\r\n";
    asio::write(s, asio::buffer(req));
    // the 101 response, one byte at a time so that nothing after it is read
    std::string head;
    char c;
    while (head.find("\r\n\r\n") == std::string::npos && asio::read(s, asio::buffer(&c, 1)))
      head += c;
    upgraded = head.rfind("HTTP/1.1 101", 0) == 0;
  }
  bool upgraded = false;
};

// a client that reads everything and counts the state frames
struct Reader {
  asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  std::atomic<std::uint64_t> frames{0};
  std::thread thread;
  explicit Reader(std::uint16_t port) {
    ws.next_layer().connect({asio::ip::make_address("127.0.0.1"), port});
    ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
    thread = std::thread([this] {
      beast::flat_buffer b;
      boost::system::error_code ec;
      for (;;) {
        ws.read(b, ec);
        if (ec) return;
        if (ws.got_binary()) ++frames;
        b.clear();
      }
    });
  }
  ~Reader() {
    // (shutdown wakes the blocked read; the socket is closed by the stream's destructor)
    boost::system::error_code ec;
    ws.next_layer().shutdown(tcp::socket::shutdown_both, ec);
    thread.join();
  }
};

TEST(WebSlowClients, ClientsThatNeverReadAreDroppedWithBoundedQueuesWhileOthersStream) {
  HapticSession session(session_options());
  session.start();
  ServerOptions so;
  so.port = 0;
  so.stream_hz = 250.0;  // the most the server allows: fills a mute client's buffers fastest
  so.write_timeout = 0.5;
  Server server(session, so);
  Reader reader(server.port());
  std::vector<std::unique_ptr<Mute>> mutes;
  for (int i = 0; i < so.max_clients - 1; ++i) {
    mutes.push_back(std::make_unique<Mute>(server.port()));
    ASSERT_TRUE(mutes.back()->upgraded);
  }
  const auto t0 = Clock::now();
  const std::uint64_t ticks0 = ticks_of(session), frames0 = reader.frames;
  const auto n_mute = static_cast<std::uint64_t>(mutes.size());
  while (server.stats().clients_dropped_slow < n_mute && Clock::now() - t0 < 30s)
    std::this_thread::sleep_for(20ms);
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  const ServerStats st = server.stats();
  const std::uint64_t ticks = ticks_of(session) - ticks0, frames = reader.frames - frames0;
  const LoopTelemetry tel = session.telemetry();
  session.stop();
  session.wait();
  std::printf(
      "[          ] %.2f s until %llu mute clients were dropped; largest queue %llu bytes; "
      "reader got %llu state frames (%.0f/s); haptic %llu ticks (%.0f/s), %llu overruns "
      "of %llu\n",
      elapsed, static_cast<unsigned long long>(st.clients_dropped_slow),
      static_cast<unsigned long long>(st.max_client_queue_bytes),
      static_cast<unsigned long long>(frames), static_cast<double>(frames) / elapsed,
      static_cast<unsigned long long>(ticks), static_cast<double>(ticks) / elapsed,
      static_cast<unsigned long long>(tel.overruns), static_cast<unsigned long long>(tel.ticks));
  // every mute client was dropped and nothing else
  EXPECT_EQ(st.clients_dropped_slow, n_mute);
  EXPECT_EQ(st.clients, 1);
  // what waited for any client stayed within the documented bound
  EXPECT_LE(st.max_client_queue_bytes, kMaxQueuedBytes);
  EXPECT_GT(st.max_client_queue_bytes, 0u);
  // the reading client kept its stream (at least a quarter of 250 Hz on a loaded machine), and
  // the haptic loop its ticks (a quarter of 1 kHz: the loop is not real-time here)
  EXPECT_GE(static_cast<double>(frames), 0.25 * 250.0 * elapsed);
  EXPECT_GE(static_cast<double>(ticks), 0.25 * 1000.0 * elapsed);
  // the dropped clients' sockets were closed by the server: reading them ends
  for (auto& m : mutes) {
    boost::system::error_code ec;
    std::vector<char> sink(1 << 16);
    for (int i = 0; i < 100000 && !ec; ++i) m->s.read_some(asio::buffer(sink), ec);
    EXPECT_TRUE(ec == asio::error::eof || ec == asio::error::connection_reset) << ec.message();
  }
}

// a LiveSession whose read_snapshot freezes the calling thread (the server's) for a while
class FreezingSession final : public LiveSession {
 public:
  explicit FreezingSession(LiveSession& s) : s_(s) {}
  mutable std::atomic<bool> freeze{false};
  mutable std::atomic<bool> frozen{false};
  bool read_snapshot(Snapshot& out) const override {
    if (freeze.exchange(false)) {
      frozen = true;
      std::this_thread::sleep_for(1500ms);
      frozen = false;
    }
    return s_.read_snapshot(out);
  }
  std::shared_ptr<const SceneInfo> scene() const override { return s_.scene(); }
  bool post(const UiCommand& c) override { return s_.post(c); }
  SessionMetrics metrics() const override { return s_.metrics(); }
  std::vector<std::string> scenario_names() const override { return s_.scenario_names(); }

 private:
  LiveSession& s_;
};

TEST(WebSlowClients, AFrozenServerThreadDoesNotHoldUpTheHapticLoop) {
  HapticSession session(session_options());
  session.start();
  FreezingSession freezing(session);
  ServerOptions so;
  so.port = 0;
  Server server(freezing, so);
  Reader reader(server.port());
  std::this_thread::sleep_for(200ms);
  freezing.freeze = true;
  const auto t0 = Clock::now();
  while (!freezing.frozen && Clock::now() - t0 < 5s) std::this_thread::sleep_for(1ms);
  ASSERT_TRUE(freezing.frozen.load());
  const std::uint64_t ticks0 = ticks_of(session);
  std::this_thread::sleep_for(1000ms);
  const std::uint64_t ticks = ticks_of(session) - ticks0;
  const bool still_frozen = freezing.frozen;
  session.stop();
  session.wait();
  std::printf("[          ] haptic ticks during 1 s of a frozen server thread: %llu\n",
              static_cast<unsigned long long>(ticks));
  EXPECT_TRUE(still_frozen);
  EXPECT_GE(ticks, 250u);  // nominal 1000; the loop is not real-time in this test
}

}  // namespace
}  // namespace af::web
