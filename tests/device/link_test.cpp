#include "angioforce/device/link.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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
  // acknowledged; connected from the first sample on
  EXPECT_EQ(fx.link.state(), LinkState::kHandshake);
  EXPECT_TRUE(contains(fx.sent(), MsgType::kHelloAck));
  EXPECT_EQ(fx.link.caps().max_force, 2.0);
  EXPECT_EQ(fx.link.stats().handshakes, 0u);
  for (std::uint16_t s = 1; s <= 10; ++s) fx.motion(0.001 * s, s);
  fx.poll(0.001);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.link.stats().handshakes, 1u);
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
  fx.seq = 65533;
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

namespace {

std::size_t count_type(const std::vector<MsgType>& v, MsgType t) {
  return static_cast<std::size_t>(std::count(v.begin(), v.end(), t));
}

// connected and streaming: hello at t = 0, samples 1..n at 1 kHz; returns the next time [s]
double stream(Fixture& fx, int n) {
  fx.hello();
  fx.poll(0.0);
  for (int i = 1; i <= n; ++i) {
    fx.motion(0.001 * i, fx.seq++);
    fx.poll(0.001 * i);
  }
  return 0.001 * n;
}

}  // namespace

// a device whose motion stopped but whose firmware keeps saying hello, at 1 ms and at 40 ms:
// the watchdog trips 50 ms after the last sample all the same, the hellos are no new
// connection, and the host does not acknowledge every one of them
class HelloSpam : public ::testing::TestWithParam<double> {};

TEST_P(HelloSpam, MotionSilenceTripsTheWatchdogWhateverElseArrives) {
  const double interval = GetParam();  // [s] between hellos
  Fixture fx;
  const double t_last = stream(fx, 20);
  ASSERT_EQ(fx.link.state(), LinkState::kConnected);
  const std::size_t acks_before = count_type(fx.sent(), MsgType::kHelloAck);
  int hellos = 0;
  double trip_time = -1.0;
  for (double t = t_last + interval; t < t_last + 2.0; t += interval) {
    fx.hello();
    ++hellos;
    fx.poll(t);
    if (trip_time < 0 && fx.link.state() != LinkState::kConnected) trip_time = t;
  }
  // tripped in the first poll more than 50 ms after the last sample (within one interval)
  ASSERT_GT(trip_time, 0.0);
  EXPECT_GT(trip_time - t_last, 0.050);
  EXPECT_LE(trip_time - t_last, 0.050 + interval + 1e-9);
  EXPECT_EQ(fx.link.stats().watchdog_trips, 1u);
  // still one connection, every hello counted as a hello
  EXPECT_EQ(fx.link.stats().handshakes, 1u);
  EXPECT_EQ(fx.link.stats().hellos, static_cast<std::uint64_t>(hellos) + 1);
  EXPECT_NE(fx.link.state(), LinkState::kConnected);
  // no ack while connected; afterwards at most one per 20 ms (hello_ack_interval)
  const std::size_t acks = count_type(fx.sent(), MsgType::kHelloAck) - acks_before;
  EXPECT_LE(static_cast<double>(acks), 2.0 / std::max(interval, 0.020) + 1.0);
  EXPECT_GE(acks, 1u);  // a device that really restarted gets its ack
  EXPECT_TRUE(fx.got.size() == 20u);
}

INSTANTIATE_TEST_SUITE_P(Intervals, HelloSpam, ::testing::Values(0.001, 0.040));

TEST(DeviceLink, AHelloWhileStreamingIsNoNewConnectionAndIsNotAcknowledged) {
  Fixture fx;
  double t = stream(fx, 5);
  const std::size_t acks = count_type(fx.sent(), MsgType::kHelloAck);
  for (int i = 0; i < 200; ++i) {
    t += 0.001;
    fx.hello();
    fx.motion(0.01, fx.seq++);
    fx.poll(t);
  }
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.link.stats().handshakes, 1u);
  EXPECT_EQ(count_type(fx.sent(), MsgType::kHelloAck), acks);
  EXPECT_EQ(fx.got.size(), 205u);
  EXPECT_EQ(fx.link.stats().sequence_gaps, 0u);  // the hellos' numbers are accounted for
}

TEST(DeviceLink, AnAcknowledgedDeviceIsConnectedByItsFirstSampleOnly) {
  Fixture fx;
  fx.hello();
  fx.poll(0.0);
  // no sample: no connection, and no watchdog to trip either
  fx.poll(0.5);
  EXPECT_EQ(fx.link.state(), LinkState::kHandshake);
  EXPECT_EQ(fx.link.stats().handshakes, 0u);
  EXPECT_EQ(fx.link.stats().watchdog_trips, 0u);
  fx.motion(0.1, fx.seq++);
  fx.poll(0.501);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.link.stats().handshakes, 1u);
  fx.poll(0.540);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);  // 39 ms after the sample
  fx.poll(0.552);
  EXPECT_EQ(fx.link.state(), LinkState::kLinkLost);
}

TEST(DeviceLink, RepeatedSequenceNumbersAreRepeatsNotGapsAndDoNotFeedTheWatchdog) {
  Fixture fx;
  double t = stream(fx, 3);
  // a stuck counter: 1000 frames with the same number as the last good one
  const std::uint16_t stuck = static_cast<std::uint16_t>(fx.seq - 1);
  for (int i = 0; i < 1000; ++i) {
    t += 0.001;
    fx.motion(0.5, stuck);
    fx.poll(t);
  }
  EXPECT_EQ(fx.link.stats().sequence_gaps, 0u);
  EXPECT_EQ(fx.link.stats().sequence_repeats, 1000u);
  EXPECT_EQ(fx.got.size(), 3u);  // repeats are not new samples
  EXPECT_EQ(fx.link.stats().watchdog_trips, 1u);
  // dropped while connected (the first ~50 ms), ignored as unconnected afterwards
  EXPECT_EQ(fx.link.stats().motion_repeated + fx.link.stats().not_connected, 1000u);
  EXPECT_GE(fx.link.stats().motion_repeated, 49u);
  EXPECT_EQ(fx.link.stats().frames_dropped(), fx.link.stats().motion_repeated);
}

TEST(DeviceLink, SequenceNumbersAcrossTheWrapGapsRepeatsAndStaleFrames) {
  Fixture fx;
  fx.seq = 65530;
  fx.hello();  // sequence 65530
  fx.poll(0.0);
  fx.motion(0.1, 65534);  // 65531..65533 lost after the hello
  fx.motion(0.1, 65535);
  fx.motion(0.1, 0);  // wraps: next
  fx.motion(0.1, 3);  // 1 and 2 lost
  fx.motion(0.1, 2);  // late (reordered): stale, dropped
  fx.motion(0.1, 3);  // the previous number again: a repeat, dropped
  fx.motion(0.1, 4);
  fx.poll(0.001);
  EXPECT_EQ(fx.link.stats().sequence_gaps, 3u + 2u);
  EXPECT_EQ(fx.link.stats().sequence_stale, 1u);
  EXPECT_EQ(fx.link.stats().sequence_repeats, 1u);
  EXPECT_EQ(fx.got.size(), 5u);
}

TEST(DeviceLink, EveryDeviceFrameTakesASequenceNumber) {
  Fixture fx;
  stream(fx, 2);  // hello 0, samples 1 2
  std::uint8_t f[kMaxFrame];
  fx.put(f, encode_heartbeat(fx.seq++, f));
  fx.motion(0.1, fx.seq++);
  fx.poll(0.003);
  EXPECT_EQ(fx.link.stats().sequence_gaps, 0u);
  EXPECT_EQ(fx.got.size(), 3u);
}
