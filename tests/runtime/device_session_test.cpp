// The engine with the device emulator over a real pseudo-terminal and over UDP: every sample
// answered, nothing lost, forces equal to offline af::simulate; watchdog; malformed frames;
// the recorder under kill -9.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "angioforce/device/emulator.hpp"
#include "angioforce/device/link.hpp"
#include "angioforce/runtime/recording.hpp"
#include "angioforce/runtime/session.hpp"
#include "session_util.hpp"

using namespace af;

namespace {

struct RunResult {
  std::unique_ptr<DeviceEmulator> emu;
  LinkStats link;
  LoopTelemetry telemetry;
  Recording rec;
  bool emulator_ok = false;
};

// the emulator plays `traj` on `emu_port` while a session drives the engine from `device`
RunResult run_with_emulator(std::unique_ptr<Transport> emu_port, const std::string& device,
                            const Trajectory& traj, const std::string& record,
                            std::vector<EmulatorFault> faults = {}, double watchdog = 0.5,
                            const proto::Hello& caps = default_emulator_caps(),
                            const SafetyLimits& safety = aft::wide_limits()) {
  RunResult r;
  EmulatorOptions eo;
  eo.trajectory = traj;
  eo.faults = std::move(faults);
  eo.caps = caps;
  r.emu = std::make_unique<DeviceEmulator>(std::move(emu_port), eo);
  SessionOptions o = aft::base_options();
  o.safety = safety;
  o.device = device;
  o.record_path = record;
  // a shared CI machine may stall a thread for tens of ms: real-time priority where allowed
  // for both ends, and (except in the watchdog test) a watchdog that tolerates such stalls,
  // since what is tested here is that no frame is lost and the forces are exact
  o.realtime = true;
  o.watchdog = watchdog;
  HapticSession s(o);
  s.start();
  sched_param sp{};
  sp.sched_priority = 70;
  const bool emu_rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  r.emulator_ok = r.emu->run();
  if (emu_rt) {
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  }
  s.stop();
  s.wait();
  r.link = s.link_stats();
  r.telemetry = s.telemetry();
  r.rec = read_recording(record);
  return r;
}

// every sample answered once, in order, with the force of an offline simulate of `traj`
void expect_equal_to_simulate(const RunResult& r, const Trajectory& traj) {
  ASSERT_TRUE(r.emulator_ok);
  const auto ref = simulate(aft::offline_model(), traj);
  const auto& log = r.emu->force_log();
  EXPECT_EQ(r.emu->stats().samples_sent, ref.size());
  EXPECT_EQ(r.link.motion_accepted, ref.size());
  EXPECT_EQ(r.link.sequence_gaps, 0u);
  EXPECT_EQ(r.link.frames_dropped(), 0u);
  EXPECT_EQ(r.link.decoder.bytes_skipped, 0u);
  EXPECT_EQ(r.emu->stats().decoder.frames_dropped(), 0u);
  // the commands answering samples (a final zero command follows the end)
  std::vector<const ForceLogEntry*> answers;
  for (const auto& e : log)
    if (e.sample_index >= 0 && (e.flags & proto::kForceLinkLost) == 0) answers.push_back(&e);
  ASSERT_GE(answers.size(), ref.size());
  bool any_force = false;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(answers[i]->sample_index, static_cast<std::int64_t>(i));
    ASSERT_EQ(answers[i]->force, ref[i].f_fused) << "sample " << i;
    ASSERT_EQ(answers[i]->torque, ref[i].torque_proximal) << "sample " << i;
    any_force |= ref[i].f_fused != 0.0;
  }
  EXPECT_TRUE(any_force);
  // and the engine stepped exactly once per sample
  std::size_t stepped = 0;
  for (const auto& t : r.rec.ticks) stepped += (t.flags & kTickStepped) ? 1 : 0;
  EXPECT_EQ(stepped, ref.size());
}

}  // namespace

TEST(DeviceSession, PseudoTerminalFiveSecondsEverySampleAnsweredForcesEqualSimulate) {
  std::string slave;
  auto master = open_pty_master(slave);
  const Trajectory traj = make_constant_speed(0.012, 5.0);
  const RunResult r =
      run_with_emulator(std::move(master), "serial:" + slave, traj, aft::temp_path("pty.afrec"));
  expect_equal_to_simulate(r, traj);
  EXPECT_EQ(r.link.handshakes, 1u);
  EXPECT_EQ(r.link.watchdog_trips, 0u);
}

