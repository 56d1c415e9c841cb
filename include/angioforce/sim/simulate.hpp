#pragma once
/// Headless batch simulation of a trajectory (no I/O).

#include <functional>
#include <vector>

#include "angioforce/sim/model.hpp"
#include "angioforce/sim/trajectory.hpp"

namespace af {

struct SimulateOptions {
  /// called every so often with the fraction done in [0, 1]; may be empty
  std::function<void(double)> progress;
  /// keep every k-th step's report (1 = all)
  int record_every = 1;
};

/// Runs `traj` from t = 0 to its duration with the model's dt and returns the reports. If the
/// trajectory starts at a non-zero insertion, the rod is first fed there (feed_to, not recorded).
std::vector<StepReport> simulate(const Model& m, const Trajectory& traj,
                                 const SimulateOptions& opt = {});

}  // namespace af
