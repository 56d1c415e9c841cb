// `angioforce scenarios` and `angioforce simulate`: list the built-in scenarios; run one headless
// and write its trace CSV (docs/scenario.md).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/output/output_file.hpp"
#include "angioforce/sim/simulate.hpp"
#include "commands.hpp"

namespace af::cli {

namespace {

struct SimulateArgs {
  std::string scenario;
  std::string trajectory;
  std::string speed;  // kept as text: it becomes a --set value and is validated there
  std::string duration;
  std::string instrument;
  std::string dt;
  std::string weights;
  std::string nodes;
  std::vector<std::string> sets;
  std::string out;
};

std::string json_quoted(const std::string& s) { return nlohmann::json(s).dump(); }

std::string absolute(const std::string& path) {
  return std::filesystem::absolute(std::filesystem::path(path)).lexically_normal().string();
}

// The convenience flags become --set overrides, applied before the user's own --set (which
// therefore win); the scenario loader validates them all the same way.
std::vector<std::string> overrides_of(const SimulateArgs& a) {
  std::vector<std::string> o;
  if (!a.trajectory.empty() && (!a.speed.empty() || !a.duration.empty())) {
    throw std::invalid_argument("give --trajectory or --speed/--duration, not both");
  }
  if (!a.trajectory.empty()) {
    o.push_back("trajectory={}");
    o.push_back("trajectory.file=" + json_quoted(absolute(a.trajectory)));
  }
  if (!a.speed.empty() && !a.duration.empty()) o.push_back("trajectory={}");
  if (!a.speed.empty()) o.push_back("trajectory.speed_m_s=" + a.speed);
  if (!a.duration.empty()) o.push_back("trajectory.duration_s=" + a.duration);
  if (!a.instrument.empty()) {
    std::string preset = a.instrument;
    if (preset == "guidewire") preset = "paper-guidewire";
    if (preset == "catheter") preset = "paper-catheter";
    o.push_back("instrument.preset=" + json_quoted(preset));
  }
  if (!a.nodes.empty()) o.push_back("instrument.n_nodes=" + a.nodes);
  if (!a.dt.empty()) o.push_back("sim.dt_s=" + a.dt);
  if (!a.weights.empty()) {
    o.push_back("fusion={}");
    o.push_back("fusion.weights_file=" + json_quoted(absolute(a.weights)));
  }
  o.insert(o.end(), a.sets.begin(), a.sets.end());
  return o;
}

std::string describe_weights(const FusionWeights& w, const Scenario& sc) {
  std::string s;
  char buf[96];
  for (int i = 0; i < kNumComponents; ++i) {
    if (!w.used[i]) continue;
    std::snprintf(buf, sizeof buf, "%s%s %.6g", s.empty() ? "" : ", ", component_name(i), w.w[i]);
    s += buf;
  }
  if (w.sigma2_min) {
    std::snprintf(buf, sizeof buf, "; sigma2_min %.6g N^2", *w.sigma2_min);
    s += buf;
  }
  std::string source = w.source;
  if (source == "given") source = "fusion.weights of scenario " + sc.name;
  if (source == "variances") source = "fusion.variances_n2 of scenario " + sc.name;
  if (source == "paper") source = "the paper's defaults";
  return s + "  (from " + source + ")";
}

// A progress bar on stderr, redrawn only when the shown percentage changes.
struct ProgressBar {
  int shown = -1;
  void operator()(double fraction) {
    const int pct = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 100.0);
    if (pct == shown) return;
    shown = pct;
    constexpr int kWidth = 40;
    const int filled = pct * kWidth / 100;
    std::fprintf(stderr, "\r[%.*s%*s] %3d %%", filled, "########################################",
                 kWidth - filled, "", pct);
    std::fflush(stderr);
  }
};

// peak |x| and mean of one column
struct ColumnStats {
  double peak = 0.0;
  double mean = 0.0;
};

template <class F>
ColumnStats column_stats(const std::vector<StepReport>& r, F&& get) {
  ColumnStats s;
  for (const auto& x : r) {
    const double v = get(x);
    s.peak = std::max(s.peak, std::abs(v));
    s.mean += v;
  }
  if (!r.empty()) s.mean /= static_cast<double>(r.size());
  return s;
}

void print_summary(const Scenario& sc, const Model& m, const std::vector<StepReport>& r,
                   double duration, double wall_s, const std::string& out) {
  // contact window and events
  double t_first = -1.0;
  double t_last = -1.0;
  long n_excessive = 0;
  long n_faults = 0;
  int max_contacts = 0;
  for (const auto& x : r) {
    if (x.contacts > 0) {
      if (t_first < 0.0) t_first = x.t;
      t_last = x.t;
    }
    max_contacts = std::max(max_contacts, x.contacts);
    if (x.events & kEventExcessiveDeformation) ++n_excessive;
    if (x.events & kEventNonFinite) ++n_faults;
  }

  std::printf("\n%-22s %s (%s)\n", "scenario", sc.name.c_str(), sc.source.c_str());
  std::printf("%-22s %s, %d nodes, r = %.4g mm, length %.4g m\n", "instrument",
              m.spec.instrument.name.c_str(), m.n_nodes, m.spec.instrument.radius * 1e3,
              m.spec.instrument.length);
  std::printf("%-22s %.6g s, %zu steps of %.6g s\n", "simulated", duration, r.size(), m.spec.dt);
  std::printf("%-22s %.3f s (%.1fx real time)\n", "wall time", wall_s,
              wall_s > 0.0 ? duration / wall_s : 0.0);
  if (t_first >= 0.0) {
    std::printf("%-22s %.6g s .. %.6g s (at most %d nodes)\n", "contact", t_first, t_last,
                max_contacts);
  } else {
    std::printf("%-22s none\n", "contact");
  }
  std::printf("%-22s %ld steps\n", "excessive deformation", n_excessive);
  if (n_faults > 0) std::printf("%-22s %ld steps (forces zeroed)\n", "non-finite faults", n_faults);

  std::printf("\n%-16s %14s %14s\n", "column", "peak |x|", "mean");
  struct Col {
    const char* name;
    double (*get)(const StepReport&);
  };
  static constexpr Col kCols[] = {
      {"f_collision [N]", [](const StepReport& x) { return x.f_collision; }},
      {"f_friction [N]", [](const StepReport& x) { return x.f_friction; }},
      {"f_blood [N]", [](const StepReport& x) { return x.f_blood; }},
      {"f_viscous [N]", [](const StepReport& x) { return x.f_viscous; }},
      {"f_sum [N]", [](const StepReport& x) { return x.f_sum; }},
      {"f_fused [N]", [](const StepReport& x) { return x.f_fused; }},
      {"f_proximal [N]", [](const StepReport& x) { return x.f_proximal; }},
      {"torque [N m]", [](const StepReport& x) { return x.torque_proximal; }},
  };
  for (const Col& c : kCols) {
    const ColumnStats s = column_stats(r, c.get);
    std::printf("%-16s %14.6g %14.6g\n", c.name, s.peak, s.mean);
  }
  std::printf("\n%-22s %s (%zu rows)\n", "trace", out.c_str(), r.size());
}

// an instrument set (docs/scenario.md "Instrument sets"): one trace with columns per instrument
void run_simulate_set(const Scenario& sc, const std::string& out) {
  const CoaxialModel model = build_coaxial_model(coaxial_spec_of(sc));
  SimulateOptions opt;
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  auto bar = std::make_shared<ProgressBar>();
  if (tty) opt.progress = [bar](double f) { (*bar)(f); };
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<CoaxialStepReport> reports = simulate(model, sc.trajectories, opt);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fprintf(stderr, "\n");
  write_set_trace_csv(out, reports);
  const double duration = reports.empty() ? 0.0 : reports.back().instrument[0].t;
  std::printf("\n%-22s %s (%s)\n", "scenario", sc.name.c_str(), sc.source.c_str());
  std::printf("%-22s %.6g s, %zu steps of %.6g s, wall %.3f s\n", "simulated", duration,
              reports.size(), model.models[0].spec.dt, wall_s);
  std::printf("%-4s %-26s %6s %12s %12s %12s %12s %7s %6s\n", "k", "instrument", "nodes",
              "f_prox mean", "f_prox peak", "f_dev mean", "torque peak", "branch", "faults");
  for (int k = 0; k < model.size(); ++k) {
    double mean = 0.0, peak = 0.0, dev = 0.0, tq = 0.0;
    long faults = 0;
    for (const auto& r : reports) {
      const StepReport& x = r.instrument[k];
      mean += x.f_proximal;
      peak = std::max(peak, std::abs(x.f_proximal));
      dev += r.device[k].f_normal;
      tq = std::max(tq, std::abs(x.torque_proximal));
      if (x.events & kEventNonFinite) ++faults;
    }
    const double nr = reports.empty() ? 1.0 : static_cast<double>(reports.size());
    const int branch = reports.empty() ? -1 : reports.back().instrument[k].tip_branch;
    std::printf("%-4d %-26s %6d %12.5g %12.5g %12.5g %12.5g %7d %6ld\n", k,
                model.models[k].spec.instrument.name.c_str(), model.models[k].n_nodes, mean / nr,
                peak, dev / nr, tq, branch, faults);
  }
  std::printf("\n%-22s %s (%zu rows, columns per instrument: docs/output-files.md)\n", "trace",
              out.c_str(), reports.size());
}

void run_simulate(const SimulateArgs& a) {
  // fail before the run when the trace cannot be written where asked (docs/output-files.md)
  (void)plan_output(a.out);

  const Scenario sc = load_scenario(a.scenario, overrides_of(a));
  if (!sc.trajectory) {
    throw InputError(sc.name +
                     ": the scenario has no trajectory; give --trajectory t.csv or "
                     "--speed V --duration S");
  }
  if (sc.coaxial_set()) {
    run_simulate_set(sc, a.out);
    return;
  }
  const Model model = build_model(sc.spec);
  std::printf("fusion weights: %s\n", describe_weights(sc.spec.fusion, sc).c_str());
  std::fflush(stdout);

  // run as fast as it can; the bar only on a terminal
  SimulateOptions opt;
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  auto bar = std::make_shared<ProgressBar>();
  if (tty) opt.progress = [bar](double f) { (*bar)(f); };
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<StepReport> reports = simulate(model, *sc.trajectory, opt);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fprintf(stderr, "\n");

  write_trace_csv(a.out, reports);
  print_summary(sc, model, reports, sc.trajectory->duration(), wall_s, a.out);
}

}  // namespace

