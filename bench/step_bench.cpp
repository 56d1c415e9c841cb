// One full engine step (dynamics + contact + four forces + fusion) with the instrument in contact,
// in the `bend` and `aortic-arch` phantoms, for 50-400 nodes, and a shaped-tip guidewire in the
// arch at 200 and 1024 nodes. Target (docs/architecture.md §6): <= 50 us
// per step for 200 nodes on one core, cost linear in nodes.
//   build/bin/bench_step --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <stdexcept>

#include "angioforce/sim/model.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace {

struct Setup {
  af::Model model;
  af::State state;
  af::Workspace work;
  double insertion = 0.0;
};

// push the instrument in at 50 mm/s until `depth` [m], so that it lies in contact
Setup make_setup(const af::Phantom& ph, const char* preset, double length, int nodes,
                 double depth) {
  af::ModelSpec spec;
  spec.lumen = std::make_shared<af::TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = af::instrument_preset(preset);
  spec.instrument.length = length;
  spec.instrument.n_nodes = nodes;
  Setup s{af::build_model(spec), {}, {}, 0.0};
  s.state = af::make_state(s.model);
  s.work = af::make_workspace(s.model);
  af::feed_to(s.model, s.state, s.work, af::DeviceInput{depth, 0.0}, depth / 0.05);
  s.insertion = depth;
  if (s.state.report.contacts == 0) throw std::runtime_error("bench setup: no contact");
  return s;
}

void run(benchmark::State& bs, Setup& s) {
  for (auto _ : bs) {
    s.insertion += 2e-6;  // 2 mm/s at 1 kHz: stays in contact for the whole run
    af::step(s.model, s.state, s.work, af::DeviceInput{s.insertion, 0.0});
    benchmark::DoNotOptimize(s.state.report.f_fused);
  }
  bs.counters["nodes"] = s.model.n_nodes;
  bs.counters["contacts"] = s.state.report.contacts;
  bs.SetComplexityN(s.model.n_nodes);
}

void BM_StepBend(benchmark::State& bs) {
  static const af::Phantom ph = af::make_bend(af::BendParams{});
  Setup s = make_setup(ph, "paper-catheter", 0.2, static_cast<int>(bs.range(0)), 0.08);
  run(bs, s);
}

void BM_StepAorticArch(benchmark::State& bs) {
  static const af::Phantom ph = af::make_aortic_arch(af::AorticArchParams{});
  Setup s = make_setup(ph, "guidewire-035", 0.8, static_cast<int>(bs.range(0)), 0.45);
  run(bs, s);
}

// a shaped-tip device (sections, rest curvature, graded nodes, material frame) over the arch:
// target <= 40 us per step at 200 nodes, <= 250 us at 1024
void BM_StepAorticArchShapedTip(benchmark::State& bs) {
  static const af::Phantom ph = af::make_aortic_arch(af::AorticArchParams{});
  Setup s = make_setup(ph, "guidewire-035-angled", 0.9, static_cast<int>(bs.range(0)), 0.45);
  run(bs, s);
}

}  // namespace

BENCHMARK(BM_StepAorticArchShapedTip)
    ->Arg(200)
    ->Arg(1024)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oN);
BENCHMARK(BM_StepBend)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(400)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oN);
BENCHMARK(BM_StepAorticArch)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(400)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oN);
BENCHMARK_MAIN();
