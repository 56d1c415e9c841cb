// The cost of the C ABI around a step (README "Embedding"): the same step through af::step and
// through af_sim_step, on the bend scenario in contact, for a short and the default rod; and
// the ABI's own path (handle lookup, guard, output) through a call that does no physics.
// Target: C ABI step - C++ step <= 0.2 us.
#include <benchmark/benchmark.h>

#include <string>

#include "angioforce/angioforce.h"
#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/model.hpp"

namespace {

constexpr double kInsertion = 0.05;  // [m] past the bend's wall contact (from ~0.03 m)

std::string nodes_override(benchmark::State& st) {
  return "instrument.n_nodes=" + std::to_string(st.range(0));
}

void BM_CppStep(benchmark::State& st) {
  const af::Scenario sc = af::load_scenario("bend", {nodes_override(st)});
  const af::Model m = af::build_model(sc.spec);
  af::State s = af::make_state(m);
  af::Workspace w = af::make_workspace(m);
  af::feed_to(m, s, w, {kInsertion, 0.0}, 2.0);
  for (auto _ : st) {
    // what af_sim_step does besides its lookup
    af::step(m, s, w, af::DeviceInput{kInsertion, 0.0});
    benchmark::DoNotOptimize(s.report.f_fused);
  }
  st.counters["contacts"] = s.report.contacts;
}
BENCHMARK(BM_CppStep)->Arg(16)->Arg(200)->Unit(benchmark::kMicrosecond);

void BM_CapiStep(benchmark::State& st) {
  const std::string ov = nodes_override(st);
  const char* ovs[] = {ov.c_str()};
  af_sim sim = nullptr;
  if (af_sim_create("bend", ovs, 1, &sim) != AF_OK) {
    st.SkipWithError(af_last_error());
    return;
  }
  // the same feed as BM_CppStep: 2 s quasi-static to kInsertion (af::feed_to's ramp)
  double dt = 0;
  af_sim_dt(sim, &dt);
  const auto n_feed = static_cast<int>(2.0 / dt);
  for (int i = 1; i <= n_feed; ++i)
    af_sim_step(sim, kInsertion * std::min(1.0, static_cast<double>(i) / (0.5 * n_feed)), 0.0);
  for (auto _ : st) {
    const int rc = af_sim_step(sim, kInsertion, 0.0);
    benchmark::DoNotOptimize(rc);
  }
  af_report r;
  af_sim_report(sim, &r, sizeof r);
  st.counters["contacts"] = r.contacts;
  af_sim_destroy(sim);
}
BENCHMARK(BM_CapiStep)->Arg(16)->Arg(200)->Unit(benchmark::kMicrosecond);

// the ABI's fixed cost alone: lookup + guard + one output, no physics
void BM_CapiCallOverhead(benchmark::State& st) {
  af_sim sim = nullptr;
  if (af_sim_create("bend", nullptr, 0, &sim) != AF_OK) {
    st.SkipWithError(af_last_error());
    return;
  }
  double dt = 0;
  for (auto _ : st) {
    const int rc = af_sim_dt(sim, &dt);
    benchmark::DoNotOptimize(rc);
    benchmark::DoNotOptimize(dt);
  }
  af_sim_destroy(sim);
}
BENCHMARK(BM_CapiCallOverhead)->Unit(benchmark::kNanosecond);

// reading the whole step report through the ABI (what a host does after each step)
void BM_CapiReport(benchmark::State& st) {
  af_sim sim = nullptr;
  if (af_sim_create("bend", nullptr, 0, &sim) != AF_OK) {
    st.SkipWithError(af_last_error());
    return;
  }
  af_report r;
  for (auto _ : st) {
    const int rc = af_sim_report(sim, &r, sizeof r);
    benchmark::DoNotOptimize(rc);
    benchmark::DoNotOptimize(r);
  }
  af_sim_destroy(sim);
}
BENCHMARK(BM_CapiReport)->Unit(benchmark::kNanosecond);

}  // namespace

BENCHMARK_MAIN();