TEST(DeviceSession, UdpFiveSecondsEverySampleAnsweredForcesEqualSimulate) {
  auto server = open_udp_server("127.0.0.1", 0);
  const int port = udp_local_port(*server);
  const Trajectory traj = make_constant_speed(0.012, 5.0);
  const RunResult r = run_with_emulator(std::move(server), "udp:127.0.0.1:" + std::to_string(port),
                                        traj, aft::temp_path("udp.afrec"));
  expect_equal_to_simulate(r, traj);
}

TEST(DeviceSession, WatchdogZeroesTheForceWithinSixtyMillisecondsAndAHandshakeResumes) {
  std::string slave;
  auto master = open_pty_master(slave);
  const Trajectory traj = make_constant_speed(0.03, 2.5);
  const RunResult r = run_with_emulator(std::move(master), "serial:" + slave, traj,
                                        aft::temp_path("watchdog.afrec"),
                                        parse_faults("stop@1.5,resume@1.8"), 0.050);
  ASSERT_TRUE(r.emulator_ok);
  // the last sample before the stop, and the force then
  const auto& ticks = r.rec.ticks;
  std::size_t last = 0;
  for (std::size_t i = 0; i < ticks.size(); ++i)
    if ((ticks[i].flags & kTickStepped) && ticks[i].wall_time < ticks.back().wall_time &&
        ticks[i].report.t <= 1.5 + 1e-9)
      last = i;
  ASSERT_GT(last, 0u);
  EXPECT_GT(std::abs(ticks[last].force_command), 0.0) << "the test needs a force to ramp down";
  // commanded force 0 and link lost within 60 ms of the last sample
  bool zero_in_time = false;
  for (std::size_t i = last + 1; i < ticks.size(); ++i) {
    const double dt = ticks[i].wall_time - ticks[last].wall_time;
    if (dt > 0.060) break;
    const auto link = static_cast<LinkState>((ticks[i].flags >> 8) & 0xFF);
    if (ticks[i].force_command == 0.0 && ticks[i].torque_command == 0.0 &&
        link == LinkState::kLinkLost) {
      zero_in_time = true;
      break;
    }
  }
  EXPECT_TRUE(zero_in_time);
  EXPECT_GE(r.link.watchdog_trips, 1u);
  // the device came back: a second handshake, and answered samples after it
  EXPECT_EQ(r.link.handshakes, 2u);
  EXPECT_EQ(r.emu->stats().handshakes, 2u);
  bool resumed = false;
  for (const auto& e : r.emu->force_log())
    if (e.sample_index > 1850 && (e.flags & proto::kForceLinkLost) == 0 && e.force != 0.0)
      resumed = true;
  EXPECT_TRUE(resumed);
  // the device moved 9 mm while away: the engine's input catches up at <= 0.2 m/s
  double prev = 0.0, largest = 0.0;
  for (const auto& t : ticks)
    if (t.flags & kTickStepped) {
      largest = std::max(largest, std::abs(t.insertion - prev));
      prev = t.insertion;
    }
  EXPECT_LE(largest, 0.2e-3 * (1 + 1e-12));
  EXPECT_GT(largest, 0.03e-3 * 1.5) << "the catch-up should have been needed";
  // the device saw the ramp: the last command before the resume is zero
  double last_before_resume = -1.0;
  for (const auto& e : r.emu->force_log())
    if (e.t < r.emu->force_log().front().t + 1.75) last_before_resume = e.force;
  EXPECT_EQ(last_before_resume, 0.0);
}

TEST(DeviceSession, MalformedFramesAreDroppedAndCountedWhileTheLoopKeepsItsRate) {
  std::string slave;
  auto master = open_pty_master(slave);
  const Trajectory traj = make_constant_speed(0.01, 1.5);
  const RunResult r = run_with_emulator(
      std::move(master), "serial:" + slave, traj, aft::temp_path("faults.afrec"),
      parse_faults("garbage@0.2:3,crc@0.4,version@0.5,truncate@0.6,range@0.7,drop@0.8:5"));
  ASSERT_TRUE(r.emulator_ok);
  const auto& d = r.link.decoder;
  EXPECT_GE(d.bad_crc, 2u);  // the damaged CRC and the truncated frame (garbage may add more)
  EXPECT_EQ(d.bad_version, 1u);
  EXPECT_EQ(r.link.out_of_range, 1u);
  EXPECT_GE(d.bytes_skipped, 100u);
  EXPECT_GE(r.link.sequence_gaps, 5u + 3u);  // dropped + damaged frames never arrived intact
  // every intact sample was answered, the link never went down
  EXPECT_EQ(r.link.motion_accepted, r.emu->stats().samples_sent);
  EXPECT_EQ(r.emu->stats().samples_sent + r.emu->stats().samples_faulted, 1500u);
  EXPECT_EQ(r.link.handshakes, 1u);
  EXPECT_EQ(r.link.watchdog_trips, 0u);
  EXPECT_GE(r.telemetry.ticks, r.link.motion_accepted);
}

