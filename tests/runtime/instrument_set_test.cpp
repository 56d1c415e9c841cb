// The haptic runtime with an instrument set (a catheter over a guidewire, docs/runtime.md
// "Instrument sets"): the coaxial step on the haptic thread, each instrument from its own device
// channel (bit for bit the offline coaxial af::simulate), every channel within its declared
// limits, a one-channel device driving the chosen instrument, the keys and their switching, and
// a tick that allocates nothing.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <new>
#include <thread>

#include "angioforce/device/emulator.hpp"
#include "angioforce/device/link.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/session.hpp"
#include "angioforce/sim/coaxial.hpp"
#include "session_util.hpp"

using namespace af;

// malloc/free behind the replaced operator new/delete (GCC cannot see that they pair)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// ---- allocation counting on the haptic thread (operator new replaced for this test binary)
namespace {
thread_local bool t_count_allocations = false;
std::atomic<std::uint64_t> g_haptic_allocations{0};
}  // namespace
void* operator new(std::size_t n) {
  if (t_count_allocations) g_haptic_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

// the shipped catheter-over-wire scenario, coarse enough for tests
const std::string kSetScenario =
    std::string(AF_SOURCE_DIR) + "/scenarios/arch-cobra-over-wire.json";
std::vector<std::string> set_overrides() {
  return {"instruments.0.n_nodes=60", "instruments.1.n_nodes=60"};
}

SessionOptions set_options() {
  SessionOptions o = aft::base_options();
  o.scenario = kSetScenario;
  o.overrides = set_overrides();
  return o;
}

// the same set as the session builds (dt = 1/rate)
CoaxialModel offline_set(double rate = 1000.0) {
  Scenario sc = load_scenario(kSetScenario, set_overrides());
  sc.spec.dt = 1.0 / rate;
  return build_coaxial_model(make_coaxial_spec(sc.spec, sc.instruments, sc.coaxial));
}

Snapshot snapshot_after(HapticSession& s, double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  Snapshot snap;
  EXPECT_TRUE(s.read_snapshot(snap));
  return snap;
}

struct DeviceRun {
  std::unique_ptr<DeviceEmulator> emu;
  LinkStats link;
  Snapshot last;
  bool ok = false;
};

DeviceRun run_device(EmulatorOptions eo, const SafetyLimits& safety, double watchdog = 0.5) {
  std::string slave;
  auto master = open_pty_master(slave);
  DeviceRun r;
  r.emu = std::make_unique<DeviceEmulator>(std::move(master), std::move(eo));
  SessionOptions o = set_options();
  o.safety = safety;
  o.device = "serial:" + slave;
  o.realtime = true;
  o.watchdog = watchdog;
  HapticSession s(o);
  s.start();
  sched_param sp{};
  sp.sched_priority = 70;
  const bool rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  r.ok = r.emu->run();
  if (rt) {
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  }
  s.read_snapshot(r.last);
  s.stop();
  s.wait();
  r.link = s.link_stats();
  return r;
}

}  // namespace

