// The haptic session with the virtual device: loop order and timing statistics, equality with
// af::simulate, commands, scene switch and reset, replay, allocation freedom of the tick.
#include "angioforce/runtime/session.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "angioforce/runtime/recording.hpp"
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

TEST(HapticLoop, TwoSecondsAtOneKilohertzRunsEveryTickInOrder) {
  SessionOptions o = aft::base_options();
  o.trajectory = make_constant_speed(0.02, 2.0);
  o.duration = 2.0;
  o.record_path = aft::temp_path("loop.afrec");
  HapticSession s(o);
  s.start();
  ASSERT_TRUE(s.wait_for(20.0));
  const Recording rec = read_recording(o.record_path);
  EXPECT_TRUE(rec.complete);
  EXPECT_FALSE(rec.truncated);
  ASSERT_EQ(rec.ticks.size(), 2000u);
  EXPECT_EQ(s.records_lost(), 0u);
  for (std::size_t i = 0; i < rec.ticks.size(); ++i) {
    const TickRecord& t = rec.ticks[i];
    ASSERT_EQ(t.tick, i);
    ASSERT_TRUE(t.flags & kTickStepped) << "tick " << i;
    // engine time advances one dt per tick, without drift
    ASSERT_EQ(t.report.t, static_cast<double>(i + 1) * 1e-3);
    if (i > 0) {
      ASSERT_GT(t.wall_time, rec.ticks[i - 1].wall_time);
    }
  }
  const LoopTelemetry tel = s.telemetry();
  EXPECT_EQ(tel.ticks, 2000u);
  EXPECT_GT(tel.period_p50, 0.0);
  EXPECT_GE(tel.period_p99, tel.period_p50);
  EXPECT_GE(tel.period_max, tel.period_p999);
  EXPECT_GT(tel.compute_p50, 0.0);
  EXPECT_EQ(tel.nominal_period, 1e-3);
  // the final metrics and the sidecar
  EXPECT_TRUE(rec.metrics_json.has_value());
  EXPECT_TRUE(std::filesystem::exists(o.record_path + ".metrics.json"));
  const SessionMetrics m = s.metrics();
  EXPECT_NEAR(m.procedure_time, 2.0, 1e-9);
}

TEST(HapticLoop, VirtualTrajectoryReproducesSimulateBitForBit) {
  const Trajectory traj = make_constant_speed(0.03, 1.5);
  SessionOptions o = aft::base_options();
  o.trajectory = traj;
  o.record_path = aft::temp_path("virtual.afrec");
  o.duration = 1.5;
  HapticSession s(o);
  s.start();
  ASSERT_TRUE(s.wait_for(20.0));
  const Recording rec = read_recording(o.record_path);
  const auto ref = simulate(aft::offline_model(), traj);
  ASSERT_EQ(rec.ticks.size(), ref.size());
  bool any_contact = false;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(rec.ticks[i].report.f_fused, ref[i].f_fused) << "tick " << i;
    ASSERT_EQ(rec.ticks[i].report.f_proximal, ref[i].f_proximal) << "tick " << i;
    ASSERT_EQ(rec.ticks[i].force_command, ref[i].f_fused) << "tick " << i;
    any_contact |= ref[i].contacts > 0;
  }
  EXPECT_TRUE(any_contact) << "the test trajectory should reach the bend's wall";
  // and the replay reproduces the recording
  const ReplayResult r = replay_recording(o.record_path);
  EXPECT_EQ(r.steps, ref.size());
  EXPECT_EQ(r.mismatches, 0u);
}