TEST(Recorder, KillNineLeavesAFileThatReplaysUpToTheLastCompleteTick) {
  const std::string path = aft::temp_path("killed.afrec");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // the child: a long session, killed from outside
    try {
      SessionOptions o = aft::base_options();
      o.trajectory = make_constant_speed(0.01, 30.0);
      o.record_path = path;
      HapticSession s(o);
      s.start();
      s.wait_for(60.0);
    } catch (...) {
    }
    _exit(0);
  }
  // kill it once it has recorded over 500 ticks (about 0.5 s of a session; slower under a
  // sanitizer or on a loaded machine, hence polled, for at most 30 s)
  for (int i = 0; i < 300; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    try {
      if (std::filesystem::exists(path) && replay_recording(path).steps > 500u) break;
    } catch (const std::exception&) {
      // the header is not written yet
    }
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const ReplayResult r = replay_recording(path);
  EXPECT_FALSE(r.complete);
  EXPECT_GT(r.steps, 500u);
  EXPECT_EQ(r.mismatches, 0u);
  // cut the file in the middle of a record: still readable up to the record before
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 37);
  const ReplayResult cut = replay_recording(path);
  EXPECT_TRUE(cut.truncated);
  EXPECT_EQ(cut.mismatches, 0u);
  EXPECT_GE(cut.steps + 1, r.steps);
}

// ---------------------------------------------------------------------------------------------
// safety end to end: what the device receives

