// The calibration run: scenario + reference traces -> our engine on each trajectory -> aligned
// traces -> calibration result.
#include "angioforce/calib/run.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/sim/coaxial.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af::calib {

Trajectory trajectory_of(const std::vector<StepReport>& reference, const std::string& name) {
  // t and insertion are required, rotation may be absent (an insertion-only rig): then 0
  Trajectory traj;
  if (reference.size() < 2)
    throw InputError(name + ": reference has " + std::to_string(reference.size()) +
                     " rows, need at least 2");
  const bool has_rotation = std::isfinite(reference.front().rotation);
  for (std::size_t k = 0; k < reference.size(); ++k) {
    const StepReport& r = reference[k];
    if (!std::isfinite(r.insertion))
      throw InputError(name + ": row " + std::to_string(k + 1) +
                       ": insertion is missing or empty; the reference's t, insertion "
                       "(and rotation) columns give the trajectory to replay");
    if (has_rotation != std::isfinite(r.rotation))
      throw InputError(name + ": row " + std::to_string(k + 1) +
                       ": rotation is empty in some rows only");
    traj.t.push_back(r.t);
    traj.insertion.push_back(r.insertion);
    traj.rotation.push_back(has_rotation ? r.rotation : 0.0);
  }
  // a reference that starts one sample after t = 0 (an engine that reports after each step)
  // is replayed from t = 0 with its motion extrapolated back linearly, so that both runs start
  // from the same rest state instead of ours being fed to the first sample's insertion
  const double t0 = traj.t[0], dt0 = traj.t[1] - traj.t[0];
  if (t0 > 0.0 && t0 <= 1.01 * dt0) {
    auto back = [&](const std::vector<double>& v) {
      const double x = v[0] - (v[1] - v[0]) / dt0 * t0;
      return std::abs(x) < 1e-12 ? 0.0 : x;
    };
    traj.insertion.insert(traj.insertion.begin(), back(traj.insertion));
    traj.rotation.insert(traj.rotation.begin(), back(traj.rotation));
    traj.t.insert(traj.t.begin(), 0.0);
  }
  try {
    validate(traj);
  } catch (const std::invalid_argument& e) {
    throw InputError(name + ": trajectory: " + e.what());
  }
  return traj;
}

namespace {

// what weights.json records of the run: the scenario, the files and the calibrated model
Provenance provenance_of(const CalibConfig& cfg, const Scenario& scen,
                         const std::string& instrument, int n_nodes) {
  Provenance p;
  p.scenario = scen.name;
  p.scenario_source = scen.source;
  p.overrides = cfg.overrides;
  p.train = cfg.train;
  p.test = cfg.test;
  p.instrument = instrument;
  p.n_nodes = n_nodes;
  p.dt = scen.spec.dt;
  return p;
}

// an instrument set: every reference is a set trace; all instruments' motion is replayed in the
// coaxial model, and instrument k's forces are compared with the reference's columns _k
CalibRun run_set_calibration(const CalibConfig& cfg, const Scenario& scen) {
  const int n = static_cast<int>(scen.instruments.size());
  const int k = cfg.instrument;
  if (k < 0 || k >= n)
    throw InputError("calibrate: " + scen.name + " has an instrument set of " + std::to_string(n) +
                     "; give --instrument K with K in 0.." + std::to_string(n - 1) +
                     " (0 the outer one)");
  const CoaxialModel model = build_coaxial_model(coaxial_spec_of(scen));

  CalibRun run;
  run.provenance = provenance_of(cfg, scen, scen.instruments[static_cast<std::size_t>(k)].name,
                                 model.models[static_cast<std::size_t>(k)].n_nodes);
  run.provenance.instrument_index = k;

  auto add = [&](const std::string& path, bool held_out) {
    const std::vector<TraceRow> ref = read_trace_csv(path, k);
    std::vector<Trajectory> set;
    for (int j = 0; j < n; ++j) {
      const std::string name = path + " (instrument " + std::to_string(j) + ")";
      set.push_back(j == k ? trajectory_of(ref, name)
                           : trajectory_of(read_trace_csv(path, j, false), name));
    }
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "%s: running %s on %s trajectory (%.2f s, %zu samples), instrument %d of %d",
                  path.c_str(), scen.name.c_str(), held_out ? "held-out" : "training",
                  set[0].duration() - set[0].t.front(), ref.size(), k, n);
    if (cfg.log) cfg.log(msg);
    const std::vector<CoaxialStepReport> reports = simulate(model, set);
    std::vector<StepReport> ours;
    ours.reserve(reports.size());
    for (const CoaxialStepReport& r : reports)
      ours.push_back(r.instrument[static_cast<std::size_t>(k)]);
    run.traces.push_back(align_trace(ref, ours, path, held_out));
  };
  for (const std::string& f : cfg.train) add(f, false);
  for (const std::string& f : cfg.test) add(f, true);
  run.result = calibrate(run.traces);
  return run;
}

}  // namespace

CalibRun run_calibration(const CalibConfig& cfg) {
  auto log = [&](const std::string& s) {
    if (cfg.log) cfg.log(s);
  };
  if (cfg.train.empty()) throw InputError("calibrate: no training reference (--train)");

  // the model, once, for every trajectory
  const Scenario scen = load_scenario(cfg.scenario, cfg.overrides);
  if (scen.coaxial_set()) return run_set_calibration(cfg, scen);
  if (cfg.instrument >= 0)
    throw InputError("calibrate: --instrument " + std::to_string(cfg.instrument) + ": " +
                     scen.name + " has a single instrument, not an instrument set");
  const Model model = build_model(scen.spec);

  CalibRun run;
  run.provenance = provenance_of(cfg, scen, scen.spec.instrument.name, model.n_nodes);

  // each reference: read, replay its trajectory in our engine, align
  auto add = [&](const std::string& path, bool held_out) {
    const std::vector<TraceRow> ref = read_trace_csv(path);
    const Trajectory traj = trajectory_of(ref, path);
    char msg[256];
    std::snprintf(msg, sizeof msg, "%s: running %s on %s trajectory (%.2f s, %zu samples)",
                  path.c_str(), scen.name.c_str(), held_out ? "held-out" : "training",
                  traj.duration() - traj.t.front(), ref.size());
    log(msg);
    const std::vector<StepReport> ours = simulate(model, traj);
    run.traces.push_back(align_trace(ref, ours, path, held_out));
  };
  for (const std::string& f : cfg.train) add(f, false);
  for (const std::string& f : cfg.test) add(f, true);

  run.result = calibrate(run.traces);
  return run;
}

}  // namespace af::calib
