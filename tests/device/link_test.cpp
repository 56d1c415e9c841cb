#include "angioforce/device/link.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <deque>
#include <memory>
#include <vector>

using namespace af;
using namespace af::proto;

namespace {

// an in-memory transport: what the test pushes is read by the link; what the link writes is
// kept for the test
struct Pipe {
  std::deque<std::uint8_t> to_host;
  std::vector<std::vector<std::uint8_t>> from_host;
};
class MemTransport final : public Transport {
 public:
  explicit MemTransport(std::shared_ptr<Pipe> p) : p_(std::move(p)) {}
  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    std::size_t n = 0;
    while (n < cap && !p_->to_host.empty()) {
      buf[n++] = p_->to_host.front();
      p_->to_host.pop_front();
    }
    return static_cast<std::ptrdiff_t>(n);
  }
  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    p_->from_host.emplace_back(buf, buf + n);
    return true;
  }
  int poll_fd() const noexcept override { return -1; }
  std::string description() const override { return "mem"; }

 private:
  std::shared_ptr<Pipe> p_;
};

struct Fixture {
  std::shared_ptr<Pipe> pipe = std::make_shared<Pipe>();
  DeviceLink link{std::make_unique<MemTransport>(pipe)};
  std::uint16_t seq = 0;
  std::vector<Motion> got;
  void put(const std::uint8_t* f, std::size_t n) {
    pipe->to_host.insert(pipe->to_host.end(), f, f + n);
  }
  void hello() {
    std::uint8_t f[kMaxFrame];
    Hello h;
    std::strcpy(h.name.data(), "test");
    h.max_force = 2.0;
    h.max_torque = 0.01;
    h.insertion_min = 0.0;
    h.insertion_max = 0.5;
    h.rotation_min = -10;
    h.rotation_max = 10;
    put(f, encode_hello(h, seq++, f));
  }
  void motion(double ins, std::uint16_t s) {
    std::uint8_t f[kMaxFrame];
    Motion m;
    m.insertion = ins;
    put(f, encode_motion(m, s, f));
  }
  void poll(double now) {
    link.poll(now, [&](const Motion& m, std::uint16_t) { got.push_back(m); });
  }
  // message types the host sent
  std::vector<MsgType> sent() const {
    std::vector<MsgType> t;
    for (const auto& f : pipe->from_host) t.push_back(static_cast<MsgType>(f[3]));
    return t;
  }
};

bool contains(const std::vector<MsgType>& v, MsgType t) {
  return std::find(v.begin(), v.end(), t) != v.end();
}

}  // namespace

TEST(DeviceLink, HandshakeThenAcceptsMotionAndAcknowledges) {
  Fixture fx;
  EXPECT_EQ(fx.link.state(), LinkState::kHandshake);
  fx.hello();
  fx.poll(0.0);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_TRUE(contains(fx.sent(), MsgType::kHelloAck));
  EXPECT_EQ(fx.link.caps().max_force, 2.0);
  for (std::uint16_t s = 1; s <= 10; ++s) fx.motion(0.001 * s, s);
  fx.poll(0.001);
  ASSERT_EQ(fx.got.size(), 10u);
  EXPECT_EQ(fx.got[9].insertion, 0.010);
  EXPECT_EQ(fx.link.stats().sequence_gaps, 0u);
}

TEST(DeviceLink, MotionBeforeHandshakeIsIgnoredAndAsksForHello) {
  Fixture fx;
  fx.motion(0.01, 0);
  fx.poll(0.0);
  EXPECT_TRUE(fx.got.empty());
  EXPECT_EQ(fx.link.stats().not_connected, 1u);
  EXPECT_TRUE(contains(fx.sent(), MsgType::kFault));
}

TEST(DeviceLink, RejectsAndCountsOutOfRangeMotion) {
  Fixture fx;
  fx.hello();
  fx.poll(0.0);
  fx.motion(0.6, 1);   // above insertion_max = 0.5
  fx.motion(-0.1, 2);  // below insertion_min = 0
  fx.motion(0.2, 3);
  fx.poll(0.001);
  ASSERT_EQ(fx.got.size(), 1u);
  EXPECT_EQ(fx.got[0].insertion, 0.2);
  EXPECT_EQ(fx.link.stats().out_of_range, 2u);
  EXPECT_EQ(fx.link.stats().frames_dropped(), 2u);
}

TEST(DeviceLink, CountsSequenceGapsAcrossTheWrap) {
  Fixture fx;
  fx.hello();
  fx.poll(0.0);
  fx.motion(0.1, 65534);
  fx.motion(0.1, 65535);
  fx.motion(0.1, 2);  // 0 and 1 lost
  fx.poll(0.001);
  EXPECT_EQ(fx.got.size(), 3u);
  EXPECT_EQ(fx.link.stats().sequence_gaps, 2u);
}

TEST(DeviceLink, WatchdogTripsAfterFiftyMillisecondsAndAFreshHelloResumes) {
  Fixture fx;
  fx.hello();
  fx.poll(0.0);
  fx.motion(0.1, 1);
  fx.poll(0.010);
  fx.poll(0.059);  // 49 ms after the last sample: still connected
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  fx.poll(0.061);  // 51 ms
  EXPECT_EQ(fx.link.state(), LinkState::kLinkLost);
  EXPECT_EQ(fx.link.stats().watchdog_trips, 1u);
  // samples without a new handshake stay ignored
  fx.motion(0.1, 2);
  fx.poll(0.070);
  EXPECT_EQ(fx.got.size(), 1u);
  EXPECT_EQ(fx.link.state(), LinkState::kLinkLost);
  fx.hello();
  fx.motion(0.2, 3);
  fx.poll(0.080);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  ASSERT_EQ(fx.got.size(), 2u);
  EXPECT_EQ(fx.got[1].insertion, 0.2);
  EXPECT_EQ(fx.link.stats().handshakes, 2u);
}

TEST(DeviceLink, SendsHeartbeatsWhenIdle) {
  Fixture fx;
  fx.poll(0.0);
  fx.poll(0.025);
  const auto t = fx.sent();
  EXPECT_EQ(std::count(t.begin(), t.end(), MsgType::kHeartbeat), 2);
}

TEST(DeviceLink, DeviceFaultDropsTheLink) {
  Fixture fx;
  fx.hello();
  fx.poll(0.0);
  std::uint8_t f[kMaxFrame];
  fx.put(f, encode_fault(Fault{static_cast<std::uint16_t>(FaultCode::kEmergencyStop), 0}, 9, f));
  fx.poll(0.001);
  EXPECT_EQ(fx.link.state(), LinkState::kLinkLost);
  EXPECT_EQ(fx.link.stats().last_fault_code, static_cast<std::uint16_t>(FaultCode::kEmergencyStop));
}
