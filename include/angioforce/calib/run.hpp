#pragma once
/// The whole calibration run behind `angioforce calibrate`: load the scenario, read each
/// reference trace, derive its trajectory (t, insertion, rotation), run our engine on it, align,
/// calibrate.

#include <functional>
#include <string>
#include <vector>

#include "angioforce/calib/calibrate.hpp"
#include "angioforce/calib/weights_json.hpp"
#include "angioforce/motion.hpp"

namespace af::calib {

struct CalibConfig {
  std::string scenario;                ///< built-in name or JSON path
  std::vector<std::string> overrides;  ///< "key.path=value", as for simulate --set
  std::vector<std::string> train;      ///< reference CSVs to calibrate on (>= 1)
  std::vector<std::string> test;       ///< held-out reference CSVs (may be empty)
  /// for a scenario with an instrument set: the instrument k (0 the outer one) calibrated. Its
  /// references are set traces (docs/output-files.md "Trace of an instrument set"): every
  /// instrument's motion (insertion_j, rotation_j) is replayed, instrument k's forces
  /// (f_collision_k, ...) are the reference. -1: a single instrument (a set is refused)
  int instrument = -1;
  /// progress messages ("running bend on a.csv (24.0 s)"); may be empty
  std::function<void(const std::string&)> log;
};

struct CalibRun {
  std::vector<AlignedTrace> traces;  ///< training first, then held-out, in the given order
  CalibResult result;
  Provenance provenance;
};

/// The trajectory of a reference trace: its t, insertion and rotation columns (rotation may be
/// absent: 0). When the first sample lies at most one sample spacing after t = 0 (an engine
/// that reports after each step), a sample at t = 0 is prepended with the motion extrapolated
/// back linearly, so our run starts from rest as the reference did. Throws InputError naming
/// `name` when insertion is missing or a value is bad.
Trajectory trajectory_of(const std::vector<StepReport>& reference, const std::string& name);

/// Runs everything; throws InputError (bad files, scenario, overrides) or std::invalid_argument
/// (model validation) before anything is written.
CalibRun run_calibration(const CalibConfig& config);

}  // namespace af::calib
