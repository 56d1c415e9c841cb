#pragma once
// Ranges of the scenario and trajectory keys that have no physical bound of their own (the model's
// own ranges, such as sim.dt_s, are in angioforce/sim/model.hpp): generous
// for any real procedure, far from values that overflow, stall or exhaust memory. One place for
// the readers; docs/scenario.md ("Ranges") and docs/scenario.schema.json state the same numbers
// and tests/io/scenario_test.cpp checks that the schema agrees.

namespace af::io_detail {

constexpr double kMaxInstrumentLength = 10.0;  // [m] instrument.length_m (exchange wires: 3 m)
constexpr double kMaxSpeed = 1.0;        // [m/s] |trajectory.speed_m_s|, 10x the clinical 0.1 m/s
constexpr double kMaxDuration = 3600.0;  // [s] trajectory.duration_s and a trajectory's last t
constexpr double kMaxInsertion = kMaxInstrumentLength;  // [m] |insertion| in any trajectory
constexpr double kMaxRotation = 6283.185307179586;      // [rad] |rotation|: 1000 turns

}  // namespace af::io_detail
