#pragma once
/// Trace CSV: the columns of docs/architecture.md §3, in SI. Written as an af::OutputFile
/// (docs/output-files.md): atomically, so a failed run never leaves a half-written output.

#include <string>
#include <vector>

#include "angioforce/sim/coaxial.hpp"
#include "angioforce/sim/model.hpp"

namespace af {

/// "t,insertion,rotation,tip_x,tip_y,tip_z,f_collision,f_friction,f_blood,f_viscous,f_sum,
/// f_fused,f_proximal,torque_proximal,contacts"
const char* trace_header() noexcept;

/// Writes reports to `path` (af::OutputFile). Throws af::OutputError when it cannot be written.
void write_trace_csv(const std::string& path, const std::vector<StepReport>& reports);

/// Header of an instrument set's trace (docs/output-files.md "Trace of an instrument set"): `t`,
/// then for each instrument k (0 the outer one) every column of trace_header() after `t` with the
/// suffix `_k`, then `f_device_normal_k,f_device_friction_k,device_contacts_k`.
std::string set_trace_header(int n);

/// Writes the reports of a set to `path` (af::OutputFile). Throws af::OutputError.
void write_set_trace_csv(const std::string& path, const std::vector<CoaxialStepReport>& reports);

/// One trace row as read back; a column that was empty (e.g. blood/viscous in a reference
/// trace) reads as NaN.
using TraceRow = StepReport;

/// Reads a trace CSV (ours, MuJoCo's reference, or measured data — docs/scenario.md "Trace CSV",
/// docs/calibration.md). Required columns: t, f_collision, f_friction (any order, never empty);
/// the other columns of trace_header() are optional (absent or empty: NaN; contacts: 0);
/// unknown columns are ignored. Throws InputError naming file, line and column for missing or
/// duplicate columns, unparsable or non-finite numbers, wrong field counts, non-monotone t.
/// With `instrument` = k >= 0 it reads instrument k of a set trace (docs/output-files.md "Trace
/// of an instrument set"): the same columns with the suffix _k, t without.
/// With `require_forces` false, only t is required (a set trace's other instruments, of which
/// only the motion is read).
std::vector<TraceRow> read_trace_csv(const std::string& path, int instrument = -1,
                                     bool require_forces = true);

}  // namespace af
