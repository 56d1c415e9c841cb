// The whole calibration run through files and our engine, on tiny synthetic references.
#include "angioforce/calib/run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "angioforce/calib/report.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/sim/coaxial.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::vector<std::string> kCoarse = {"instrument.n_nodes=40"};

std::string tmp_path(const std::string& name) {
  return std::string(AF_BINARY_DIR) + "/test-calib-run-" + name;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// our own engine on `traj` in the bend scenario, coarse
std::vector<StepReport> our_run(const Trajectory& traj) {
  const Scenario s = load_scenario("bend", kCoarse);
  return simulate(build_model(s.spec), traj);
}

// a reference made from our run: collision scaled by 0.8 plus noise, friction by 1.3 plus
// noise, blood/viscous/f_sum empty; written as a trace CSV
std::vector<StepReport> make_reference(const std::vector<StepReport>& ours, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<StepReport> ref = ours;
  for (StepReport& r : ref) {
    r.f_collision = 0.8 * r.f_collision + 1e-3 * unit(rng);
    r.f_friction = 1.3 * r.f_friction + 0.5e-3 * unit(rng);
    r.f_blood = r.f_viscous = r.f_sum = r.f_fused = kNaN;
  }
  return ref;
}

Trajectory push(double speed, double duration) {
  Trajectory t;
  t.t = {0.0, duration};
  t.insertion = {0.0, speed * duration};
  t.rotation = {0.0, 0.0};
  return t;
}

TEST(CalibRun, FromFilesMatchesTheDirectComputation) {
  // the pipeline re-derives the trajectory from the file, re-runs our (deterministic) engine
  // and aligns: its sigma_i^2 must equal the MSE computed here from the same run
  const Trajectory traj = push(0.02, 3.0);
  const std::vector<StepReport> ours = our_run(traj);
  ASSERT_GT(ours.size(), 100u);
  const std::vector<StepReport> ref = make_reference(ours, 1);
  const std::string train = tmp_path("train.csv");
  write_trace_csv(train, ref);
  const std::string test = tmp_path("test.csv");
  write_trace_csv(test, make_reference(our_run(push(0.03, 2.0)), 2));

  CalibConfig cfg;
  cfg.scenario = "bend";
  cfg.overrides = kCoarse;
  cfg.train = {train};
  cfg.test = {test};
  const CalibRun run = run_calibration(cfg);
  ASSERT_EQ(run.traces.size(), 2u);
  const std::vector<TraceRow> ref_read = read_trace_csv(train);
  double mse_c = 0.0, mse_f = 0.0;
  for (std::size_t k = 0; k < ours.size(); ++k) {
    mse_c += std::pow(ours[k].f_collision - ref_read[k].f_collision, 2);
    mse_f += std::pow(ours[k].f_friction - ref_read[k].f_friction, 2);
  }
  mse_c /= static_cast<double>(ours.size());
  mse_f /= static_cast<double>(ours.size());
  EXPECT_NEAR(run.result.variance[0], mse_c, 1e-9 * mse_c);
  EXPECT_NEAR(run.result.variance[1], mse_f, 1e-9 * mse_f);
  EXPECT_TRUE(run.result.used[0] && run.result.used[1]);
  EXPECT_FALSE(run.result.used[2] || run.result.used[3]);
  ASSERT_TRUE(run.result.test.has_value());
  EXPECT_EQ(run.provenance.n_nodes, 40);
  // f_proximal of the reference is ours unchanged: the replay from t = 0 reproduces it exactly
  ASSERT_TRUE(run.result.train.proximal.has_value());
  EXPECT_LT(run.result.train.proximal->max_abs, 1e-12);
  // the instrument touched the wall in the bend: the calibration saw real contact forces
  double max_fc = 0.0;
  for (const auto& r : ours) max_fc = std::max(max_fc, r.f_collision);
  EXPECT_GT(max_fc, 1e-3);

  // the report builds from this short run
  const auto doc = weights_to_json(run.result, run.provenance);
  const std::string dir = tmp_path("report");
  std::filesystem::remove_all(dir);
  write_report(dir, run.result, run.traces, doc);
  EXPECT_TRUE(std::filesystem::exists(dir + "/index.html"));
}

std::string run_error(const std::string& csv_text) {
  const std::string path = tmp_path("bad.csv");
  write_text(path, csv_text);
  CalibConfig cfg;
  cfg.scenario = "bend";
  cfg.overrides = kCoarse;
  cfg.train = {path};
  try {
    run_calibration(cfg);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CalibRun, BadReferenceFilesGiveClearErrors) {
  const std::string p = tmp_path("bad.csv");
  // missing column
  std::string m = run_error("t,insertion,f_collision\n0,0,0\n0.1,0.001,0\n");
  EXPECT_NE(m.find(p), std::string::npos) << m;
  EXPECT_NE(m.find("f_friction"), std::string::npos) << m;
  // NaN in a row
  m = run_error("t,insertion,f_collision,f_friction\n0,0,0,0\n0.1,0.001,nan,0\n");
  EXPECT_NE(m.find(p + ":3"), std::string::npos) << m;
  // a component with a hole in one row
  m = run_error(
      "t,insertion,f_collision,f_friction,f_proximal\n0,0,0,0,1\n0.1,0.001,0,0,\n"
      "0.2,0.002,0,0,1\n");
  EXPECT_NE(m.find("row 2 (t = 0.1 s): f_proximal is empty"), std::string::npos) << m;
  // no insertion: no trajectory to replay
  m = run_error("t,f_collision,f_friction\n0,0,0\n0.1,0,0\n");
  EXPECT_NE(m.find("insertion is missing"), std::string::npos) << m;
  // time going backwards
  m = run_error("t,insertion,f_collision,f_friction\n0,0,0,0\n0.2,0.001,0,0\n0.1,0.002,0,0\n");
  EXPECT_NE(m.find(p + ":4"), std::string::npos) << m;
  // missing file
  m = run_error("");
  CalibConfig cfg;
  cfg.scenario = "bend";
  cfg.train = {"/nonexistent/ref.csv"};
  try {
    run_calibration(cfg);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ref.csv"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------
// an instrument set: per-instrument references, per-instrument weights

// a catheter over a wire in the paper's bend, coarse; `wire_fusion` is instruments[1]'s own
// fusion object ("" for none)
std::string set_scenario(const std::string& wire_fusion) {
  return R"({"name": "bend-set",
    "vessel": {"type": "bend", "inlet_length_m": 0.02, "bend_radius_m": 0.03,
               "bend_angle_rad": 0.5235987755982988, "outlet_length_m": 0.08,
               "radius_m": 0.004, "wall_thickness_m": 0.0004},
    "instruments": [
      {"preset": "catheter-5fr", "length_m": 0.2, "n_nodes": 40},
      {"preset": "guidewire-035", "length_m": 0.25, "n_nodes": 40)" +
         (wire_fusion.empty() ? std::string() : ", \"fusion\": " + wire_fusion) + R"(}],
    "fusion": {"weights": {"collision": 0.856, "friction": 0.144}}})";
}

// the catheter pushed at 20 mm/s, the wire at 30 mm/s ahead of it
std::vector<Trajectory> set_push(double duration) {
  Trajectory c = push(0.02, duration), w = push(0.03, duration);
  return {c, w};
}

// a set reference from our set run, as an engine without blood or viscous forces would give it:
// instrument k's collision scaled by 0.8 and friction by 1.3, the other one's by 1.1 and 0.9,
// each plus noise
std::vector<CoaxialStepReport> set_reference(std::vector<CoaxialStepReport> r, int k,
                                             std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (CoaxialStepReport& x : r) {
    for (std::size_t j = 0; j < x.instrument.size(); ++j) {
      StepReport& s = x.instrument[j];
      const bool own = static_cast<int>(j) == k;
      s.f_collision = (own ? 0.8 : 1.1) * s.f_collision + 1e-3 * unit(rng);
      s.f_friction = (own ? 1.3 : 0.9) * s.f_friction + 0.5e-3 * unit(rng);
      s.f_blood = s.f_viscous = s.f_sum = s.f_fused = kNaN;
    }
  }
  return r;
}

std::string set_scenario_file(const std::string& name, const std::string& wire_fusion) {
  const std::string path = tmp_path(name);
  write_text(path, set_scenario(wire_fusion));
  return path;
}

TEST(CalibRun, AnInstrumentOfASetCalibratesOnItsOwnColumns) {
  const std::string scen = set_scenario_file("set.json", "");
  const Scenario sc = load_scenario(scen);
  ASSERT_TRUE(sc.coaxial_set());
  const CoaxialModel model = build_coaxial_model(coaxial_spec_of(sc));
  const std::vector<CoaxialStepReport> ours = simulate(model, set_push(3.0));
  ASSERT_GT(ours.size(), 100u);
  const std::string train = tmp_path("set-train.csv");
  write_set_trace_csv(train, set_reference(ours, 1, 7));

  for (int k : {0, 1}) {
    CalibConfig cfg;
    cfg.scenario = scen;
    cfg.train = {train};
    cfg.instrument = k;
    const CalibRun run = run_calibration(cfg);
    // sigma_i^2 is the MSE of instrument k's own columns against our replay of the whole set
    const std::vector<TraceRow> ref = read_trace_csv(train, k);
    ASSERT_EQ(ref.size(), ours.size());
    double mse_c = 0.0, mse_f = 0.0;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      const StepReport& o = ours[i].instrument[static_cast<std::size_t>(k)];
      mse_c += std::pow(o.f_collision - ref[i].f_collision, 2);
      mse_f += std::pow(o.f_friction - ref[i].f_friction, 2);
    }
    mse_c /= static_cast<double>(ours.size());
    mse_f /= static_cast<double>(ours.size());
    EXPECT_EQ(run.provenance.instrument_index, k);
    EXPECT_EQ(run.provenance.instrument, sc.instruments[static_cast<std::size_t>(k)].name);
    EXPECT_EQ(run.provenance.n_nodes, 40);
    // the wire touched the wall: the noise alone would give 1e-6 N^2
    if (k == 1) {
      EXPECT_GT(mse_c, 2e-6);
    }
    EXPECT_NEAR(run.result.variance[0], mse_c, 1e-9 * mse_c);
    EXPECT_NEAR(run.result.variance[1], mse_f, 1e-9 * mse_f);
    // eq. 16 from those variances
    EXPECT_NEAR(run.result.weights.w[0], (1 / mse_c) / (1 / mse_c + 1 / mse_f), 1e-9);
    EXPECT_EQ(weights_to_json(run.result, run.provenance)["provenance"]["instrument_index"], k);
  }
}

TEST(CalibRun, WeightsCalibratedForTheWireAreWhatItsFusedForceUses) {
  // calibrate instrument 1, then load the weights as instruments[1].fusion.weights_file: the
  // wire's f_fused is sum W_i F_i with them, the catheter keeps the scenario's weights
  const std::string scen = set_scenario_file("set2.json", "");
  const Scenario sc = load_scenario(scen);
  const std::vector<CoaxialStepReport> ours =
      simulate(build_coaxial_model(coaxial_spec_of(sc)), set_push(2.0));
  const std::string train = tmp_path("set2-train.csv");
  write_set_trace_csv(train, set_reference(ours, 1, 11));
  CalibConfig cfg;
  cfg.scenario = scen;
  cfg.train = {train};
  cfg.instrument = 1;
  const CalibRun run = run_calibration(cfg);
  const std::string weights = tmp_path("set2-weights.json");
  write_text(weights, weights_to_json(run.result, run.provenance).dump(2));

  const Scenario with =
      load_scenario(set_scenario_file("set3.json", "{\"weights_file\": \"" + weights + "\"}"));
  ASSERT_EQ(with.instrument_fusion.size(), 2u);
  EXPECT_DOUBLE_EQ(with.instrument_fusion[1].w[0], run.result.weights.w[0]);
  EXPECT_DOUBLE_EQ(with.instrument_fusion[0].w[0], 0.856);
  const CoaxialSpec cs = coaxial_spec_of(with);
  EXPECT_DOUBLE_EQ(cs.instruments[1].fusion.w[1], run.result.weights.w[1]);
  const std::vector<CoaxialStepReport> r = simulate(build_coaxial_model(cs), set_push(2.0));
  double max_fused = 0.0;
  for (const CoaxialStepReport& x : r) {
    const StepReport& w = x.instrument[1];
    const double expect =
        run.result.weights.w[0] * w.f_collision + run.result.weights.w[1] * w.f_friction;
    ASSERT_NEAR(w.f_fused, expect, 1e-12 + 1e-12 * std::abs(expect)) << "t = " << w.t;
    const StepReport& c = x.instrument[0];
    ASSERT_NEAR(c.f_fused, 0.856 * c.f_collision + 0.144 * c.f_friction,
                1e-12 + 1e-12 * std::abs(c.f_fused));
    max_fused = std::max(max_fused, w.f_fused);
  }
  EXPECT_GT(max_fused, 1e-3);  // the wire was in contact: the check saw real forces
}

TEST(CalibRun, ASetNeedsAValidInstrumentIndex) {
  const std::string scen = set_scenario_file("set4.json", "");
  auto error_of = [&](const std::string& scenario, int k) {
    CalibConfig cfg;
    cfg.scenario = scenario;
    cfg.overrides = scenario == "bend" ? kCoarse : std::vector<std::string>{};
    cfg.train = {tmp_path("set-train.csv")};
    cfg.instrument = k;
    try {
      run_calibration(cfg);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(scen, -1).find("give --instrument K with K in 0..1"), std::string::npos)
      << error_of(scen, -1);
  EXPECT_NE(error_of(scen, 2).find("give --instrument K"), std::string::npos);
  EXPECT_NE(error_of("bend", 0).find("has a single instrument"), std::string::npos)
      << error_of("bend", 0);
  // a single-instrument trace given for a set names the missing suffixed column
  const std::string single = tmp_path("single.csv");
  write_text(single, "t,insertion,f_collision,f_friction\n0,0,0,0\n0.1,0.001,0,0\n");
  CalibConfig cfg;
  cfg.scenario = scen;
  cfg.train = {single};
  cfg.instrument = 1;
  try {
    run_calibration(cfg);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(single + ":1: missing required column f_collision_1"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace af::calib
