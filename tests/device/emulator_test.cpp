// The emulator against the host link over a real pseudo-terminal and over UDP (no engine).
#include "angioforce/device/emulator.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <ctime>
#include <thread>

#include "angioforce/device/host_link.hpp"
#include "angioforce/device/link.hpp"

using namespace af;

namespace {

// answers every accepted sample with force = 10 * insertion until the emulator finishes
void host_loop(DeviceLink& link, std::atomic<bool>& done, std::vector<double>& inputs) {
  while (!done.load()) {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const double now = ts.tv_sec + 1e-9 * ts.tv_nsec;
    link.poll(now, [&](const proto::MotionV2& m, std::uint16_t seq) {
      inputs.push_back(m.channel[0].insertion);
      proto::Force f;
      f.answered_sequence = seq;
      f.force = 10.0 * m.channel[0].insertion;
      link.send_force(f);
    });
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

void check_run(std::unique_ptr<Transport> emu_port, std::unique_ptr<Transport> host_port) {
  EmulatorOptions o;
  o.trajectory = make_constant_speed(0.01, 0.5);
  DeviceEmulator emu(std::move(emu_port), o);
  DeviceLink link(std::move(host_port));
  std::atomic<bool> done{false};
  std::vector<double> inputs;
  std::thread host([&] { host_loop(link, done, inputs); });
  const bool ok = emu.run();
  done = true;
  host.join();
  ASSERT_TRUE(ok);
  // a version 1 device gets version 1 frames only
  EXPECT_EQ(emu.stats().version, proto::kVersion);
  EXPECT_EQ(emu.stats().frames_v2_received, 0u);
  EXPECT_GT(emu.stats().frames_v1_received, 500u);
  // 0.5 s at 1 kHz: 500 samples, each answered once, in order, with the right value
  EXPECT_EQ(emu.stats().samples_sent, 500u);
  ASSERT_EQ(inputs.size(), 500u);
  EXPECT_EQ(link.stats().sequence_gaps, 0u);
  EXPECT_EQ(link.stats().frames_dropped(), 0u);
  const auto& log = emu.force_log();
  ASSERT_EQ(log.size(), 500u);
  for (std::size_t i = 0; i < log.size(); ++i) {
    ASSERT_EQ(log[i].sample_index, static_cast<std::int64_t>(i));
    // the emulator sends traj.at((i + 1) dt), exactly as af::simulate steps
    EXPECT_EQ(inputs[i], o.trajectory.at(static_cast<double>(i + 1) * 1e-3).insertion);
    EXPECT_EQ(log[i].force, 10.0 * inputs[i]);
  }
}

}  // namespace

TEST(Emulator, PlaysOverAPseudoTerminalEverySampleAnswered) {
  std::string slave;
  auto master = open_pty_master(slave);
  check_run(std::move(master), open_serial(slave, 921600));
}

TEST(Emulator, PlaysOverUdpEverySampleAnswered) {
  auto server = open_udp_server("127.0.0.1", 0);
  const int port = udp_local_port(*server);
  ASSERT_GT(port, 0);
  check_run(std::move(server), open_udp_client("127.0.0.1", port));
}

TEST(Emulator, ParsesFaultSpecs) {
  const auto f = parse_faults("resume@2.5,stop@2.0,drop@3:10");
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].kind, EmulatorFault::Kind::kStop);
  EXPECT_EQ(f[2].count, 10);
  EXPECT_THROW(parse_faults("explode@1"), std::invalid_argument);
  EXPECT_THROW(parse_faults("stop"), std::invalid_argument);
  EXPECT_THROW(parse_faults("stop@x"), std::invalid_argument);
}

