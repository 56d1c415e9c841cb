// Runtime benchmarks (docs/runtime.md): end-to-end latency over a pseudo-terminal (motion
// sample written by the emulator -> force command read by it); the wake-up lateness of
// clock_nanosleep(TIMER_ABSTIME) for sleeps of 50 us to 1 ms (what a wait policy's spin margin
// must cover); and the loop's period error at 1 kHz and 4 kHz on `aortic-arch` for each wait
// policy, pinned or not, with and without a snapshot reader thread; and the gaps a thread that
// does nothing but read the clock sees (what no wait policy can remove).
// Each benchmark is one timed measurement; the numbers are the counters. A subset:
//   bench_runtime --benchmark_filter=LoopJitter/rate:1000/reader:0
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "angioforce/device/emulator.hpp"
#include "angioforce/device/link.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/rt_thread.hpp"
#include "angioforce/runtime/session.hpp"

using namespace af;

namespace {

constexpr double kSeconds = 4.0;  // of session per measurement

Trajectory arch_trajectory(double seconds) {
  // the scenario's own push if it has one, else 20 mm/s
  const Scenario sc = load_scenario("aortic-arch");
  if (sc.trajectory && sc.trajectory->duration() >= seconds) return *sc.trajectory;
  return make_constant_speed(0.02, seconds);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

void BM_PtyLatency(benchmark::State& state) {
  for (auto _ : state) {
    std::string slave;
    auto master = open_pty_master(slave);
    EmulatorOptions eo;
    eo.trajectory = make_constant_speed(0.02, kSeconds);
    // stop listening 20 ms after the last sample, before the host's 50 ms watchdog would trip
    // on the end of the motion (a trip counted here is a stall during the motion)
    eo.tail = 0.02;
    DeviceEmulator emu(std::move(master), eo);
    SessionOptions o;
    o.scenario = "aortic-arch";
    o.device = "serial:" + slave;
    HapticSession s(o);
    s.start();
    // the emulator stands for firmware with its own timer: real-time priority when allowed,
    // one below the haptic thread's
    sched_param sp{};
    sp.sched_priority = 70;
    const bool emu_rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    emu.run();
    const double trips = static_cast<double>(s.link_stats().watchdog_trips);
    s.stop();
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    state.counters["emulator_rt"] = emu_rt ? 1 : 0;
    state.counters["watchdog_trips"] = trips;
    s.wait();
    std::vector<double> lat;
    for (const auto& e : emu.force_log())
      if (e.sample_index >= 0 && std::isfinite(e.latency)) lat.push_back(e.latency);
    state.counters["latency_p50_us"] = quantile(lat, 0.5) * 1e6;
    state.counters["latency_p99_us"] = quantile(lat, 0.99) * 1e6;
    state.counters["latency_p999_us"] = quantile(lat, 0.999) * 1e6;
    state.counters["latency_max_us"] = quantile(lat, 1.0) * 1e6;
    state.counters["samples"] = static_cast<double>(lat.size());
    const LoopTelemetry t = s.telemetry();
    state.counters["compute_p99_us"] = t.compute_p99 * 1e6;
  }
}

// clock_nanosleep(TIMER_ABSTIME) on a grid of `sleep_us`, as the haptic thread sleeps:
// sched 0 = normal scheduling with the default timer slack, 1 = normal with 1 ns slack,
// 2 = SCHED_FIFO 80 (slack is not applied to it); pinned to the last CPU when `pin`; with
// `chunk_us` > 0 each sleep is made of sleeps of at most that (the lateness is the last one's)
void BM_WakeLatency(benchmark::State& state) {
  const std::int64_t sleep_ns = state.range(0) * 1000;
  const int sched = static_cast<int>(state.range(1));
  const bool pin = state.range(2) != 0;
  const std::int64_t chunk_ns = state.range(3) * 1000;
  for (auto _ : state) {
    std::vector<double> late;
    bool fifo = false;
    std::thread t([&] {
      if (pin) (void)pin_current_thread(allowed_cpus().back());
      if (sched >= 1) (void)set_timer_slack(1);
      if (sched == 2) fifo = set_fifo_priority(80).empty();
      const int n = static_cast<int>(std::min<std::int64_t>(20000, 1'000'000'000LL / sleep_ns));
      late.reserve(static_cast<std::size_t>(n));
      std::int64_t d = mono_ns();
      for (int i = 0; i < n; ++i) {
        d += sleep_ns;
        for (std::int64_t now = mono_ns(); chunk_ns > 0 && d - now > chunk_ns; now = mono_ns()) {
          const std::int64_t c = now + chunk_ns;
          const timespec cs{static_cast<time_t>(c / 1000000000LL),
                            static_cast<long>(c % 1000000000LL)};
          while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &cs, nullptr) == EINTR) {
          }
        }
        const timespec ts{static_cast<time_t>(d / 1000000000LL),
                          static_cast<long>(d % 1000000000LL)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
        const std::int64_t now = mono_ns();
        late.push_back(1e-9 * static_cast<double>(now - d));
        if (now - d > sleep_ns) d = now;  // a stall: re-anchor, as the loop does
      }
    });
    t.join();
    state.counters["late_p50_us"] = quantile(late, 0.5) * 1e6;
    state.counters["late_p99_us"] = quantile(late, 0.99) * 1e6;
    state.counters["late_p999_us"] = quantile(late, 0.999) * 1e6;
    state.counters["late_max_us"] = quantile(late, 1.0) * 1e6;
    state.counters["samples"] = static_cast<double>(late.size());
    state.counters["rt"] = fifo ? 1 : 0;
  }
}

// A thread that only reads the clock (vDSO, no system call) in a tight loop, at SCHED_FIFO 80
// when granted, pinned or not: every gap between two consecutive reads is time in which the
// thread was runnable, at the highest priority in the guest, and did not run (an interrupt, the
// guest kernel, or the hypervisor taking the virtual CPU away). No wait policy of the loop can
// be better than these: a gap of g that covers a tick's deadline makes that tick at least g late.
// The spin runs in bursts of 0.5 s with 50 ms sleeps between them, so that the kernel's RT
// throttling (sched_rt_runtime_us, 950 ms of every 1 s) never stops it; the sleeps are not
// counted. Counters: gaps above 20 us, 100 us and 1 ms, the largest, the share of 1 ms windows
// that hold a gap above 100 us (an upper bound of what a 1 kHz p99.9 <= 100 us allows: 0.1 %),
// and the total time lost.
void BM_SpinGaps(benchmark::State& state) {
  const bool pin = state.range(0) != 0;
  const bool want_fifo = state.range(1) != 0;
  constexpr std::int64_t kBurst = 500'000'000;  // [ns]
  constexpr std::int64_t kPause = 50'000'000;   // [ns]
  for (auto _ : state) {
    std::vector<std::int64_t> gaps;  // [ns] above 10 us
    gaps.reserve(1 << 20);
    std::vector<std::uint8_t> window_hit;  // per 1 ms window of spin: a gap above 100 us
    window_hit.reserve(static_cast<std::size_t>(kSeconds * 1000.0) + 16);
    bool fifo = false;
    bool pinned = false;
    std::int64_t spun = 0;  // [ns]
    std::thread t([&] {
      if (pin) pinned = pin_current_thread(allowed_cpus().back()).empty();
      if (want_fifo) fifo = set_fifo_priority(80).empty();
      const auto total = static_cast<std::int64_t>(kSeconds * 1e9);
      while (spun < total) {
        const std::int64_t start = mono_ns();
        std::int64_t prev = start;
        std::int64_t window_end = start + 1'000'000;
        bool hit = false;
        while (prev - start < kBurst) {
          const std::int64_t now = mono_ns();
          const std::int64_t g = now - prev;
          if (g > 10'000 && gaps.size() < gaps.capacity()) gaps.push_back(g);
          if (g > 100'000) hit = true;
          while (now >= window_end) {
            window_hit.push_back(hit ? 1 : 0);
            hit = false;
            window_end += 1'000'000;
          }
          prev = now;
        }
        spun += prev - start;
        const std::int64_t d = mono_ns() + kPause;
        const timespec ts{static_cast<time_t>(d / 1000000000LL),
                          static_cast<long>(d % 1000000000LL)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
      }
    });
    t.join();
    auto count_over = [&](std::int64_t ns) {
      return static_cast<double>(
          std::count_if(gaps.begin(), gaps.end(), [ns](std::int64_t g) { return g > ns; }));
    };
    std::int64_t lost = 0;
    for (std::int64_t g : gaps) lost += g;
    const double windows = static_cast<double>(window_hit.size());
    const double hit_windows =
        static_cast<double>(std::count(window_hit.begin(), window_hit.end(), std::uint8_t{1}));
    state.counters["gaps_over_20us"] = count_over(20'000);
    state.counters["gaps_over_100us"] = count_over(100'000);
    state.counters["gaps_over_1ms"] = count_over(1'000'000);
    state.counters["gap_max_us"] =
        gaps.empty() ? 0.0
                     : 1e-3 * static_cast<double>(*std::max_element(gaps.begin(), gaps.end()));
    state.counters["windows_1ms_hit_pct"] = windows > 0 ? 100.0 * hit_windows / windows : 0.0;
    state.counters["lost_pct"] =
        spun > 0 ? 100.0 * static_cast<double>(lost) / static_cast<double>(spun) : 0.0;
    state.counters["spun_s"] = 1e-9 * static_cast<double>(spun);
    state.counters["rt"] = fifo ? 1 : 0;
    state.counters["pinned"] = pinned ? 1 : 0;
  }
}

// policy: 0 sleep, 1 sleep-spin (100 us), 2 spin, 3 adaptive (from 100 us); pin: the haptic
// thread on the last CPU, the process's other threads off it; chunk_us: the sleep_chunk
void BM_LoopJitter(benchmark::State& state) {
  const double rate = static_cast<double>(state.range(0));
  const bool reader = state.range(1) != 0;
  const auto policy = static_cast<WaitPolicy>(state.range(2));
  const bool pin = state.range(3) != 0;
  const double chunk = 1e-6 * static_cast<double>(state.range(4));
  for (auto _ : state) {
    SessionOptions o;
    o.scenario = "aortic-arch";
    o.rate = rate;
    o.wait_policy = policy;
    o.sleep_chunk = chunk;
    if (pin) o.haptic_cpu = allowed_cpus().back();
    o.trajectory = arch_trajectory(kSeconds);
    o.duration = kSeconds;
    HapticSession s(o);
    std::atomic<bool> stop{false};
    std::atomic<std::uint64_t> reads{0};
    s.start();
    // a view-like reader: snapshot, scene and metrics at 60 Hz
    std::thread r;
    if (reader)
      r = std::thread([&] {
        Snapshot snap;
        while (!stop.load()) {
          if (s.read_snapshot(snap)) ++reads;
          (void)s.scene();
          (void)s.metrics();
          std::this_thread::sleep_for(std::chrono::microseconds(16667));
        }
      });
    s.wait();
    stop = true;
    if (r.joinable()) r.join();
    const LoopTelemetry t = s.telemetry();
    state.counters["period_p50_us"] = t.period_p50 * 1e6;
    state.counters["period_err_p99_us"] = t.period_error_p99 * 1e6;
    state.counters["period_err_p999_us"] = t.period_error_p999 * 1e6;
    state.counters["period_err_max_us"] = t.period_error_max * 1e6;
    state.counters["compute_p50_us"] = t.compute_p50 * 1e6;
    state.counters["compute_p99_us"] = t.compute_p99 * 1e6;
    state.counters["overruns"] = static_cast<double>(t.overruns);
    state.counters["ticks"] = static_cast<double>(t.ticks);
    state.counters["rt"] = s.realtime_granted() ? 1 : 0;
    state.counters["reads"] = static_cast<double>(reads.load());
    state.counters["wake_late_p999_us"] = t.wake_late_p999 * 1e6;
    state.counters["wake_late_max_us"] = t.wake_late_max * 1e6;
    state.counters["spin_margin_us"] = t.spin_margin * 1e6;
    state.counters["pinned"] = s.pinned() ? 1 : 0;
    state.counters["mlock"] = s.memory_locked() ? 1 : 0;
  }
}

}  // namespace

BENCHMARK(BM_PtyLatency)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WakeLatency)
    ->ArgNames({"sleep_us", "sched", "pin", "chunk_us"})
    ->Args({50, 2, 0, 0})
    ->Args({100, 2, 0, 0})
    ->Args({150, 2, 0, 0})
    ->Args({200, 2, 0, 0})
    ->Args({300, 2, 0, 0})
    ->Args({500, 2, 0, 0})
    ->Args({900, 2, 0, 0})
    ->Args({1000, 2, 0, 0})
    ->Args({900, 2, 1, 0})
    ->Args({900, 2, 0, 150})
    ->Args({900, 2, 0, 100})
    ->Args({900, 0, 0, 0})
    ->Args({900, 1, 0, 0})
    ->Args({200, 0, 0, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_SpinGaps)
    ->ArgNames({"pin", "fifo"})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({1, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_LoopJitter)
    ->ArgNames({"rate", "reader", "policy", "pin", "chunk_us"})
    ->Args({1000, 0, 1, 0, 150})
    ->Args({1000, 1, 1, 0, 150})
    ->Args({4000, 0, 1, 0, 150})
    ->Args({4000, 1, 1, 0, 150})
    ->Args({1000, 0, 1, 0, 0})
    ->Args({1000, 1, 1, 0, 0})
    ->Args({1000, 0, 0, 0, 150})
    ->Args({1000, 0, 3, 0, 150})
    ->Args({1000, 1, 3, 0, 150})
    ->Args({1000, 0, 1, 1, 150})
    ->Args({1000, 1, 1, 1, 150})
    ->Args({1000, 0, 3, 1, 150})
    ->Args({1000, 1, 3, 1, 150})
    ->Args({1000, 0, 2, 1, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