TEST(InstrumentSet, TheSnapshotCarriesEveryInstrumentAndTheKeysMoveOnlyTheDrivenOne) {
  SessionOptions o = set_options();
  o.key_speed = 0.05;  // [m/s]
  HapticSession s(o);
  ASSERT_EQ(s.scene()->instruments.size(), 2u);
  EXPECT_TRUE(s.scene()->instruments[0].catheter);   // the 5 F Cobra
  EXPECT_FALSE(s.scene()->instruments[1].catheter);  // the 0.035" wire
  s.start();
  // the innermost instrument (the wire) is driven first
  UiCommand push{UiCommand::Type::kKeys};
  push.push = true;
  ASSERT_TRUE(s.post(push));
  Snapshot a = snapshot_after(s, 0.4);
  ASSERT_EQ(a.n_instruments, 2);
  EXPECT_EQ(a.driven, 1);
  EXPECT_EQ(a.instruments[0].n_nodes, 60);
  EXPECT_EQ(a.instruments[1].n_nodes, 60);
  EXPECT_EQ(a.instruments[1].first_node, 60);
  EXPECT_EQ(a.n_nodes, 120);
  EXPECT_EQ(a.instruments[0].report.insertion, 0.0);  // the catheter held still
  EXPECT_GT(a.instruments[1].report.insertion, 0.005);
  EXPECT_EQ(a.report.insertion, a.instruments[1].report.insertion);  // top level: the driven
  // the wire's nodes in the snapshot are its state's: its tip is the last of them
  const auto& tip = a.x[static_cast<std::size_t>(a.instruments[1].first_node + 59)];
  EXPECT_NEAR(tip[0], a.instruments[1].report.p_tip.x(), 1e-6);
  EXPECT_NEAR(tip[2], a.instruments[1].report.p_tip.z(), 1e-6);

  // "1": the catheter; the wire stays where it is
  UiCommand pick{UiCommand::Type::kInstrument};
  pick.instrument = 0;
  ASSERT_TRUE(s.post(pick));
  Snapshot b0 = snapshot_after(s, 0.05);
  Snapshot b = snapshot_after(s, 0.4);
  EXPECT_EQ(b.driven, 0);
  EXPECT_GT(b.instruments[0].report.insertion, b0.instruments[0].report.insertion + 0.005);
  EXPECT_EQ(b.instruments[1].report.insertion, b0.instruments[1].report.insertion);
  // an index the set does not have is ignored
  pick.instrument = 2;
  ASSERT_TRUE(s.post(pick));
  Snapshot c = snapshot_after(s, 0.05);
  EXPECT_EQ(c.driven, 0);
  for (const Snapshot* x : {&a, &b, &c})
    for (int k = 0; k < 2; ++k) {
      EXPECT_TRUE(std::isfinite(x->instruments[static_cast<std::size_t>(k)].force_command));
      EXPECT_LE(std::abs(x->instruments[static_cast<std::size_t>(k)].force_command),
                o.safety.max_force);
    }
  s.stop();
  s.wait();
}

TEST(InstrumentSet, OneTrajectoryPerInstrumentEqualsTheOfflineSetSimulateAndAllocatesNothing) {
  SessionOptions o = set_options();
  o.trajectories = {make_constant_speed(0.02, 0.8), make_constant_speed(0.03, 0.8)};
  o.duration = 0.8;
  o.haptic_thread_hook = [](bool entering) { t_count_allocations = entering; };
  g_haptic_allocations = 0;
  HapticSession s(o);
  s.start();
  // a key switch while it runs: no allocation either
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  UiCommand pick{UiCommand::Type::kInstrument};
  pick.instrument = 0;
  s.post(pick);
  ASSERT_TRUE(s.wait_for(30.0));
  EXPECT_EQ(g_haptic_allocations.load(), 0u);
  EXPECT_EQ(s.telemetry().ticks, 800u);
  Snapshot last;
  ASSERT_TRUE(s.read_snapshot(last));
  const auto ref = simulate(offline_set(), o.trajectories);
  ASSERT_EQ(ref.size(), 800u);
  for (int k = 0; k < 2; ++k) {
    const auto i = static_cast<std::size_t>(k);
    EXPECT_EQ(last.instruments[i].report.f_fused, ref.back().instrument[i].f_fused) << k;
    EXPECT_EQ(last.instruments[i].report.insertion, ref.back().instrument[i].insertion) << k;
    EXPECT_EQ(last.instruments[i].report.p_tip, ref.back().instrument[i].p_tip) << k;
  }
}

