// The emulator against the host link over a real pseudo-terminal and over UDP (no engine).
#include "angioforce/device/emulator.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "angioforce/device/link.hpp"

using namespace af;

namespace {

// answers every accepted sample with force = 10 * insertion until the emulator finishes
void host_loop(DeviceLink& link, std::atomic<bool>& done, std::vector<double>& inputs) {
  while (!done.load()) {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const double now = ts.tv_sec + 1e-9 * ts.tv_nsec;
    link.poll(now, [&](const proto::Motion& m, std::uint16_t seq) {
      inputs.push_back(m.insertion);
      proto::Force f;
      f.answered_sequence = seq;
      f.force = 10.0 * m.insertion;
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