namespace {

// a host that speaks version 1 only, as hosts before version 2 did: frames of another version
// are dropped (counted), version 1 hellos acknowledged, samples answered, heartbeats sent
void v1_host_loop(Transport& port, std::atomic<bool>& done, std::uint64_t& answered,
                  std::uint64_t& dropped_v2) {
  proto::FrameDecoder d;
  std::uint16_t seq = 0;
  double last_tx = -1.0;
  std::uint8_t out[proto::kMaxFrame];
  while (!done.load()) {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const double now = ts.tv_sec + 1e-9 * ts.tv_nsec;
    std::uint8_t buf[512];
    const std::ptrdiff_t n = port.read(buf, sizeof buf);
    if (n > 0)
      d.push(buf, static_cast<std::size_t>(n), [&](const proto::Frame& f) {
        if (f.version != proto::kVersion) {
          ++dropped_v2;  // a version 1 decoder's bad_version
          return;
        }
        if (f.type == proto::MsgType::kHello) {
          port.write(out, proto::encode_hello_ack(proto::HelloAck{}, seq++, out));
          last_tx = now;
        } else if (f.type == proto::MsgType::kMotion) {
          proto::Motion m;
          if (!proto::parse_motion(f.payload, m)) return;
          port.write(
              out, proto::encode_force(proto::Force{f.sequence, m.insertion, 0.0, 0}, seq++, out));
          ++answered;
          last_tx = now;
        }
      });
    if (now - last_tx >= 0.020) {
      port.write(out, proto::encode_heartbeat(seq++, out));
      last_tx = now;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

}  // namespace

TEST(EmulatorV2, ThreeChannelsOverAPseudoTerminalEveryChannelAnswered) {
  EmulatorOptions o;
  o.version = 2;
  o.channels = 3;
  o.trajectory = make_constant_speed(0.01, 0.3);
  o.channel_trajectories = {make_constant_speed(0.02, 0.3)};  // channel 2 holds still
  o.channel_caps[1].max_force = 3.0;
  std::string slave;
  DeviceEmulator emu(open_pty_master(slave), o);
  DeviceLink link(open_serial(slave, 921600));
  std::atomic<bool> done{false};
  std::vector<proto::MotionV2> got;
  std::thread host([&] {
    while (!done.load()) {
      timespec ts;
      clock_gettime(CLOCK_MONOTONIC, &ts);
      link.poll(ts.tv_sec + 1e-9 * ts.tv_nsec, [&](const proto::MotionV2& m, std::uint16_t seq) {
        got.push_back(m);
        proto::ForceV2 f;
        f.answered_sequence = seq;
        f.n_channels = m.n_channels;
        for (int c = 0; c < m.n_channels; ++c)
          f.channel[static_cast<std::size_t>(c)].force =
              10.0 * m.channel[static_cast<std::size_t>(c)].insertion + c;
        link.send_force(f);
      });
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  });
  const bool ok = emu.run();
  done = true;
  host.join();
  ASSERT_TRUE(ok);
  EXPECT_EQ(emu.stats().version, proto::kVersion2);
  EXPECT_FALSE(emu.stats().fell_back);
  EXPECT_EQ(link.version(), proto::kVersion2);
  EXPECT_EQ(link.channels(), 3);
  EXPECT_EQ(link.caps().channel[1].max_force, 3.0);
  EXPECT_EQ(link.stats().frames_dropped(), 0u);
  ASSERT_EQ(got.size(), 300u);
  const auto& log = emu.force_log();
  ASSERT_EQ(log.size(), 300u);
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double t = static_cast<double>(i + 1) * 1e-3;
    ASSERT_EQ(got[i].n_channels, 3);
    EXPECT_EQ(got[i].channel[0].insertion, o.trajectory.at(t).insertion);
    EXPECT_EQ(got[i].channel[1].insertion, o.channel_trajectories[0].at(t).insertion);
    EXPECT_EQ(got[i].channel[2].insertion, 0.0);
    ASSERT_EQ(log[i].n_channels, 3);
    EXPECT_EQ(log[i].version, proto::kVersion2);
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(log[i].channel[static_cast<std::size_t>(c)].force,
                10.0 * got[i].channel[static_cast<std::size_t>(c)].insertion + c);
  }
}

TEST(EmulatorV2, FallsBackToVersionOneAgainstAVersionOneHost) {
  EmulatorOptions o;
  o.version = 2;
  o.channels = 2;
  o.hello_interval = 0.02;
  o.trajectory = make_constant_speed(0.01, 0.2);
  std::string slave;
  DeviceEmulator emu(open_pty_master(slave), o);
  auto port = open_serial(slave, 921600);
  std::atomic<bool> done{false};
  std::uint64_t answered = 0, dropped_v2 = 0;
  std::thread host([&] { v1_host_loop(*port, done, answered, dropped_v2); });
  const bool ok = emu.run();
  done = true;
  host.join();
  ASSERT_TRUE(ok);
  EXPECT_TRUE(emu.stats().fell_back);
  EXPECT_EQ(emu.stats().version, proto::kVersion);
  // the v2 hellos the v1 host dropped: at least the fall-back count, and nothing else
  EXPECT_GE(dropped_v2, static_cast<std::uint64_t>(o.fallback_after));
  EXPECT_EQ(emu.stats().samples_sent, 200u);
  EXPECT_EQ(answered, 200u);
  EXPECT_EQ(emu.force_log().size(), 200u);
  EXPECT_EQ(emu.stats().frames_v2_received, 0u);
}

TEST(EmulatorV2, RefusesBadOptionsWithOneLine) {
  EmulatorOptions o;
  o.trajectory = make_constant_speed(0.01, 0.1);
  o.version = 3;
  std::string slave;
  EXPECT_THROW(DeviceEmulator(open_pty_master(slave), o), std::invalid_argument);
  o.version = 2;
  o.channels = 4;
  EXPECT_THROW(DeviceEmulator(open_pty_master(slave), o), std::invalid_argument);
  o.channels = 1;
  o.channel_trajectories = {o.trajectory};
  EXPECT_THROW(DeviceEmulator(open_pty_master(slave), o), std::invalid_argument);
  EXPECT_EQ(parse_faults("channels@1:3")[0].kind, EmulatorFault::Kind::kWrongChannels);
}

// the host-driven device (host_link.hpp) with two channels speaks version 2; with one, version 1
TEST(HostLinkChannels, TwoChannelsAreNegotiatedWrittenAndCommandedOneChannelStaysVersionOne) {
  for (int n : {1, 2}) {
    HostDeviceConfig hc;
    hc.channels = n;
    HostLink host(hc);
    DeviceLink link(host.open_transport());
    host.write_motion(0, 0.1, 0.25);
    host.write_motion(1, 0.2, -0.5);  // (ignored with one channel)
    std::vector<proto::MotionV2> got;
    for (int i = 0; i < 400 && got.size() < 3; ++i) {
      timespec ts;
      clock_gettime(CLOCK_MONOTONIC, &ts);
      link.poll(ts.tv_sec + 1e-9 * ts.tv_nsec, [&](const proto::MotionV2& m, std::uint16_t seq) {
        got.push_back(m);
        proto::ForceV2 f;
        f.answered_sequence = seq;
        f.n_channels = m.n_channels;
        f.channel[0] = {1.0, 0.01, 0};
        f.channel[1] = {2.0, 0.02, proto::kForceClamped};
        link.send_force(f);
      });
      host.write_motion(0, 0.1, 0.25);  // fresh motion
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_GE(got.size(), 3u) << n << " channels";
    EXPECT_EQ(link.version(), n == 1 ? proto::kVersion : proto::kVersion2);
    EXPECT_EQ(link.channels(), n);
    EXPECT_EQ(got.back().n_channels, n);
    EXPECT_EQ(got.back().channel[0].insertion, 0.1);
    EXPECT_EQ(got.back().channel[0].rotation, 0.25);
    const HostForce f = host.read_force();
    EXPECT_EQ(f.force, 1.0);
    EXPECT_EQ(f.channel[0].force, 1.0);
    if (n == 2) {
      EXPECT_EQ(got.back().channel[1].insertion, 0.2);
      EXPECT_EQ(got.back().channel[1].rotation, -0.5);
      EXPECT_EQ(f.channel[1].force, 2.0);
      EXPECT_EQ(f.channel[1].flags, proto::kForceClamped);
    } else {
      EXPECT_EQ(f.channel[1].force, 0.0);  // a version 1 device gets channel 0 only
    }
  }
  HostDeviceConfig bad;
  bad.channels = 4;
  EXPECT_THROW(HostLink{bad}, std::invalid_argument);
}