namespace {

// the reported case: the engine pushes ~0.4 N into a device that declared 0.02 N, with our own
// limits as wide as they may be set; every command the device receives is finite and within
// what it declared, and the clamp acted
TEST(DeviceSession, TheDevicesDeclaredLimitBindsWhateverTheOptions) {
  std::string slave;
  auto master = open_pty_master(slave);
  proto::Hello caps = default_emulator_caps();
  caps.max_force = 0.02;
  caps.max_torque = 1e-4;
  const Trajectory traj = make_constant_speed(0.03, 2.0);
  const RunResult r = run_with_emulator(std::move(master), "serial:" + slave, traj,
                                        aft::temp_path("device-limit.afrec"), {}, 0.5, caps);
  ASSERT_TRUE(r.emulator_ok);
  ASSERT_GT(r.emu->force_log().size(), 1000u);
  bool clamped = false;
  double largest = 0.0;
  for (const auto& e : r.emu->force_log()) {
    ASSERT_TRUE(std::isfinite(e.force) && std::isfinite(e.torque));
    ASSERT_LE(std::abs(e.force), 0.02);
    ASSERT_LE(std::abs(e.torque), 1e-4);
    clamped |= (e.flags & proto::kForceClamped) != 0;
    largest = std::max(largest, std::abs(e.force));
  }
  EXPECT_TRUE(clamped) << "the engine force must exceed the device's limit for this test";
  EXPECT_EQ(largest, 0.02);
  // the recording says which clamp was in effect
  for (const auto& t : r.rec.ticks)
    if (t.flags & kTickStepped) {
      EXPECT_EQ(t.max_force, 0.02);
    }
}

TEST(DeviceSession, InvalidSafetyOptionsAreRefusedBeforeTheDeviceIsOpened) {
  // the reported cases; the device path does not exist, so reaching it would be another error
  struct Case {
    double max_force, max_torque, slew;
    const char* field;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Case& c : {Case{5, 0.05, nan, "force_slew"}, Case{5, 0.05, -5, "force_slew"},
                        Case{-1, 0.05, 200, "max_force"}, Case{5, -1, 200, "max_torque"},
                        Case{nan, 0.05, 200, "max_force"}}) {
    SessionOptions o = aft::base_options();
    o.device = "serial:/nonexistent/angioforce-test-port";
    o.safety.max_force = c.max_force;
    o.safety.max_torque = c.max_torque;
    o.safety.force_slew = c.slew;
    try {
      HapticSession s(o);
      ADD_FAILURE() << "accepted " << c.field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
  }
}

// a device whose motion stops while it keeps sending hellos every 1 ms or 40 ms: the watchdog
// trips 50 ms after the last sample all the same, the force the device receives ramps to zero
// (link-lost frames) and stays there, and the spam is no new connection
class DeviceHelloSpam : public ::testing::TestWithParam<int> {};

TEST_P(DeviceHelloSpam, MotionSilenceTripsTheWatchdogAndTheDeviceIsSentZero) {
  const int every_ms = GetParam();
  std::string slave;
  auto master = open_pty_master(slave);
  const Trajectory traj = make_constant_speed(0.03, 2.5);
  const RunResult r = run_with_emulator(
      std::move(master), "serial:" + slave, traj, aft::temp_path("hellospam.afrec"),
      parse_faults("hellospam@1.5:" + std::to_string(every_ms)), 0.050);
  ASSERT_TRUE(r.emulator_ok);
  EXPECT_EQ(r.link.watchdog_trips, 1u);
  EXPECT_EQ(r.link.handshakes, 1u);
  // (the spam runs from 1.5 s through the end and the 0.2 s tail: ~1.2 s; acks at most every
  // 20 ms after the trip)
  EXPECT_GE(r.link.hellos, 1u + 500u / static_cast<unsigned>(every_ms));
  EXPECT_LE(r.link.hello_acks, 1u + 1300u / static_cast<unsigned>(std::max(every_ms, 20)) + 2u);
  // host side: link lost and command zero within 60 ms of the last stepped tick
  const auto& ticks = r.rec.ticks;
  std::size_t last = 0;
  for (std::size_t i = 0; i < ticks.size(); ++i)
    if (ticks[i].flags & kTickStepped) last = i;
  ASSERT_GT(last, 0u);
  ASSERT_GT(std::abs(ticks[last].force_command), 0.0) << "the test needs a force to ramp down";
  bool zero_in_time = false;
  for (std::size_t i = last + 1; i < ticks.size(); ++i) {
    if (ticks[i].wall_time - ticks[last].wall_time > 0.060) break;
    const auto link = static_cast<LinkState>((ticks[i].flags >> 8) & 0xFF);
    if (ticks[i].force_command == 0.0 && link != LinkState::kConnected) {
      zero_in_time = true;
      break;
    }
  }
  EXPECT_TRUE(zero_in_time);
  // device side: after its last answered sample it got link-lost frames down to zero, the
  // zero again while the spam went on, and never a non-zero force after the first zero
  const auto& log = r.emu->force_log();
  std::size_t last_answer = 0;
  for (std::size_t i = 0; i < log.size(); ++i)
    if ((log[i].flags & proto::kForceLinkLost) == 0) last_answer = i;
  bool seen_zero = false;
  int zeros = 0;
  for (std::size_t i = last_answer + 1; i < log.size(); ++i) {
    EXPECT_TRUE(log[i].flags & proto::kForceLinkLost);
    if (seen_zero) {
      EXPECT_EQ(log[i].force, 0.0) << "entry " << i;
    }
    if (log[i].force == 0.0) {
      seen_zero = true;
      ++zeros;
    }
  }
  EXPECT_TRUE(seen_zero);
  EXPECT_GE(zeros, 20) << "the zero command is repeated every 20 ms while the link is down";
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log.back().force, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Intervals, DeviceHelloSpam, ::testing::Values(1, 40));

// a device whose frame counter got stuck: its repeated numbers are repeats, not 65535 lost
// frames each, and a stuck device is motion silence (the watchdog trips)
TEST(DeviceSession, RepeatedSequenceNumbersAreCountedAsRepeatsNotGaps) {
  std::string slave;
  auto master = open_pty_master(slave);
  const Trajectory traj = make_constant_speed(0.01, 1.5);
  const RunResult r =
      run_with_emulator(std::move(master), "serial:" + slave, traj,
                        aft::temp_path("repeatseq.afrec"), parse_faults("repeatseq@1.0"), 0.050);
  ASSERT_TRUE(r.emulator_ok);
  EXPECT_EQ(r.link.sequence_gaps, 0u);
  EXPECT_GE(r.link.sequence_repeats, 400u);  // ~500 repeated frames
  EXPECT_EQ(r.link.watchdog_trips, 1u);
}

}  // namespace
