// The always-on safety layer between engine and device.
#include "angioforce/runtime/safety.hpp"

#include <algorithm>
#include <cmath>

namespace af {
namespace {

// moves `current` toward `target` by at most `max_step`; true when limited
bool slew(double& current, double target, double max_step) noexcept {
  const double d = target - current;
  // (a relative tolerance so that n steps of size x reach n x despite rounding)
  if (std::abs(d) <= max_step * (1.0 + 1e-9)) {
    current = target;
    return false;
  }
  current += d > 0 ? max_step : -max_step;
  return true;
}

}  // namespace

std::uint8_t SafetyFilter::apply(double force, double torque, double dt, bool active) noexcept {
  std::uint8_t flags = 0;
  if (!(dt > 0.0) || !std::isfinite(dt)) dt = 0.0;
  if (!active) {
    // link lost / paused: ramp to zero from full scale within ramp_down_time
    const double rt = std::max(limits_.ramp_down_time, 1e-9);
    slew(force_, 0.0, limits_.max_force * dt / rt);
    slew(torque_, 0.0, limits_.max_torque * dt / rt);
    return kSafetyLinkLost;
  }
  // a non-finite engine value never reaches the device: command zero (still slewed)
  if (!std::isfinite(force) || !std::isfinite(torque)) {
    ++counters_.non_finite;
    flags |= kSafetyNonFinite;
    force = 0.0;
    torque = 0.0;
  }
  // clamp to the declared maxima
  const double f = std::clamp(force, -limits_.max_force, limits_.max_force);
  const double tq = std::clamp(torque, -limits_.max_torque, limits_.max_torque);
  if (f != force || tq != torque) {
    ++counters_.clamped;
    flags |= kSafetyClamped;
  }
  // slew-rate limit
  const bool sf = slew(force_, f, limits_.force_slew * dt);
  const bool st = slew(torque_, tq, limits_.torque_slew * dt);
  if (sf || st) {
    ++counters_.slew_limited;
    flags |= kSafetySlewLimited;
  }
  return flags;
}

SafetyLimits combine_limits(const SafetyLimits& ours, double device_max_force,
                            double device_max_torque) noexcept {
  SafetyLimits l = ours;
  if (device_max_force > 0 && std::isfinite(device_max_force))
    l.max_force = std::min(l.max_force, device_max_force);
  if (device_max_torque > 0 && std::isfinite(device_max_torque))
    l.max_torque = std::min(l.max_torque, device_max_torque);
  return l;
}

}  // namespace af
