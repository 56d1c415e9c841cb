// The always-on safety layer between engine and device (docs/runtime.md "Safety").
#include "angioforce/runtime/safety.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace af {
namespace {

// moves `current` toward `target` by at most `max_step` (>= 0, finite); true when limited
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

bool in_range(double v, double hi) noexcept { return std::isfinite(v) && v > 0.0 && v <= hi; }

// clamps `v` to [-m, m] (m >= 0); a non-finite value becomes 0
double bound(double v, double m) noexcept {
  if (!std::isfinite(v)) return 0.0;
  return std::clamp(v, -m, m);
}

}  // namespace

std::string safety_limits_problem(const SafetyLimits& l) {
  struct Field {
    const char* name;
    double value;
    double hi;
    const char* unit;
  };
  const Field fields[] = {{"max_force", l.max_force, kMaxForceLimit, "N"},
                          {"max_torque", l.max_torque, kMaxTorqueLimit, "N m"},
                          {"force_slew", l.force_slew, kMaxForceSlewLimit, "N/s"},
                          {"torque_slew", l.torque_slew, kMaxTorqueSlewLimit, "N m/s"},
                          {"ramp_down_time", l.ramp_down_time, kMaxRampDownTime, "s"}};
  for (const Field& f : fields) {
    if (in_range(f.value, f.hi)) continue;
    char b[160];
    std::snprintf(b, sizeof b, "safety limit %s = %g %s must be a finite number in (0, %g]", f.name,
                  f.value, f.unit, f.hi);
    return b;
  }
  return {};
}

void validate_safety_limits(const SafetyLimits& limits) {
  const std::string problem = safety_limits_problem(limits);
  if (!problem.empty()) throw std::invalid_argument(problem);
}

SafetyFilter::SafetyFilter(const SafetyLimits& limits) : limits_(limits) {
  validate_safety_limits(limits);
}

bool SafetyFilter::set_limits(const SafetyLimits& l) noexcept {
  const bool ok =
      in_range(l.max_force, kMaxForceLimit) && in_range(l.max_torque, kMaxTorqueLimit) &&
      in_range(l.force_slew, kMaxForceSlewLimit) && in_range(l.torque_slew, kMaxTorqueSlewLimit) &&
      in_range(l.ramp_down_time, kMaxRampDownTime);
  if (ok) {
    limits_ = l;
  } else {
    // refused: command nothing (the rates in effect stay valid)
    ++counters_.invalid_limits;
    limits_.max_force = 0.0;
    limits_.max_torque = 0.0;
  }
  force_ = bound(force_, limits_.max_force);
  torque_ = bound(torque_, limits_.max_torque);
  return ok;
}

std::uint8_t SafetyFilter::apply(double force, double torque, double dt, bool active) noexcept {
  std::uint8_t flags = 0;
  // a tick of 0..1 s; anything else (NaN, negative) moves nothing
  dt = std::isfinite(dt) ? std::clamp(dt, 0.0, 1.0) : 0.0;
  if (!active) {
    // link lost / paused: ramp to zero from full scale within ramp_down_time
    slew(force_, 0.0, limits_.max_force * dt / limits_.ramp_down_time);
    slew(torque_, 0.0, limits_.max_torque * dt / limits_.ramp_down_time);
    force_ = bound(force_, limits_.max_force);
    torque_ = bound(torque_, limits_.max_torque);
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
  // the output bound holds whatever happened above
  force_ = bound(force_, limits_.max_force);
  torque_ = bound(torque_, limits_.max_torque);
  return flags;
}

SafetyLimits combine_limits(const SafetyLimits& ours, double device_max_force,
                            double device_max_torque) noexcept {
  SafetyLimits l = ours;
  // min that lets the device's value win over a NaN or non-positive one of ours
  const auto bind = [](double mine, double device) noexcept {
    if (!(device > 0.0) || !std::isfinite(device)) return mine;
    if (!(mine > 0.0) || !std::isfinite(mine)) return device;
    return std::min(mine, device);
  };
  l.max_force = bind(ours.max_force, device_max_force);
  l.max_torque = bind(ours.max_torque, device_max_torque);
  return l;
}

ChannelSafety::ChannelSafety(const SafetyLimits& ours)
    : ours_(ours), f_{SafetyFilter(ours), SafetyFilter(ours), SafetyFilter(ours)} {}

bool ChannelSafety::bind(int n, const std::array<double, kMaxSafetyChannels>& device_max_force,
                         const std::array<double, kMaxSafetyChannels>& device_max_torque) noexcept {
  n_ = std::clamp(n, 1, kMaxSafetyChannels);
  bool ok = true;
  for (int c = 0; c < kMaxSafetyChannels; ++c) {
    const auto i = static_cast<std::size_t>(c);
    if (c < n_) {
      ok = f_[i].set_limits(combine_limits(ours_, device_max_force[i], device_max_torque[i])) && ok;
    } else {
      // not commanded: back to zero at once, and our own limits for a later binding
      f_[i].reset();
    }
  }
  return ok;
}

std::uint8_t ChannelSafety::apply(const std::array<double, kMaxSafetyChannels>& force,
                                  const std::array<double, kMaxSafetyChannels>& torque, double dt,
                                  bool active,
                                  std::array<std::uint8_t, kMaxSafetyChannels>& flags) noexcept {
  std::uint8_t any = 0;
  for (int c = 0; c < kMaxSafetyChannels; ++c) {
    const auto i = static_cast<std::size_t>(c);
    flags[i] = c < n_ ? f_[i].apply(force[i], torque[i], dt, active) : 0;
    any |= flags[i];
  }
  return any;
}

}  // namespace af
