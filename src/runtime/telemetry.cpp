#include "angioforce/runtime/telemetry.hpp"

#include <algorithm>
#include <cmath>

namespace af {

void TimeHistogram::add(double seconds) noexcept {
  if (!(seconds >= 0.0)) seconds = 0.0;  // also catches NaN
  const double b = seconds / kBinWidth;
  const int i = b >= kBins ? kBins : static_cast<int>(b);
  // single writer: plain load + store, no read-modify-write needed
  bins_[i].store(bins_[i].load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (seconds > max_.load(std::memory_order_relaxed))
    max_.store(seconds, std::memory_order_relaxed);
}

double TimeHistogram::quantile(double q) const noexcept {
  const std::uint64_t n = count();
  const double mx = max();
  if (n == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
  const std::uint64_t target = std::max<std::uint64_t>(1, std::min(rank, n));
  std::uint64_t acc = 0;
  for (int i = 0; i <= kBins; ++i) {
    acc += bins_[i].load(std::memory_order_relaxed);
    if (acc >= target) return i == kBins ? mx : std::min(mx, (i + 1) * kBinWidth);
  }
  return mx;
}

void TimeHistogram::clear() noexcept {
  for (int i = 0; i <= kBins; ++i) bins_[i].store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
  max_.store(0.0, std::memory_order_relaxed);
}

void LoopStats::restart_timing() noexcept {
  period.clear();
  compute.clear();
  period_error.clear();
  wake_late.clear();
  overruns.store(0, std::memory_order_relaxed);
}

void LoopStats::summarize(LoopTelemetry& out) const noexcept {
  out.period_p50 = period.quantile(0.5);
  out.period_p99 = period.quantile(0.99);
  out.period_p999 = period.quantile(0.999);
  out.period_max = period.max();
  out.compute_p50 = compute.quantile(0.5);
  out.compute_p99 = compute.quantile(0.99);
  out.compute_p999 = compute.quantile(0.999);
  out.compute_max = compute.max();
  out.period_error_p99 = period_error.quantile(0.99);
  out.period_error_p999 = period_error.quantile(0.999);
  out.period_error_max = period_error.max();
  out.ticks = ticks.load(std::memory_order_relaxed);
  out.overruns = overruns.load(std::memory_order_relaxed);
  out.nominal_period = nominal_period;
  out.periods = period.count();
  out.wake_late_p50 = wake_late.quantile(0.5);
  out.wake_late_p99 = wake_late.quantile(0.99);
  out.wake_late_p999 = wake_late.quantile(0.999);
  out.wake_late_max = wake_late.max();
  out.spin_margin = 1e-9 * static_cast<double>(spin_margin_ns.load(std::memory_order_relaxed));
}

}  // namespace af
