// `angioforce reference`: the scenario simulated by the independent MuJoCo reference engine
// (docs/reference-engine.md); writes a trace with the columns of `simulate`, blood, viscous and
// fused left empty (MuJoCo simulates no flow).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/calib/svg_plot.hpp"
#include "angioforce/calib/weights_json.hpp"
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
  int wall_sides = 12;
  bool all_faces = false;
  bool full_short_pieces = false;
  bool fixed_contacts = false;
  bool no_access_clamp = false;
  bool snap_reentry = false;
  bool newton = false;
  bool implicit_damping = false;
  double sheath_clearance = -1.0;  // [m] < 0: the default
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
  opt.wall_sides = o.wall_sides;
  opt.one_face_per_capsule = !o.all_faces;
  opt.scale_short_pieces = !o.full_short_pieces;
  opt.contacts_by_rod_length = !o.fixed_contacts;
  opt.clamp_at_access = !o.no_access_clamp;
  opt.ease_reentry = !o.snap_reentry;
  opt.newton_solver = o.newton;
  opt.implicit_damping = o.implicit_damping;
  if (o.sheath_clearance >= 0.0) {
    if (!(o.sheath_clearance > 0.0))
      throw InputError("reference: --sheath-clearance must be > 0 m");
    opt.sheath_clearance = o.sheath_clearance;
  }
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

// `reference-compare`: several traces of the same trajectory (a convergence study, or ours
// against a reference) on the last one's time base: per force, the mean, the peak and the mean
// |difference| from the last trace as a share of its mean; and one SVG per force
struct CompareOptions {
  std::vector<std::string> traces;
  std::vector<std::string> labels;
  std::string svg_dir;
};

double interp_at(const std::vector<TraceRow>& rows, double StepReport::*col, double t) {
  if (t <= rows.front().t) return rows.front().*col;
  if (t >= rows.back().t) return rows.back().*col;
  const auto it = std::upper_bound(rows.begin(), rows.end(), t,
                                   [](double x, const TraceRow& r) { return x < r.t; });
  const TraceRow& b = *it;
  const TraceRow& a = *(it - 1);
  const double w = (t - a.t) / (b.t - a.t);
  return a.*col + w * (b.*col - a.*col);
}

void run_compare(const CompareOptions& o) {
  if (o.traces.size() < 2) throw InputError("reference-compare: give at least two --traces");
  if (!o.labels.empty() && o.labels.size() != o.traces.size())
    throw InputError("reference-compare: " + std::to_string(o.labels.size()) + " --labels for " +
                     std::to_string(o.traces.size()) + " --traces");
  std::vector<std::vector<TraceRow>> rows;
  for (const std::string& f : o.traces) {
    rows.push_back(read_trace_csv(f));
    if (rows.back().size() < 2) throw InputError(f + ": fewer than 2 rows");
  }
  const std::vector<TraceRow>& base = rows.back();
  struct Col {
    const char* name;
    double StepReport::*col;
  };
  const Col cols[] = {{"f_collision", &StepReport::f_collision},
                      {"f_friction", &StepReport::f_friction},
                      {"f_proximal", &StepReport::f_proximal}};
  std::printf(
      "| trace | force | mean [mN] | peak [mN] | mean |diff| to last [mN] | share of last mean |\n"
      "|---|---|---|---|---|---|\n");
  for (const Col& c : cols) {
    double last_mean = 0.0;
    for (const TraceRow& r : base) last_mean += r.*(c.col);
    last_mean /= static_cast<double>(base.size());
    calib::PlotSpec p;
    p.id = std::string("compare-") + c.name;
    p.title = std::string(c.name) + " over time";
    p.x_label = "time t [s]";
    p.y_label = std::string(c.name) + " [mN]";
    p.y_from_zero = true;
    static const char* kColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                    "#9467bd", "#8c564b", "#111111"};
    for (std::size_t k = 0; k < rows.size(); ++k) {
      double sum = 0.0, peak = 0.0, diff = 0.0;
      std::vector<double> t, y;
      for (const TraceRow& r : base) {
        const double v = interp_at(rows[k], c.col, r.t);
        if (!std::isfinite(v))
          throw InputError(o.traces[k] + ": " + c.name + " is empty or not finite");
        sum += v;
        peak = std::max(peak, std::abs(v));
        diff += std::abs(v - r.*(c.col));
        t.push_back(r.t);
        y.push_back(1e3 * v);
      }
      const double n = static_cast<double>(base.size());
      const std::string label = o.labels.empty() ? o.traces[k] : o.labels[k];
      std::printf("| %s | %s | %.1f | %.1f | %.1f | %.1f %% |\n", label.c_str(), c.name,
                  1e3 * sum / n, 1e3 * peak, 1e3 * diff / n,
                  last_mean != 0.0 ? 100.0 * diff / n / std::abs(last_mean) : 0.0);
      const bool last = k + 1 == rows.size();
      p.series.push_back({label, std::move(t), std::move(y), last ? "#111111" : kColors[k % 6],
                          false, last ? 1.8 : 1.4});
    }
    if (!o.svg_dir.empty()) {
      write_file_atomic((std::filesystem::path(o.svg_dir) / (p.id + ".svg")).string(),
                        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + calib::svg_line_plot(p),
                        /*create_dirs=*/true);
    }
  }
}

}  // namespace

