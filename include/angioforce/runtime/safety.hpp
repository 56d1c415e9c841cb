#pragma once
/// The safety layer between the engine and the device, always on (docs/architecture.md §5): finite check,
/// clamp to the declared maxima, slew-rate limit, and a ramp to zero when the link is lost.
/// noexcept, allocation-free: runs on the haptic thread.

#include <cstdint>

namespace af {

struct SafetyLimits {
  double max_force = 5.0;         ///< [N] |axial force| never exceeds this (and the device's max)
  double max_torque = 0.05;       ///< [N m]
  double force_slew = 200.0;      ///< [N/s] largest change of the force command per second
  double torque_slew = 2.0;       ///< [N m/s]
  double ramp_down_time = 0.005;  ///< [s] from full scale to zero when the link is lost
};

/// Result flags (the protocol's ForceFlag bits).
enum SafetyFlag : std::uint8_t {
  kSafetyLinkLost = 1u << 0,
  kSafetyClamped = 1u << 1,
  kSafetySlewLimited = 1u << 2,
  kSafetyNonFinite = 1u << 3,
};

struct SafetyCounters {
  std::uint64_t clamped = 0;
  std::uint64_t slew_limited = 0;
  std::uint64_t non_finite = 0;
};

/// Stateful filter: the last command it produced is its state.
class SafetyFilter {
 public:
  /// `limits` already combined with the device's declared maxima.
  explicit SafetyFilter(const SafetyLimits& limits = {}) noexcept : limits_(limits) {}
  void set_limits(const SafetyLimits& limits) noexcept { limits_ = limits; }
  const SafetyLimits& limits() const noexcept { return limits_; }

  /// Filters the engine's (force [N], torque [N m]) over a tick of `dt` [s]; with `active`
  /// false (link lost, paused, no device) it ramps both to zero at full scale / ramp_down_time.
  /// Returns SafetyFlag bits; the command is in force()/torque().
  std::uint8_t apply(double force, double torque, double dt, bool active) noexcept;
  double force() const noexcept { return force_; }
  double torque() const noexcept { return torque_; }
  const SafetyCounters& counters() const noexcept { return counters_; }
  void reset() noexcept { force_ = torque_ = 0.0; }

 private:
  SafetyLimits limits_;
  double force_ = 0.0;
  double torque_ = 0.0;
  SafetyCounters counters_;
};

/// min of the two limit sets' maxima (a device maximum <= 0 means "not declared").
SafetyLimits combine_limits(const SafetyLimits& ours, double device_max_force,
                            double device_max_torque) noexcept;

}  // namespace af
