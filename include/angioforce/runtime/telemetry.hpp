#pragma once
/// Fixed-bin timing histograms for the haptic loop: recording is O(1), allocation-free and
/// noexcept; percentiles scan the bins. One thread records (the haptic thread); any thread may
/// read percentiles at the same time (bins are relaxed atomics: a summary taken while the loop
/// runs is approximate by at most the samples added during the scan).

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "angioforce/runtime/live.hpp"

namespace af {

/// Histogram of durations with 0.5 us bins up to 20 ms (and an overflow bin whose samples
/// still count in max()).
class TimeHistogram {
 public:
  static constexpr double kBinWidth = 0.5e-6;  ///< [s]
  static constexpr int kBins = 40000;
  TimeHistogram() : bins_(std::make_unique<std::atomic<std::uint32_t>[]>(kBins + 1)) { clear(); }
  /// The recording thread only.
  void add(double seconds) noexcept;
  /// Value at quantile q in [0, 1] [s] (upper edge of its bin; max() for the top), 0 if empty.
  double quantile(double q) const noexcept;
  double max() const noexcept { return max_.load(std::memory_order_relaxed); }
  std::uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }
  /// Not while another thread records.
  void clear() noexcept;

 private:
  std::unique_ptr<std::atomic<std::uint32_t>[]> bins_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<double> max_{0.0};
};

/// The loop's statistics: tick period, compute time per tick, |period - nominal| and the
/// wake-up lateness of the wait's sleep.
struct LoopStats {
  TimeHistogram period, compute, period_error, wake_late;
  std::atomic<std::int64_t> spin_margin_ns{0};  ///< [ns] the wait's margin now
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<std::uint64_t> overruns{0};
  double nominal_period = 0.0;  ///< [s]
  /// Restarts the timing statistics (histograms, overruns; not `ticks`), from the recording
  /// thread (~100 us: 4 x 40000 bins).
  void restart_timing() noexcept;
  /// Fills a LoopTelemetry (percentiles) — a scan of the bins, ~100 us; call now and then.
  void summarize(LoopTelemetry& out) const noexcept;
};

}  // namespace af
