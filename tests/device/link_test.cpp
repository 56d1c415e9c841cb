#include "angioforce/device/link.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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
  std::vector<Motion> got;    // channel 0 of every accepted sample
  std::vector<MotionV2> all;  // every accepted sample, all channels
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
    link.poll(now, [&](const MotionV2& m, std::uint16_t) {
      got.push_back(
          Motion{m.device_time_us, m.channel[0].insertion, m.channel[0].rotation, m.buttons});
      all.push_back(m);
    });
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
  EXPECT_EQ(fx.link.caps().channel[0].max_force, 2.0);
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

// ---------------------------------------------------------------------------------------------
// version 2: negotiation, N channels, fall-back to version 1 (docs/protocol.md §3)

namespace {

HelloV2 caps_v2(int n) {
  HelloV2 h;
  std::strcpy(h.name.data(), "coax");
  h.n_channels = static_cast<std::uint8_t>(n);
  for (int c = 0; c < n; ++c) {
    ChannelCaps& k = h.channel[static_cast<std::size_t>(c)];
    k.max_force = 1.0 + c;
    k.max_torque = 0.01;
    k.insertion_min = 0.0;
    k.insertion_max = 0.5;
    k.rotation_min = -10;
    k.rotation_max = 10;
  }
  return h;
}

void hello_v2(Fixture& fx, const HelloV2& h) {
  std::uint8_t f[kMaxFrame];
  fx.put(f, encode_hello_v2(h, fx.seq++, f));
}

void motion_v2(Fixture& fx, int n, double ins) {
  std::uint8_t f[kMaxFrame];
  MotionV2 m;
  m.n_channels = static_cast<std::uint8_t>(n);
  for (int c = 0; c < n; ++c) m.channel[static_cast<std::size_t>(c)] = {ins * (c + 1), -0.1 * c};
  fx.put(f, encode_motion_v2(m, fx.seq++, f));
}

// every frame the host sent, decoded
std::vector<Frame> host_frames(const Fixture& fx, std::vector<std::vector<std::uint8_t>>& keep) {
  keep.clear();
  std::vector<Frame> out;
  FrameDecoder d;
  for (const auto& b : fx.pipe->from_host)
    d.push(b.data(), b.size(), [&](const Frame& f) {
      keep.emplace_back(f.payload.begin(), f.payload.end());
      out.push_back(f);
    });
  for (std::size_t i = 0; i < out.size(); ++i) out[i].payload = keep[i];
  EXPECT_EQ(d.stats().frames_dropped(), 0u);
  return out;
}

}  // namespace

TEST(DeviceLinkV2, AThreeChannelDeviceIsAcknowledgedInVersionTwoAndStreamsEveryChannel) {
  Fixture fx;
  hello_v2(fx, caps_v2(3));
  fx.poll(0.0);
  EXPECT_EQ(fx.link.version(), kVersion2);
  EXPECT_EQ(fx.link.channels(), 3);
  EXPECT_EQ(fx.link.caps().channel[2].max_force, 3.0);
  for (int i = 1; i <= 5; ++i) motion_v2(fx, 3, 0.01 * i);
  fx.poll(0.001);
  ASSERT_EQ(fx.all.size(), 5u);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.all[4].n_channels, 3);
  EXPECT_EQ(fx.all[4].channel[2].insertion, 0.05 * 3);
  EXPECT_EQ(fx.all[4].channel[1].rotation, -0.1);
  ForceV2 cmd;
  cmd.answered_sequence = 5;
  cmd.n_channels = 3;
  cmd.channel[0] = {0.5, 0.001, 0};
  cmd.channel[1] = {1.5, 0.0, kForceClamped};
  cmd.channel[2] = {-2.5, -0.002, kForceSlewLimited};
  fx.link.send_force(cmd);
  std::vector<std::vector<std::uint8_t>> keep;
  const auto sent = host_frames(fx, keep);
  ASSERT_GE(sent.size(), 2u);
  // the ack: version 2, all three channels
  EXPECT_EQ(sent[0].type, MsgType::kHelloAck);
  EXPECT_EQ(sent[0].version, kVersion2);
  HelloAckV2 ack;
  ASSERT_TRUE(parse_hello_ack_v2(sent[0].payload, ack));
  EXPECT_EQ(ack.n_channels, 3);
  EXPECT_EQ(ack.watchdog_ms, 50);
  // the force: version 2, every channel as given
  EXPECT_EQ(sent.back().type, MsgType::kForce);
  EXPECT_EQ(sent.back().version, kVersion2);
  ForceV2 got;
  ASSERT_TRUE(parse_force_v2(sent.back().payload, got));
  ASSERT_EQ(got.n_channels, 3);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(got.channel[static_cast<std::size_t>(c)].force,
              cmd.channel[static_cast<std::size_t>(c)].force);
    EXPECT_EQ(got.channel[static_cast<std::size_t>(c)].flags,
              cmd.channel[static_cast<std::size_t>(c)].flags);
  }
}