void register_simulate(CLI::App& app) {
  // scenarios
  CLI::App* list = app.add_subcommand("scenarios", "List the built-in scenarios");
  auto branches_of = std::make_shared<std::string>();
  list->add_option("--branches", *branches_of,
                   "list the centerline branches of this scenario: the trace's tip_branch index "
                   "and name");
  list->callback([branches_of] {
    if (!branches_of->empty()) {
      // the indices are those of the trace's tip_branch column (-1: still in the sheath)
      const Scenario sc = load_scenario(*branches_of, {});
      const auto& tree = sc.spec.lumen->centerline().branches;
      for (std::size_t b = 0; b < tree.size(); ++b) {
        std::printf("%2zu %-26s parent %2d\n", b, tree[b].name.c_str(), tree[b].parent_index);
      }
      return;
    }
    for (const auto& [name, description] : builtin_scenarios()) {
      std::printf("%-14s %s\n", name.c_str(), description.c_str());
    }
  });

  // simulate; the arguments live as long as the app (CLI11 writes into them during parse, the
  // callback reads them), hence shared ownership with the callback
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sim = app.add_subcommand(
      "simulate", "Run a scenario headless, as fast as possible, and write its trace CSV");
  sim->add_option("--scenario", args->scenario, "built-in name (see `scenarios`) or file.json")
      ->required();
  sim->add_option("--trajectory", args->trajectory,
                  "trajectory CSV t,insertion,rotation (s, m, rad)");
  sim->add_option("--speed", args->speed, "[m/s] constant insertion speed");
  sim->add_option("--duration", args->duration, "[s] duration of the constant-speed push");
  sim->add_option("--instrument", args->instrument,
                  "guidewire (paper-guidewire), catheter (paper-catheter) or a preset name");
  sim->add_option("--dt", args->dt, "[s] time step");
  sim->add_option("--nodes", args->nodes, "instrument nodes");
  sim->add_option("--weights", args->weights, "fusion weights.json from `angioforce calibrate`");
  sim->add_option("--set", args->sets, "override a scenario key: key.path=value (repeatable)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  sim->add_option("--out", args->out, "trace CSV to write")->required();
  sim->callback([args] { run_simulate(*args); });
}

}  // namespace af::cli
