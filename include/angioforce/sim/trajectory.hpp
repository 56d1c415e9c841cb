#pragma once
/// A prescribed proximal motion: insertion depth and axial rotation over time.

#include <vector>

#include "angioforce/sim/model.hpp"

namespace af {

/// Samples (t [s], insertion [m], rotation [rad]) with t strictly increasing; linear
/// interpolation in between, held constant outside.
struct Trajectory {
  std::vector<double> t;
  std::vector<double> insertion;
  std::vector<double> rotation;

  double duration() const noexcept { return t.empty() ? 0.0 : t.back(); }
  /// Interpolated input at time `time` [s]; O(log n).
  DeviceInput at(double time) const noexcept;
};

/// Constant-speed push: insertion = start + speed t for t in [0, duration], no rotation.
Trajectory make_constant_speed(double speed, double duration, double start_insertion = 0.0);

/// Throws std::invalid_argument when empty, sizes differ, a value is not finite, or t is not
/// strictly increasing (names the sample index).
void validate(const Trajectory& traj);

}  // namespace af
