// Time per simulated second of the paper's bend experiment (catheter pushed at 4 mm/s for 24 s
// through the `bend` phantom): our engine (af::step) against the MuJoCo reference, same node
// count (our n_nodes = segments + 1 over the same length, so the same spacing) and the same dt,
// in one run; main prints the ratio. Times are the benchmark thread's CPU time. `--duration=S`
// shortens the experiment.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <memory>
#include <string>

#include "angioforce/motion.hpp"
#include "angioforce/reference/reference.hpp"
#include "angioforce/sim/model.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace {

// [s] CPU time of this thread: the dev machine is shared, so wall time would count other jobs
double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double g_duration = 24.0;         // [s] simulated
constexpr double kSpeed = 0.004;  // [m/s] the bend scenario's push
std::map<int, double> g_ours,
    g_mujoco;  // segments -> CPU seconds (this thread) per simulated second

// the bend experiment: the paper's catheter in the bend phantom, chain length = the largest
// insertion + the reference's sheath margin, our rod discretized with the same spacing
af::Model bend_model(int segments, const af::ReferenceOptions& opt) {
  af::ModelSpec spec;
  spec.name = "bend";
  const af::Phantom ph = af::make_bend(af::BendParams{});
  spec.lumen = std::make_shared<af::TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = af::instrument_preset("paper-catheter");
  spec.instrument.length = kSpeed * g_duration + opt.sheath_margin;
  spec.instrument.n_nodes = segments + 1;
  spec.dt = 1.0e-3;
  return af::build_model(spec);
}

void BM_Ours(benchmark::State& st) {
  const int segments = static_cast<int>(st.range(0));
  const af::ReferenceOptions opt;
  const af::Model m = bend_model(segments, opt);
  const af::Trajectory traj = af::make_constant_speed(kSpeed, g_duration);
  const long n_steps = std::lround(g_duration / m.spec.dt);
  std::uint64_t faults = 0;
  for (auto _ : st) {
    af::State s = af::make_state(m);
    af::Workspace w = af::make_workspace(m);
    const double t0 = thread_seconds();
    for (long i = 1; i <= n_steps; ++i)
      af::step(m, s, w, traj.at(static_cast<double>(i) * m.spec.dt));
    const double cpu = thread_seconds() - t0;
    st.SetIterationTime(cpu);
    g_ours[segments] = cpu / g_duration;
    faults = s.n_faults;
    benchmark::DoNotOptimize(s.report.f_proximal);
  }
  st.counters["s_per_sim_s"] = g_ours[segments];
  st.counters["us_per_step"] = 1e6 * g_ours[segments] * m.spec.dt;
  st.counters["nodes"] = m.n_nodes;
  st.counters["faults"] = static_cast<double>(faults);
}

void BM_Mujoco(benchmark::State& st) {
  const int segments = static_cast<int>(st.range(0));
  af::ReferenceOptions opt;
  opt.n_segments = segments;
  const af::Model m = bend_model(segments, opt);
  const af::Trajectory traj = af::make_constant_speed(kSpeed, g_duration);
  const long n_steps = std::lround(g_duration / m.spec.dt);
  double max_contacts = 0;
  for (auto _ : st) {
    af::ReferenceSim sim(m, opt, kSpeed * g_duration);
    const double t0 = thread_seconds();
    for (long i = 1; i <= n_steps; ++i) {
      const af::StepReport r = sim.step(traj.at(static_cast<double>(i) * m.spec.dt));
      max_contacts = std::max(max_contacts, static_cast<double>(r.contacts));
    }
    const double cpu = thread_seconds() - t0;
    st.SetIterationTime(cpu);
    g_mujoco[segments] = cpu / g_duration;
  }
  st.counters["s_per_sim_s"] = g_mujoco[segments];
  st.counters["us_per_step"] = 1e6 * g_mujoco[segments] * m.spec.dt;
  st.counters["capsules"] = segments;
  st.counters["max_contacts"] = max_contacts;
}

BENCHMARK(BM_Ours)->Arg(15)->Arg(30)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);
BENCHMARK(BM_Mujoco)->Arg(15)->Arg(30)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--duration=", 11) == 0) g_duration = std::atof(argv[i] + 11);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::printf(
      "\nbend experiment (%.3g s simulated, dt = 1 ms), CPU seconds (this thread) per simulated "
      "second:\n",
      g_duration);
  for (const auto& [n, ours] : g_ours) {
    const auto it = g_mujoco.find(n);
    if (it == g_mujoco.end()) continue;
    std::printf("  %2d segments (%2d nodes): ours %.4f, MuJoCo %.4f, MuJoCo / ours = %.1f\n", n,
                n + 1, ours, it->second, it->second / ours);
  }
  return 0;
}
