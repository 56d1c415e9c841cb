#pragma once
/// The safety layer between the engine and the device, always on (docs/architecture.md §5,
/// docs/runtime.md "Safety"): finite check, clamp to the declared maxima, slew-rate limit, and
/// a ramp to zero when the link is lost. apply() and set_limits() are noexcept and
/// allocation-free: they run on the haptic thread.
///
/// Invariants, whatever the inputs (tested by tests/runtime/safety_test.cpp):
///   - the command is always finite and |force| <= max_force, |torque| <= max_torque of the
///     limits in effect (also in the tick the limits are lowered);
///   - limits that are not valid (validate_safety_limits) are never put in effect: the filter
///     refuses them at construction (throws) and set_limits() replaces them by zero maxima;
///   - while inactive the command moves monotonically to zero and never overshoots it.

#include <array>
#include <cstdint>
#include <string>

namespace af {

/// Ranges accepted for each limit (lower bound exclusive, upper inclusive).
inline constexpr double kMaxForceLimit = 100.0;       ///< [N] largest max_force
inline constexpr double kMaxTorqueLimit = 10.0;       ///< [N m] largest max_torque
inline constexpr double kMaxForceSlewLimit = 1.0e7;   ///< [N/s] largest force_slew
inline constexpr double kMaxTorqueSlewLimit = 1.0e6;  ///< [N m/s] largest torque_slew
inline constexpr double kMaxRampDownTime = 0.5;       ///< [s] largest ramp_down_time

struct SafetyLimits {
  double max_force = 5.0;         ///< [N] |axial force| never exceeds this (and the device's max)
  double max_torque = 0.05;       ///< [N m]
  double force_slew = 200.0;      ///< [N/s] largest change of the force command per second
  double torque_slew = 2.0;       ///< [N m/s]
  double ramp_down_time = 0.005;  ///< [s] from full scale to zero when the link is lost
};

/// Empty when every limit is finite and in (0, its k*Limit]; otherwise one line naming the
/// first bad field, its value, unit and range, e.g.
/// "safety limit force_slew = nan N/s must be a finite number in (0, 1e+07]".
std::string safety_limits_problem(const SafetyLimits& limits);
/// Throws std::invalid_argument with safety_limits_problem() when the limits are not valid.
void validate_safety_limits(const SafetyLimits& limits);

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
  std::uint64_t invalid_limits = 0;  ///< set_limits() calls refused (zero maxima put instead)
};

/// Stateful filter: the last command it produced is its state.
class SafetyFilter {
 public:
  /// `limits` already combined with the device's declared maxima (combine_limits); throws
  /// std::invalid_argument (validate_safety_limits) when they are not valid.
  explicit SafetyFilter(const SafetyLimits& limits = {});
  /// Puts `limits` in effect and returns true; limits that are not valid are refused: the
  /// maxima become 0 (the command is zero from the next apply on), the rates stay as they
  /// were, and it returns false. The current command is clamped to the new maxima at once.
  bool set_limits(const SafetyLimits& limits) noexcept;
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

/// The limits in effect with a device: each maximum is min(ours, the device's), where a device
/// maximum <= 0 or not finite means "not declared". The device's declared maximum always binds:
/// when ours is not valid (NaN, <= 0), the result is the device's maximum if it declared one,
/// else ours unchanged (which SafetyFilter then refuses).
SafetyLimits combine_limits(const SafetyLimits& ours, double device_max_force,
                            double device_max_torque) noexcept;

}  // namespace af

namespace af {

/// Most instrument channels a device may have (the device protocol's, docs/protocol.md).
inline constexpr int kMaxSafetyChannels = 3;

/// One SafetyFilter per instrument channel, in fixed storage (no allocation): each channel is
/// clamped to its own declared maxima, slew-limited and NaN-guarded on its own, and all ramp to
/// zero together when the link is lost (one watchdog covers every channel). Channels from
/// `channels()` on are not commanded; their filters stay at zero.
class ChannelSafety {
 public:
  /// `ours` validated as SafetyFilter does (throws std::invalid_argument).
  explicit ChannelSafety(const SafetyLimits& ours = {});
  /// Binds `n` channels (clamped to 1..kMaxSafetyChannels) to min(ours, the device's declared
  /// maxima) per channel (combine_limits); the current commands are clamped at once. Returns
  /// false when some channel's limits were refused (that channel is commanded zero).
  bool bind(int n, const std::array<double, kMaxSafetyChannels>& device_max_force,
            const std::array<double, kMaxSafetyChannels>& device_max_torque) noexcept;
  int channels() const noexcept { return n_; }
  /// Filters every bound channel's engine (force [N], torque [N m]) over `dt` [s]; `active`
  /// false ramps all of them to zero. Fills `flags` per channel; returns their OR.
  std::uint8_t apply(const std::array<double, kMaxSafetyChannels>& force,
                     const std::array<double, kMaxSafetyChannels>& torque, double dt, bool active,
                     std::array<std::uint8_t, kMaxSafetyChannels>& flags) noexcept;
  const SafetyFilter& channel(int i) const noexcept { return f_[static_cast<std::size_t>(i)]; }
  const SafetyLimits& ours() const noexcept { return ours_; }

 private:
  SafetyLimits ours_;
  std::array<SafetyFilter, kMaxSafetyChannels> f_;
  int n_ = 1;
};

}  // namespace af