TEST(HapticLoop, KeysPauseResetAndScenarioSwitchReplayExactly) {
  SessionOptions o = aft::base_options();
  o.record_path = aft::temp_path("keys.afrec");
  HapticSession s(o);
  s.start();
  UiCommand push{UiCommand::Type::kKeys};
  push.push = true;
  push.rotate_ccw = true;
  ASSERT_TRUE(s.post(push));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  Snapshot snap;
  ASSERT_TRUE(s.read_snapshot(snap));
  // 20 mm/s for ~0.3 s
  EXPECT_GT(snap.report.insertion, 0.003);
  EXPECT_LT(snap.report.insertion, 0.012);
  EXPECT_GT(snap.report.rotation, 0.1);
  ASSERT_TRUE(s.post(UiCommand{UiCommand::Type::kPause}));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(s.read_snapshot(snap));
  const double paused_at = snap.report.insertion;
  EXPECT_EQ(snap.run, RunState::kPaused);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(s.read_snapshot(snap));
  EXPECT_EQ(snap.report.insertion, paused_at);
  ASSERT_TRUE(s.post(UiCommand{UiCommand::Type::kStart}));
  // reset: a new scene generation, instrument back at the access point
  ASSERT_TRUE(s.post(UiCommand{UiCommand::Type::kReset}));
  UiCommand release{UiCommand::Type::kKeys};
  ASSERT_TRUE(s.post(release));
  for (int i = 0; i < 200 && (s.read_snapshot(snap), snap.scene_generation == 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(snap.scene_generation, 1u);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(s.read_snapshot(snap));
  EXPECT_EQ(snap.report.insertion, 0.0);
  // switch scenario
  UiCommand sw{UiCommand::Type::kScenario};
  std::strcpy(sw.scenario.data(), "straight");
  ASSERT_TRUE(s.post(sw));
  ASSERT_TRUE(s.post(push));
  for (int i = 0; i < 300 && (s.read_snapshot(snap), snap.scene_generation < 2); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(snap.scene_generation, 2u);
  EXPECT_EQ(s.scene()->scenario_name, "straight");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  s.post(UiCommand{UiCommand::Type::kStop});
  ASSERT_TRUE(s.wait_for(10.0));
  const ReplayResult r = replay_recording(o.record_path);
  EXPECT_TRUE(r.complete);
  EXPECT_GT(r.steps, 300u);
  EXPECT_EQ(r.mismatches, 0u);
  const Recording rec = read_recording(o.record_path);
  EXPECT_EQ(rec.scenes.size(), 3u);
}

// the view's imaging report lands in the metrics of its scene; a reset zeroes it and a report
// still meant for the old scene is ignored
TEST(HapticLoop, ImagingReportIsKeptForItsSceneAndClearedByReset) {
  SessionOptions o = aft::base_options();
  HapticSession s(o);
  s.start();
  auto wait_metrics = [&](auto&& done) {
    for (int i = 0; i < 300 && !done(s.metrics()); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return s.metrics();
  };
  UiCommand im{UiCommand::Type::kImaging};
  im.generation = 0;
  im.imaging.fluoro_time = 4.25;
  im.imaging.fluoro_pulses = 64;
  im.imaging.cine_runs = 1;
  im.imaging.cine_frames = 15;
  im.imaging.cine_time = 1.0;
  im.imaging.dap_proxy = 812.5;
  im.imaging.air_kerma_proxy = 3.5;
  im.imaging.contrast_volume = 12e-6;
  im.imaging.contrast_injections = 1;
  ASSERT_TRUE(s.post(im));
  SessionMetrics m = wait_metrics([](const SessionMetrics& x) { return x.imaging.fluoro_pulses; });
  EXPECT_EQ(m.imaging.fluoro_time, 4.25);
  EXPECT_EQ(m.imaging.fluoro_pulses, 64u);
  EXPECT_EQ(m.imaging.cine_frames, 15u);
  EXPECT_EQ(m.imaging.dap_proxy, 812.5);
  EXPECT_EQ(m.imaging.contrast_volume, 12e-6);
  // the latest report replaces the previous one (the page sends its totals)
  im.imaging.fluoro_pulses = 80;
  ASSERT_TRUE(s.post(im));
  m = wait_metrics([](const SessionMetrics& x) { return x.imaging.fluoro_pulses == 80; });
  EXPECT_EQ(m.imaging.fluoro_pulses, 80u);
  // a report for another scene generation changes nothing
  UiCommand other = im;
  other.generation = 7;
  other.imaging.fluoro_pulses = 999;
  ASSERT_TRUE(s.post(other));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(s.metrics().imaging.fluoro_pulses, 80u);
  // reset: a new scene, the counters start again at zero
  ASSERT_TRUE(s.post(UiCommand{UiCommand::Type::kReset}));
  Snapshot snap;
  for (int i = 0; i < 300 && (s.read_snapshot(snap), snap.scene_generation == 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(snap.scene_generation, 1u);
  m = s.metrics();
  EXPECT_EQ(m.imaging.fluoro_pulses, 0u);
  EXPECT_EQ(m.imaging.fluoro_time, 0.0);
  EXPECT_EQ(m.imaging.contrast_volume, 0.0);
  EXPECT_EQ(m.imaging.dap_proxy, 0.0);
  // the old scene's report arriving late is stale
  ASSERT_TRUE(s.post(im));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(s.metrics().imaging.fluoro_pulses, 0u);
  // the new scene's
  im.generation = 1;
  im.imaging.fluoro_pulses = 3;
  ASSERT_TRUE(s.post(im));
  m = wait_metrics([](const SessionMetrics& x) { return x.imaging.fluoro_pulses == 3; });
  EXPECT_EQ(m.imaging.fluoro_pulses, 3u);
  EXPECT_NE(format_metrics(m).find("3 pulses"), std::string::npos) << format_metrics(m);
  s.post(UiCommand{UiCommand::Type::kStop});
  ASSERT_TRUE(s.wait_for(10.0));
}

TEST(HapticLoop, TickAllocatesNothing) {
  SessionOptions o = aft::base_options();
  o.trajectory = make_constant_speed(0.03, 1.0);
  o.duration = 1.0;
  o.record_path = aft::temp_path("alloc.afrec");
  o.haptic_thread_hook = [](bool entering) { t_count_allocations = entering; };
  g_haptic_allocations = 0;
  HapticSession s(o);
  s.start();
  // commands and a reset while it runs: the swap must not allocate on the haptic thread either
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  s.post(UiCommand{UiCommand::Type::kReset});
  ASSERT_TRUE(s.wait_for(20.0));
  EXPECT_EQ(s.telemetry().ticks, 1000u);
  EXPECT_EQ(g_haptic_allocations.load(), 0u);
}

TEST(HapticLoop, EveryWaitPolicyRunsEveryTickWithoutAllocating) {
  // 300 ticks at 1 kHz per policy; the wake-up lateness is measured whenever the wait slept
  for (WaitPolicy p :
       {WaitPolicy::kSleep, WaitPolicy::kSleepSpin, WaitPolicy::kSpin, WaitPolicy::kAdaptive}) {
    SCOPED_TRACE(wait_policy_name(p));
    SessionOptions o = aft::base_options();
    o.trajectory = make_constant_speed(0.03, 0.3);
    o.duration = 0.3;
    o.wait_policy = p;
    o.haptic_thread_hook = [](bool entering) { t_count_allocations = entering; };
    g_haptic_allocations = 0;
    HapticSession s(o);
    s.start();
    ASSERT_TRUE(s.wait_for(20.0));
    const LoopTelemetry t = s.telemetry();
    EXPECT_EQ(t.ticks, 300u);
    EXPECT_EQ(g_haptic_allocations.load(), 0u);
    if (p == WaitPolicy::kSpin) {
      EXPECT_EQ(t.wake_late_max, 0.0);  // never slept
    } else {
      EXPECT_GT(t.wake_late_p50, 0.0);  // every sleep wakes after its target
    }
    if (p == WaitPolicy::kSleepSpin) {
      EXPECT_DOUBLE_EQ(t.spin_margin, 100e-6);
    }
    if (p == WaitPolicy::kAdaptive) {
      EXPECT_GE(t.spin_margin, 100e-6);
    }
  }
}

TEST(HapticLoop, APinnedSessionKeepsItsOtherThreadsOffTheHapticCpu) {
  const std::vector<int> before = allowed_cpus();
  if (before.size() < 2) GTEST_SKIP() << "needs two CPUs, has " << format_cpu_list(before);
  const int cpu = before.back();
  static std::vector<int> haptic_cpus;  // seen by the haptic thread at its first tick
  haptic_cpus.clear();
  SessionOptions o = aft::base_options();
  o.trajectory = make_constant_speed(0.03, 0.5);
  o.duration = 0.5;
  o.haptic_cpu = cpu;
  o.haptic_thread_hook = [](bool entering) {
    if (entering) haptic_cpus = allowed_cpus();
  };
  HapticSession s(o);
  s.start();
  const std::vector<int> during = allowed_cpus();  // this thread, while the session runs
  bool web_like_thread_on_it = true;               // a thread started now (as the web server's is)
  std::thread([&] {
    const auto c = allowed_cpus();
    web_like_thread_on_it = std::find(c.begin(), c.end(), cpu) != c.end();
  }).join();
  ASSERT_TRUE(s.wait_for(20.0));
  EXPECT_TRUE(s.pinned());
  EXPECT_EQ(haptic_cpus, std::vector<int>{cpu});
  EXPECT_EQ(std::find(during.begin(), during.end(), cpu), during.end());
  EXPECT_FALSE(web_like_thread_on_it);
  EXPECT_EQ(allowed_cpus(), before);  // given back at wait()
  EXPECT_NE(s.realtime_summary().find("on CPU " + std::to_string(cpu)), std::string::npos)
      << s.realtime_summary();
}

TEST(HapticLoop, TheWaitPolicyAndTheHapticCpuAreCheckedNamingTheField) {
  SessionOptions o = aft::base_options();
  o.haptic_cpu = CPU_SETSIZE - 1;
  std::string why = session_options_problem(o);
  EXPECT_NE(why.find("haptic_cpu = 1023"), std::string::npos) << why;
  EXPECT_EQ(why.find('\n'), std::string::npos);
  EXPECT_THROW(HapticSession{o}, std::invalid_argument);
  o.haptic_cpu = -2;
  why = session_options_problem(o);
  EXPECT_NE(why.find("haptic_cpu = -2"), std::string::npos) << why;
  o = aft::base_options();
  o.wait_policy = static_cast<WaitPolicy>(9);
  why = session_options_problem(o);
  EXPECT_NE(why.find("wait_policy = 9"), std::string::npos) << why;
  EXPECT_THROW(HapticSession{o}, std::invalid_argument);
}

TEST(HapticLoop, TheWarmUpIsLeftOutOfTheTimingStatistics) {
  // 500 ticks at 1 kHz: without a warm-up 499 periods are measured; with 0.2 s, the 300 ticks
  // after it less the first one (the restart's own)
  for (const double warmup : {0.0, 0.2}) {
    SCOPED_TRACE(warmup);
    SessionOptions o = aft::base_options();
    o.trajectory = make_constant_speed(0.03, 0.5);
    o.duration = 0.5;
    o.telemetry_warmup = warmup;
    HapticSession s(o);
    s.start();
    ASSERT_TRUE(s.wait_for(20.0));
    const LoopTelemetry t = s.telemetry();
    EXPECT_EQ(t.ticks, 500u);
    EXPECT_EQ(t.periods, warmup > 0 ? 299u : 499u);
  }
}

TEST(HapticLoop, RejectsBadOptionsWithAMessage) {
  SessionOptions o = aft::base_options();
  o.rate = 0;
  EXPECT_THROW(HapticSession{o}, std::invalid_argument);
  o = aft::base_options();
  o.scenario = "no-such-scenario";
  EXPECT_ANY_THROW(HapticSession{o});
  o = aft::base_options();
  o.device = "tcp:1.2.3.4";
  EXPECT_THROW(HapticSession{o}, std::invalid_argument);
}

TEST(HapticLoop, EveryNumericOptionIsCheckedNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* field;
    void (*set)(SessionOptions&, double);
    std::vector<double> bad;
  };
  const Case cases[] = {
      {"rate", [](SessionOptions& o, double v) { o.rate = v; }, {nan, inf, 9.0, 30000.0}},
      {"duration", [](SessionOptions& o, double v) { o.duration = v; }, {nan, inf, -1.0}},
      {"force_threshold", [](SessionOptions& o, double v) { o.force_threshold = v; }, {nan, -1}},
      {"key_speed", [](SessionOptions& o, double v) { o.key_speed = v; }, {nan, -0.1, 5.0}},
      {"key_rotation_speed",
       [](SessionOptions& o, double v) { o.key_rotation_speed = v; },
       {nan, inf}},
      {"spin_before_deadline",
       [](SessionOptions& o, double v) { o.spin_before_deadline = v; },
       {nan, -1e-6, 1.0}},
      {"sleep_chunk",
       [](SessionOptions& o, double v) { o.sleep_chunk = v; },
       {nan, -1e-6, 1e-6, 0.02, inf}},
      {"telemetry_warmup",
       [](SessionOptions& o, double v) { o.telemetry_warmup = v; },
       {nan, -1.0, inf}},
      {"watchdog", [](SessionOptions& o, double v) { o.watchdog = v; }, {nan, 0.0, -1.0, 100.0}},
      {"max_input_speed",
       [](SessionOptions& o, double v) { o.max_input_speed = v; },
       {nan, 0.0, -0.2}},
      {"max_input_rotation_speed",
       [](SessionOptions& o, double v) { o.max_input_rotation_speed = v; },
       {nan, 0.0, 1e9}},
      {"max_force", [](SessionOptions& o, double v) { o.safety.max_force = v; }, {nan, -1.0}},
      {"max_torque", [](SessionOptions& o, double v) { o.safety.max_torque = v; }, {nan, -1.0}},
      {"force_slew", [](SessionOptions& o, double v) { o.safety.force_slew = v; }, {nan, -5.0}},
      {"torque_slew", [](SessionOptions& o, double v) { o.safety.torque_slew = v; }, {nan, 0.0}},
      {"ramp_down_time",
       [](SessionOptions& o, double v) { o.safety.ramp_down_time = v; },
       {nan, 0.0, 10.0}},
  };
  EXPECT_EQ(session_options_problem(aft::base_options()), "");
  for (const Case& c : cases) {
    for (double v : c.bad) {
      SessionOptions o = aft::base_options();
      c.set(o, v);
      SCOPED_TRACE(std::string(c.field) + " = " + std::to_string(v));
      const std::string why = session_options_problem(o);
      EXPECT_NE(why.find(c.field), std::string::npos) << why;
      try {
        HapticSession s(o);
        ADD_FAILURE() << "accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()), why);
      }
    }
  }
  // with a device, the watchdog must outlast two samples
  SessionOptions o = aft::base_options();
  o.device = "serial:/nonexistent/angioforce-port";
  o.rate = 100.0;
  o.watchdog = 0.015;
  EXPECT_NE(session_options_problem(o).find("watchdog"), std::string::npos);
}
