// Runtime benchmarks (docs/runtime.md): end-to-end latency over a pseudo-terminal (motion
// sample written by the emulator -> force command read by it), and the loop's period error at
// 1 kHz and 4 kHz on `aortic-arch`, with and without a snapshot reader thread.
// Each benchmark is one timed session; the numbers are the counters.
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "angioforce/device/emulator.hpp"
#include "angioforce/device/link.hpp"
#include "angioforce/io/scenario.hpp"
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
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    state.counters["emulator_rt"] = emu_rt ? 1 : 0;
    state.counters["watchdog_trips"] = static_cast<double>(s.link_stats().watchdog_trips);
    s.stop();
    s.wait();
    std::vector<double> lat;
    for (const auto& e : emu.force_log())
      if (e.sample_index >= 0 && std::isfinite(e.latency)) lat.push_back(e.latency);
    state.counters["latency_p50_us"] = quantile(lat, 0.5) * 1e6;
    state.counters["latency_p99_us"] = quantile(lat, 0.99) * 1e6;
    state.counters["latency_max_us"] = quantile(lat, 1.0) * 1e6;
    state.counters["samples"] = static_cast<double>(lat.size());
    const LoopTelemetry t = s.telemetry();
    state.counters["compute_p99_us"] = t.compute_p99 * 1e6;
  }
}

void BM_LoopJitter(benchmark::State& state) {
  const double rate = static_cast<double>(state.range(0));
  const bool reader = state.range(1) != 0;
  for (auto _ : state) {
    SessionOptions o;
    o.scenario = "aortic-arch";
    o.rate = rate;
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
  }
}

}  // namespace

BENCHMARK(BM_PtyLatency)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoopJitter)
    ->ArgNames({"rate", "reader"})
    ->Args({1000, 0})
    ->Args({1000, 1})
    ->Args({4000, 0})
    ->Args({4000, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
