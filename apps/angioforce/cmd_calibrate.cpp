// `angioforce calibrate`: fusion weights from reference traces (paper eq. 14-16), least-squares
// gains, errors on training and held-out traces, weights.json and the HTML report.
// docs/calibration.md describes the method and the formats.
#include <cstdio>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/calib/report.hpp"
#include "angioforce/calib/run.hpp"
#include "angioforce/calib/weights_json.hpp"
#include "commands.hpp"

namespace af::cli {

namespace {

struct CalibrateOptions {
  std::string scenario;
  std::vector<std::string> train;
  std::vector<std::string> test;
  std::string out;
  std::string report;
  std::vector<std::string> overrides;
  int instrument = -1;
};

void print_stats(const char* set, const char* what, const calib::ErrorStats& e) {
  std::printf("  %-9s %-14s mean |e| %9.3f mN   max |e| %9.3f mN   rms %9.3f mN\n", set, what,
              1e3 * e.mean_abs, 1e3 * e.max_abs, 1e3 * e.rms);
}

void run_calibrate(const CalibrateOptions& o) {
  // every output path is checked before the run, and nothing is written unless the whole run
  // succeeded; weights.json and the report are then written as one (docs/output-files.md)
  (void)plan_output(o.out, true);
  if (!o.report.empty()) check_output_dir(o.report);
  calib::CalibConfig cfg;
  cfg.scenario = o.scenario;
  cfg.overrides = o.overrides;
  cfg.train = o.train;
  cfg.test = o.test;
  cfg.instrument = o.instrument;
  cfg.log = [](const std::string& s) { std::fprintf(stderr, "angioforce: %s\n", s.c_str()); };
  const calib::CalibRun run = calib::run_calibration(cfg);
  const nlohmann::json doc = calib::weights_to_json(run.result, run.provenance);

  // weights.json (its folder created if missing) and the report from the same document
  std::vector<OutputText> files{{o.out, doc.dump(2) + "\n"}};
  if (!o.report.empty()) {
    std::vector<OutputText> report = calib::render_report(o.report, run.result, run.traces, doc);
    files.insert(files.end(), std::make_move_iterator(report.begin()),
                 std::make_move_iterator(report.end()));
  }
  write_files_atomic(files, true);
  std::fprintf(stderr, "angioforce: wrote %s\n", o.out.c_str());
  if (!o.report.empty())
    std::fprintf(stderr, "angioforce: wrote %s/index.html\n", o.report.c_str());

  // summary
  const calib::CalibResult& r = run.result;
  std::printf("fusion weights (eq. 16) from %zu training trace(s):\n", o.train.size());
  for (int i = 0; i < kNumComponents; ++i) {
    if (!r.used[i]) continue;
    std::printf("  %-9s W = %.4f   sigma^2 = %.4g N^2   least-squares gain = %.4f\n",
                component_name(i), r.weights.w[i], r.variance[i], r.gains[i]);
  }
  std::printf("  sigma^2_min (eq. 15) = %.4g N^2   (paper: W = 0.856 / 0.144)\n",
              r.weights.sigma2_min.value_or(0.0));
  std::printf(
      "errors of the total force against the reference (paper: 9.8 mN fused, 14 mN "
      "unfused):\n");
  print_stats("train", "fused", r.train.fused);
  print_stats("train", "unfused", r.train.unfused);
  print_stats("train", "least-squares", r.train.least_squares);
  if (r.test) {
    print_stats("held-out", "fused", r.test->fused);
    print_stats("held-out", "unfused", r.test->unfused);
    print_stats("held-out", "least-squares", r.test->least_squares);
  }
}

}  // namespace

void register_calibrate(CLI::App& app) {
  // shared_ptr: the options must outlive this function, owned by the callback CLI11 keeps
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Fusion weights from reference traces (paper eq. 14-16): run our engine on each "
      "reference's trajectory, compare, write weights.json and an HTML report");
  cmd->add_option("--scenario", o->scenario, "built-in scenario name or scenario JSON file")
      ->required();
  cmd->add_option("--train", o->train,
                  "reference trace CSVs to calibrate on, comma-separated (docs/calibration.md)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--test", o->test, "held-out reference trace CSVs, comma-separated")
      ->delimiter(',');
  cmd->add_option("--out", o->out, "weights.json to write")->required();
  cmd->add_option("--report", o->report, "directory for the HTML/SVG report");
  cmd->add_option("--instrument", o->instrument,
                  "for an instrument set: the instrument K to calibrate (0 the outer one); its "
                  "references are set traces, columns _K (docs/calibration.md)")
      ->check(CLI::Range(0, 2));
  cmd->add_option("--set", o->overrides,
                  "override a scenario parameter by its dotted JSON path, key.path=value "
                  "(repeatable)");
  cmd->callback([o]() { run_calibrate(*o); });
}

}  // namespace af::cli
