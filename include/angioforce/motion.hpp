#pragma once
/// The proximal motion of the instrument: one device input, and a prescribed motion over time
/// (a trajectory). Below every module (the engine steps on it, the device emulator plays it, the
/// readers load it); header-only so that a module needs no library for it.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace af {

/// Input from the device for one step.
struct DeviceInput {
  double insertion = 0.0;  ///< [m] instrument length past the access point
  double rotation = 0.0;   ///< [rad] axial rotation of the proximal end
};

/// Samples (t [s], insertion [m], rotation [rad]) with t strictly increasing; linear
/// interpolation in between, held constant outside.
struct Trajectory {
  std::vector<double> t;
  std::vector<double> insertion;
  std::vector<double> rotation;

  double duration() const noexcept { return t.empty() ? 0.0 : t.back(); }
  /// Interpolated input at time `time` [s]; O(log n).
  DeviceInput at(double time) const noexcept {
    if (t.empty()) return {};
    if (time <= t.front()) return {insertion.front(), rotation.front()};
    if (time >= t.back()) return {insertion.back(), rotation.back()};
    // binary search for the segment [t[j-1], t[j]] holding `time`
    const auto it = std::upper_bound(t.begin(), t.end(), time);
    const auto j = static_cast<std::size_t>(it - t.begin());
    const double a = (time - t[j - 1]) / (t[j] - t[j - 1]);
    return {insertion[j - 1] + a * (insertion[j] - insertion[j - 1]),
            rotation[j - 1] + a * (rotation[j] - rotation[j - 1])};
  }
};

/// Constant-speed push: insertion = start + speed t for t in [0, duration], no rotation.
/// Throws std::invalid_argument when a value is not finite or the duration not > 0.
inline Trajectory make_constant_speed(double speed, double duration, double start_insertion = 0.0) {
  if (!std::isfinite(speed) || !std::isfinite(duration) || !(duration > 0.0) ||
      !std::isfinite(start_insertion)) {
    throw std::invalid_argument("constant-speed trajectory: speed " + std::to_string(speed) +
                                " m/s, duration " + std::to_string(duration) +
                                " s: both must be finite and the duration > 0");
  }
  Trajectory tr;
  tr.t = {0.0, duration};
  tr.insertion = {start_insertion, start_insertion + speed * duration};
  tr.rotation = {0.0, 0.0};
  return tr;
}

/// Throws std::invalid_argument when empty, sizes differ, a value is not finite, or t is not
/// strictly increasing (names the sample index).
inline void validate(const Trajectory& traj) {
  if (traj.t.empty()) throw std::invalid_argument("trajectory: no samples");
  if (traj.t.size() != traj.insertion.size() || traj.t.size() != traj.rotation.size()) {
    throw std::invalid_argument("trajectory: t, insertion and rotation differ in length");
  }
  for (std::size_t i = 0; i < traj.t.size(); ++i) {
    if (!std::isfinite(traj.t[i]) || !std::isfinite(traj.insertion[i]) ||
        !std::isfinite(traj.rotation[i])) {
      throw std::invalid_argument("trajectory: sample " + std::to_string(i) +
                                  " has a non-finite value");
    }
    if (i > 0 && !(traj.t[i] > traj.t[i - 1])) {
      throw std::invalid_argument(
          "trajectory: sample " + std::to_string(i) + ": t = " + std::to_string(traj.t[i]) +
          " s is not after the previous " + std::to_string(traj.t[i - 1]) + " s");
    }
  }
}

}  // namespace af