TEST(DeviceLinkV2, AVersionOneDeviceGetsVersionOneFramesByteForByte) {
  // the same exchange as before version 2: every byte the host sends is a version 1 frame,
  // equal to what the version 1 encoders give
  Fixture fx;
  fx.poll(0.0);  // a heartbeat before any hello: version 1
  fx.hello();
  fx.poll(0.001);
  fx.motion(0.1, fx.seq++);
  fx.poll(0.002);
  ASSERT_EQ(fx.all.size(), 1u);
  EXPECT_EQ(fx.all[0].n_channels, 1);
  EXPECT_EQ(fx.link.version(), kVersion);
  EXPECT_EQ(fx.link.channels(), 1);
  ForceV2 cmd;
  cmd.n_channels = 3;  // more than the device has: only channel 0 goes out
  cmd.answered_sequence = 1;
  cmd.channel[0] = {0.25, -0.001, 0};
  cmd.channel[1] = {9.0, 9.0, 0};
  fx.link.send_force(cmd);
  ASSERT_EQ(fx.pipe->from_host.size(), 3u);  // heartbeat, ack, force
  std::uint8_t f[kMaxFrame];
  std::size_t n = encode_heartbeat(0, f);
  EXPECT_EQ(fx.pipe->from_host[0], std::vector<std::uint8_t>(f, f + n));
  n = encode_hello_ack(HelloAck{1000, 50}, 1, f);
  EXPECT_EQ(fx.pipe->from_host[1], std::vector<std::uint8_t>(f, f + n));
  n = encode_force(Force{1, 0.25, -0.001, 0}, 2, f);
  EXPECT_EQ(fx.pipe->from_host[2], std::vector<std::uint8_t>(f, f + n));
}

TEST(DeviceLinkV2, SamplesWithTheWrongChannelCountOrVersionAreRejectedWithAReason) {
  Fixture fx;
  hello_v2(fx, caps_v2(2));
  fx.poll(0.0);
  motion_v2(fx, 2, 0.01);  // connects
  motion_v2(fx, 3, 0.01);  // 3 channels on a 2-channel link
  motion_v2(fx, 1, 0.01);  // 1 channel
  fx.poll(0.001);
  EXPECT_EQ(fx.all.size(), 1u);
  EXPECT_EQ(fx.link.stats().bad_channels, 2u);
  ASSERT_NE(fx.link.stats().last_reject, nullptr);
  EXPECT_STREQ(fx.link.stats().last_reject, "motion v2: channel count differs from the hello's");
  fx.motion(0.01, fx.seq++);  // a version 1 sample on a version 2 link
  fx.poll(0.002);
  EXPECT_EQ(fx.all.size(), 1u);
  EXPECT_EQ(fx.link.stats().version_mismatch, 1u);
  EXPECT_STREQ(fx.link.stats().last_reject, "motion v1 from a device that said hello in v2");
  EXPECT_EQ(fx.link.stats().bad_payload, 3u);
  EXPECT_EQ(fx.link.stats().frames_dropped(), 3u);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);  // rejected samples only
}

