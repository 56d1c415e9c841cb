#pragma once
/// Headless batch simulation of a trajectory (no I/O).

#include <functional>
#include <vector>

#include "angioforce/motion.hpp"
#include "angioforce/sim/model.hpp"

namespace af {

struct SimulateOptions {
  /// called every so often with the fraction done in [0, 1]; may be empty
  std::function<void(double)> progress;
  /// keep every k-th step's report (1 = all)
  int record_every = 1;
};

/// Most steps one simulate() runs: with record_every 1 it keeps them all, about 170 B each
/// (5e6 steps: 0.85 GB), and a few microseconds to a millisecond each to compute.
constexpr long long kMaxSimulateSteps = 5'000'000;

/// Steps of dt [s] in `duration` [s]. Throws std::invalid_argument naming both when that is
/// more than kMaxSimulateSteps (or not finite).
long long simulate_step_count(double duration, double dt);

/// Runs `traj` from t = 0 to its duration with the model's dt and returns the reports. If the
/// trajectory starts at a non-zero insertion, the rod is first fed there (feed_to, not recorded).
/// Throws std::invalid_argument before allocating when simulate_step_count refuses the run.
std::vector<StepReport> simulate(const Model& m, const Trajectory& traj,
                                 const SimulateOptions& opt = {});

}  // namespace af
