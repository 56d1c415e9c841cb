// `angioforce reference`: the scenario simulated by the independent MuJoCo reference engine
// (docs/reference-engine.md); writes a trace with the columns of `simulate`, blood, viscous and
// fused left empty (MuJoCo simulates no flow).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/output/output_file.hpp"
#include "angioforce/reference/reference.hpp"
#include "commands.hpp"

namespace af::cli {
namespace {

struct ReferenceCliOptions {
  std::string scenario;
  std::string trajectory;
  std::string out;
  std::vector<std::string> overrides;
  int segments = 30;
  int record_every = 1;
  double speed = 0.0;     // [m/s]
  double duration = 0.0;  // [s]
};

void run_reference_cmd(const ReferenceCliOptions& o) {
  (void)plan_output(o.out);  // fail before the run when the trace cannot be written there
  const Scenario sc = load_scenario(o.scenario, o.overrides);
  // the trajectory: a CSV, a constant-speed push, or the scenario's own
  Trajectory traj;
  if (!o.trajectory.empty()) {
    if (o.speed != 0.0 || o.duration != 0.0)
      throw InputError("reference: give either --trajectory or --speed/--duration, not both");
    traj = load_trajectory_csv(o.trajectory);
  } else if (o.speed != 0.0 || o.duration != 0.0) {
    if (!(o.duration > 0.0))
      throw InputError("reference: --duration = " + std::to_string(o.duration) + " s must be > 0");
    traj = make_constant_speed(o.speed, o.duration);
  } else if (sc.trajectory) {
    traj = *sc.trajectory;
  } else {
    throw InputError("reference: scenario '" + sc.name +
                     "' has no trajectory; give --trajectory T.csv or --speed V --duration S");
  }

  const Model m = build_model(sc.spec);
  ReferenceOptions opt;
  opt.n_segments = o.segments;
  opt.record_every = o.record_every;
  const bool tty = isatty(fileno(stderr)) != 0;
  if (tty)
    opt.progress = [](double f) {
      std::fprintf(stderr, "\rangioforce: reference %5.1f %%", 100.0 * f);
      if (f >= 1.0) std::fprintf(stderr, "\n");
    };
  const auto t_start = std::chrono::steady_clock::now();
  const std::vector<StepReport> reports = run_reference(m, traj, opt);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  write_trace_csv(o.out, reports);
  std::fprintf(stderr,
               "angioforce: wrote %s (%zu rows, %d segments, %.3g s simulated in %.3g s wall)\n",
               o.out.c_str(), reports.size(), o.segments, traj.duration() - traj.t.front(), wall);
}

}  // namespace

void register_reference(CLI::App& app) {
  // shared_ptr: the options must outlive this function, owned by the callback CLI11 keeps
  auto o = std::make_shared<ReferenceCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reference",
      "simulate a scenario in the independent MuJoCo reference engine and write its trace");
  cmd->add_option("--scenario", o->scenario, "built-in scenario name or scenario JSON file")
      ->required();
  cmd->add_option("--trajectory", o->trajectory, "trajectory CSV (t,insertion,rotation)");
  cmd->add_option("--out", o->out, "trace CSV to write")->required();
  cmd->add_option("--segments", o->segments, "capsules in the MuJoCo chain (2..90)")
      ->check(CLI::Range(2, 90));
  cmd->add_option("--set", o->overrides, "scenario override key.path=value (repeatable)");
  cmd->add_option("--speed", o->speed, "constant insertion speed [m/s] (with --duration)");
  cmd->add_option("--duration", o->duration, "duration of the constant-speed push [s]");
  cmd->add_option("--record-every", o->record_every, "keep every k-th step")
      ->check(CLI::PositiveNumber);
  cmd->callback([o] { run_reference_cmd(*o); });
}

}  // namespace af::cli