void register_reference(CLI::App& app) {
  {
    auto c = std::make_shared<CompareOptions>();
    CLI::App* cmd = app.add_subcommand(
        "reference-compare",
        "compare traces of one trajectory (e.g. a reference convergence study) on the last one's "
        "time base: mean, peak and mean |difference| of f_collision, f_friction, f_proximal");
    cmd->add_option("--traces", c->traces, "trace CSVs, the finest (the comparison base) last")
        ->required()
        ->delimiter(',');
    cmd->add_option("--labels", c->labels, "a label per trace")->delimiter(',');
    cmd->add_option("--svg-dir", c->svg_dir, "write compare-<force>.svg figures here");
    cmd->callback([c] { run_compare(*c); });
  }
  // shared_ptr: the options must outlive this function, owned by the callback CLI11 keeps
  auto o = std::make_shared<ReferenceCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reference",
      "simulate a scenario in the independent MuJoCo reference engine and write its trace");
  cmd->add_option("--scenario", o->scenario, "built-in scenario name or scenario JSON file")
      ->required();
  cmd->add_option("--trajectory", o->trajectory, "trajectory CSV (t,insertion,rotation)");
  cmd->add_option("--out", o->out, "trace CSV to write")->required();
  cmd->add_option("--segments", o->segments, "capsules in the MuJoCo chain (2..400)")
      ->check(CLI::Range(2, 400));
  cmd->add_option("--wall-sides", o->wall_sides, "boxes per wall ring (6..64)")
      ->check(CLI::Range(6, 64));
  cmd->add_flag("--all-faces", o->all_faces,
                "let a capsule touch every wall face it reaches (default: only the face whose "
                "sector holds it, one normal per element as in our engine)");
  cmd->add_flag("--full-short-pieces", o->full_short_pieces,
                "give wall pieces shorter than a capsule the full per-contact stiffness "
                "(with --fixed-contacts; otherwise scaled by piece length / capsule length)");
  cmd->add_flag("--fixed-contacts", o->fixed_contacts,
                "give every wall contact the fixed half of a capsule's stiffness of the MJCF "
                "(default: each contact carries the wall stiffness of the rod length it stands "
                "for)");
  cmd->add_flag("--no-access-clamp", o->no_access_clamp,
                "leave the chain behind the access point to the sheath's contacts (default: its "
                "joints are held straight there, as our engine clamps the rod)");
  cmd->add_flag("--snap-reentry", o->snap_reentry,
                "hold a joint that re-enters the sheath straight at once (default: at its angle "
                "of entry, eased to 0 over one capsule length behind the access point)");
  cmd->add_flag("--newton", o->newton,
                "MuJoCo's Newton solver (default: conjugate gradient, the same solution to "
                "1e-10 at a fraction of the cost for long chains)");
  cmd->add_flag("--implicit-damping", o->implicit_damping,
                "MuJoCo's implicit joint damping (default: the same damping applied explicitly, "
                "without a second mass-matrix factorization per step)");
  cmd->add_option("--sheath-clearance", o->sheath_clearance,
                  "radial play of the chain in the straight sheath [m] (default 3e-4)");
  cmd->add_option("--set", o->overrides, "scenario override key.path=value (repeatable)");
  cmd->add_option("--speed", o->speed, "constant insertion speed [m/s] (with --duration)");
  cmd->add_option("--duration", o->duration, "duration of the constant-speed push [s]");
  cmd->add_option("--record-every", o->record_every, "keep every k-th step")
      ->check(CLI::PositiveNumber);
  cmd->callback([o] { run_reference_cmd(*o); });
}

}  // namespace af::cli
