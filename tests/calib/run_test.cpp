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

}  // namespace
}  // namespace af::calib
