#pragma once
/// Calibration of the fusion weights against reference traces (paper §IV.B-V, eq. 14-16;
/// docs/architecture.md §4; docs/calibration.md). The pipeline:
///   reference trace (MuJoCo, Adams, SOFA or a bench sensor) -> its trajectory -> our engine
///   -> our components resampled onto the reference's time base -> per-component mean squared
///   error sigma_i^2 -> weights W_i (eq. 16), sigma^2_min (eq. 15), least-squares gains
///   -> errors of the fused, unfused and least-squares force against the reference total, on
///   the training and on the held-out traces.
/// Everything here is batch code (allocates, throws); none of it is on the haptic path.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "angioforce/fusion/fusion.hpp"
#include "angioforce/sim/model.hpp"

namespace af::calib {

/// One reference trace aligned with our engine's run of the same trajectory: every array has
/// the reference's length; ours are linearly interpolated onto the reference's t.
struct AlignedTrace {
  std::string name;       ///< file name (or a label), for messages and the report
  bool held_out = false;  ///< false: training trace, true: test (validation) trace
  std::vector<double> t;  ///< [s] the reference's time base
  /// [N] reference components; an all-NaN array when the reference lacks that component
  std::array<std::vector<double>, kNumComponents> ref;
  std::array<bool, kNumComponents> has_ref{};  ///< component present (finite in every row)
  std::vector<double> ref_total;    ///< [N] f_sum if present, else the sum of ref components
  bool ref_total_is_f_sum = false;  ///< which of the two definitions ref_total follows
  std::array<std::vector<double>, kNumComponents> ours;  ///< [N] our components
  std::vector<double> ref_proximal;   ///< [N] reference f_proximal (all NaN when absent)
  std::vector<double> ours_proximal;  ///< [N] our f_proximal
  /// [N] our StepReport::proximal_motion_parts (what the hand feedback scales), per component
  std::array<std::vector<double>, kNumComponents> ours_motion;
  std::vector<double> insertion;  ///< [m] the reference's insertion (for the report)
};

/// Options for `align_trace`.
struct AlignOptions {
  /// A reference sample up to this many of our sample spacings before our first sample (or
  /// after our last) takes our first (last) value; further out it is an error. Our engine
  /// reports after each step, so a reference that starts at the trajectory's t0 lies one
  /// spacing before our first report.
  double edge_tolerance_samples = 1.01;
};

/// Aligns a reference (rows as read by read_trace_csv, or built in code) with our reports of
/// the same trajectory. `name` prefixes every message. Throws InputError ("ref.csv: ...") when:
/// the reference has < 2 rows; its t is not finite and strictly increasing (names the row and
/// t); a component column is finite in some rows and NaN in others (names the first NaN row and
/// its t); it has neither collision nor friction; our t does not cover its t range; a value of
/// ours is not finite.
AlignedTrace align_trace(const std::vector<StepReport>& reference,
                         const std::vector<StepReport>& ours, const std::string& name,
                         bool held_out, const AlignOptions& opt = {});

/// Error statistics of one force signal against the reference total.
struct ErrorStats {
  double mean_abs = 0.0;  ///< [N] mean |F - F_ref|
  double max_abs = 0.0;   ///< [N] max |F - F_ref|
  double rms = 0.0;       ///< [N] sqrt(mean (F - F_ref)^2)
  long n_samples = 0;
};

/// Errors of the three combinations (and of f_proximal when the reference has it) over a set of
/// samples.
struct SetErrors {
  ErrorStats fused;  ///< sum W_i F_i (eq. 12) with the calibrated weights (eq. 16)
  /// sum W_i F_i with the weights from the variances of the relative error (docs/calibration.md)
  ErrorStats fused_relative;
  ErrorStats unfused;        ///< plain sum of our used components (the paper's "without fusion")
  ErrorStats least_squares;  ///< sum g_i F_i with the least-squares gains
  std::optional<ErrorStats> proximal;  ///< our f_proximal vs the reference's, when present
  /// the force commanded to the hand (calc_hand_force with the component gains) vs the
  /// reference's f_proximal, when present
  std::optional<ErrorStats> hand;
};

/// Per-trace errors, for the report.
struct TraceErrors {
  std::string name;
  bool held_out = false;
  SetErrors all;  ///< over every sample of the trace
};

/// The result of a calibration.
struct CalibResult {
  std::array<bool, kNumComponents> used{};        ///< components with a reference
  std::array<double, kNumComponents> variance{};  ///< [N^2] sigma_i^2 (0 when unused)
  FusionWeights weights;                          ///< eq. (16), sigma^2_min eq. (15)
  std::array<double, kNumComponents> gains{};     ///< [-] least squares (0 when unused)
  /// [-] sigma_i^2 / mean(F_i,ref^2): the variance of the relative error (0 when unused)
  std::array<double, kNumComponents> variance_relative{};
  FusionWeights weights_relative;  ///< eq. (16) applied to variance_relative
  /// [-] each component's own scale against its reference, argmin_g sum (g F_i - F_i,ref)^2
  /// (1 when unused); weights.component_gains carries them for the hand feedback
  std::array<double, kNumComponents> component_gains{1.0, 1.0, 1.0, 1.0};
  bool ref_total_is_f_sum = false;  ///< true when every trace's reference total is its f_sum
  SetErrors train;                  ///< over all training samples pooled
  std::optional<SetErrors> test;    ///< over all held-out samples pooled (none without tests)
  std::vector<TraceErrors> per_trace;
};

/// Calibrates on the traces with held_out == false and evaluates on all of them.
/// sigma_i^2 = mean over every training sample (pooled across traces, each sample counts once)
/// of (F_i,ours - F_i,ref)^2, for each component that every training trace has a reference for.
/// Gains: argmin_g sum (sum_i g_i F_i,ours - F_ref,total)^2 over the training samples, no
/// sum-to-one constraint (Eigen complete orthogonal decomposition: minimum-norm when rank
/// deficient). Throws InputError when there is no training trace, a held-out trace lacks a
/// component used in training, or a used component has sigma_i^2 = 0 (ours equal the reference
/// exactly: its weight is undefined).
CalibResult calibrate(const std::vector<AlignedTrace>& traces);

/// Signals of one trace under a calibration: the fused, unfused and least-squares force [N].
struct CombinedSignals {
  std::vector<double> fused, unfused, least_squares;
  std::vector<double> fused_relative;  ///< with the relative-error weights
  std::vector<double> hand;            ///< the hand command (calc_hand_force) [N]
};
CombinedSignals combine(const AlignedTrace& trace, const CalibResult& result);

/// Error statistics of `f` against `ref` (same length, > 0).
ErrorStats calc_errors(const std::vector<double>& f, const std::vector<double>& ref);

}  // namespace af::calib