TEST(DeviceLinkV2, EveryChannelIsRangeChecked) {
  Fixture fx;
  hello_v2(fx, caps_v2(3));
  fx.poll(0.0);
  motion_v2(fx, 3, 0.1);  // channel 2 at 0.3: in range
  motion_v2(fx, 3, 0.2);  // channel 2 at 0.6 > 0.5: out of range, whole sample dropped
  fx.poll(0.001);
  EXPECT_EQ(fx.all.size(), 1u);
  EXPECT_EQ(fx.link.stats().out_of_range, 1u);
}

TEST(DeviceLinkV2, HostileHellosAreNotAcknowledgedAndNameTheirProblem) {
  Fixture fx;
  HelloV2 h = caps_v2(3);
  h.channel[1].max_force = std::nan("");
  hello_v2(fx, h);
  h = caps_v2(2);
  h.channel[0].max_torque = 50.0;  // above the protocol's 10 N m
  hello_v2(fx, h);
  fx.poll(0.0);
  EXPECT_EQ(fx.link.stats().hellos, 0u);
  EXPECT_EQ(fx.link.stats().hello_acks, 0u);
  EXPECT_FALSE(fx.link.has_caps());
  EXPECT_EQ(fx.link.stats().bad_payload, 2u);
  EXPECT_STREQ(fx.link.stats().last_reject,
               "hello v2: channel 0: max_torque is not a finite number in (0, 10] N m");
  // motion from it is not accepted
  motion_v2(fx, 3, 0.01);
  fx.poll(0.001);
  EXPECT_TRUE(fx.all.empty());
  EXPECT_EQ(fx.link.stats().not_connected, 1u);
}

TEST(DeviceLinkV2, AnotherVersionOrChannelCountWhileConnectedEndsTheConnection) {
  Fixture fx;
  hello_v2(fx, caps_v2(3));
  fx.poll(0.0);
  motion_v2(fx, 3, 0.01);
  fx.poll(0.001);
  ASSERT_EQ(fx.link.state(), LinkState::kConnected);
  // the same device again (same version and count): capabilities only, as in version 1
  HelloV2 h = caps_v2(3);
  h.channel[1].max_force = 0.5;
  hello_v2(fx, h);
  fx.poll(0.002);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.link.caps().channel[1].max_force, 0.5);
  EXPECT_EQ(fx.link.stats().renegotiations, 0u);
  // a version 1 hello: another device; the connection ends, the hello is acknowledged in v1
  fx.hello();
  fx.poll(0.003);
  EXPECT_EQ(fx.link.state(), LinkState::kHandshake);
  EXPECT_EQ(fx.link.stats().renegotiations, 1u);
  EXPECT_EQ(fx.link.version(), kVersion);
  EXPECT_EQ(fx.link.channels(), 1);
  std::vector<std::vector<std::uint8_t>> keep;
  const auto sent = host_frames(fx, keep);
  EXPECT_EQ(sent.back().type, MsgType::kHelloAck);
  EXPECT_EQ(sent.back().version, kVersion);
  fx.motion(0.1, fx.seq++);
  fx.poll(0.004);
  EXPECT_EQ(fx.link.state(), LinkState::kConnected);
  EXPECT_EQ(fx.link.stats().handshakes, 2u);
}

TEST(DeviceLinkV2, OneWatchdogCoversEveryChannel) {
  Fixture fx;
  hello_v2(fx, caps_v2(3));
  fx.poll(0.0);
  motion_v2(fx, 3, 0.01);
  fx.poll(0.010);
  // heartbeats and hellos of the same device do not keep it alive
  for (double t = 0.015; t < 0.2; t += 0.005) {
    std::uint8_t f[kMaxFrame];
    fx.put(f, encode_heartbeat(fx.seq++, f, kVersion2));
    hello_v2(fx, caps_v2(3));
    fx.poll(t);
  }
  EXPECT_EQ(fx.link.state(), LinkState::kHandshake);  // tripped, then acknowledged again
  EXPECT_EQ(fx.link.stats().watchdog_trips, 1u);
  EXPECT_EQ(fx.link.stats().handshakes, 1u);
}