TEST(InstrumentSet, TwoDeviceChannelsDriveTheSetBitForBitAndTheThirdIsCommandedZero) {
  EmulatorOptions eo;
  eo.version = 2;
  eo.channels = 3;
  eo.trajectory = make_constant_speed(0.06, 1.0);              // the catheter
  eo.channel_trajectories = {make_constant_speed(0.08, 1.0),   // the wire
                             make_constant_speed(0.01, 1.0)};  // no instrument
  const DeviceRun r = run_device(eo, aft::wide_limits());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.link.channels, 3);
  EXPECT_EQ(r.link.frames_dropped(), 0u);
  const auto ref = simulate(offline_set(), {eo.trajectory, eo.channel_trajectories[0]});
  EXPECT_EQ(r.link.motion_accepted, ref.size());
  std::vector<const ForceLogEntry*> answers;
  for (const auto& e : r.emu->force_log()) {
    ASSERT_EQ(e.n_channels, 3);
    ASSERT_EQ(e.channel[2].force, 0.0);
    ASSERT_EQ(e.channel[2].torque, 0.0);
    if (e.sample_index >= 0 && (e.flags & proto::kForceLinkLost) == 0) answers.push_back(&e);
  }
  ASSERT_GE(answers.size(), ref.size());
  bool wire = false, catheter = false;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(answers[i]->sample_index, static_cast<std::int64_t>(i));
    for (int k = 0; k < 2; ++k) {
      const auto c = static_cast<std::size_t>(k);
      ASSERT_EQ(answers[i]->channel[c].force, ref[i].instrument[c].f_fused) << i << " " << k;
      ASSERT_EQ(answers[i]->channel[c].torque, ref[i].instrument[c].torque_proximal) << i;
    }
    catheter |= ref[i].instrument[0].f_fused != 0.0;
    wire |= ref[i].instrument[1].f_fused != 0.0;
  }
  EXPECT_TRUE(catheter);
  EXPECT_TRUE(wire);
}

TEST(InstrumentSet, EachChannelsDeclaredLimitBindsTheSetsForcesAndNeverNaN) {
  EmulatorOptions eo;
  eo.version = 2;
  eo.channels = 2;
  eo.channel_caps[0].max_force = 0.03;  // [N] far below the engine's forces: the clamp acts
  eo.channel_caps[0].max_torque = 1e-4;
  eo.channel_caps[1].max_force = 0.01;
  eo.channel_caps[1].max_torque = 1e-5;
  // the catheter ahead of the wire, so that both resist the hand (a wire pushed ahead of the
  // catheter drags the catheter forward, and the hand command of an assisting force is small)
  eo.trajectory = make_constant_speed(0.05, 1.5);
  eo.channel_trajectories = {make_constant_speed(0.03, 1.5)};
  eo.faults = parse_faults("stop@0.9,resume@1.1");
  const DeviceRun r = run_device(eo, aft::wide_limits(), 0.05);
  ASSERT_TRUE(r.ok);
  EXPECT_GE(r.link.watchdog_trips, 1u);
  std::array<bool, 2> clamped{};
  for (const auto& e : r.emu->force_log()) {
    for (int c = 0; c < 2; ++c) {
      const auto i = static_cast<std::size_t>(c);
      ASSERT_TRUE(std::isfinite(e.channel[i].force) && std::isfinite(e.channel[i].torque));
      ASSERT_LE(std::abs(e.channel[i].force), eo.channel_caps[i].max_force);
      ASSERT_LE(std::abs(e.channel[i].torque), eo.channel_caps[i].max_torque);
      clamped[i] = clamped[i] || (e.channel[i].flags & proto::kForceClamped) != 0;
    }
  }
  EXPECT_TRUE(clamped[0]);
  EXPECT_TRUE(clamped[1]);
  EXPECT_EQ(r.emu->force_log().back().channel[0].force, 0.0);
  EXPECT_EQ(r.emu->force_log().back().channel[1].force, 0.0);
}

TEST(InstrumentSet, AVersionOneDeviceDrivesTheDrivenInstrumentAndTheOthersHold) {
  EmulatorOptions eo;  // version 1: one channel
  eo.trajectory = make_constant_speed(0.03, 1.0);
  const DeviceRun r = run_device(eo, aft::wide_limits());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.link.version, proto::kVersion);
  ASSERT_EQ(r.last.n_instruments, 2);
  EXPECT_EQ(r.last.driven, 1);                             // the wire, chosen by default
  EXPECT_EQ(r.last.instruments[0].report.insertion, 0.0);  // the catheter held
  // the clutch closed at the first sample (device and wire both at ~0): the wire follows
  EXPECT_NEAR(r.last.instruments[1].report.insertion, 0.03, 1e-4);
  // channel 0 carries the wire's force
  EXPECT_EQ(r.last.instruments[0].force_command, 0.0);
  EXPECT_EQ(r.last.force_command, r.last.instruments[1].force_command);
  bool any = false;
  for (const auto& e : r.emu->force_log()) {
    ASSERT_TRUE(std::isfinite(e.force));
    any |= e.force != 0.0;
  }
  EXPECT_TRUE(any);
}
