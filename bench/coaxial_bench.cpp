// One step of a coaxial set (docs/physics.md §8): a 5 F catheter over a 0.035" guidewire in the
// aortic arch, both in contact (the catheter with the vessel, the wire with the catheter's
// lumen and with the vessel ahead of it), 2 x 200 and 2 x 512 nodes. Targets: <= 100 us per
// step at 2 x 200 nodes, <= 1 ms at 2 x 512, on one core.
//   build/bin/bench_coaxial --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <stdexcept>

#include "angioforce/sim/coaxial.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace {

void BM_CoaxialStepAorticArch(benchmark::State& bs) {
  static const af::Phantom ph = af::make_aortic_arch(af::AorticArchParams{});
  const int nodes = static_cast<int>(bs.range(0));
  af::ModelSpec base;
  base.lumen = std::make_shared<af::TubeLumen>(ph.tree);
  base.access = ph.access;
  af::InstrumentParams cath = af::instrument_preset("catheter-5fr-cobra2");
  af::InstrumentParams wire = af::instrument_preset("guidewire-035-angled");
  cath.length = 0.8;
  wire.length = 0.9;
  cath.n_nodes = nodes;
  wire.n_nodes = nodes;
  const af::CoaxialModel m =
      af::build_coaxial_model(af::make_coaxial_spec(base, {cath, wire}, af::CoaxialParams{}));
  af::CoaxialState s = af::make_coaxial_state(m);
  af::CoaxialWorkspace w = af::make_coaxial_workspace(m);
  // the catheter 0.40 m in (descending aorta), the wire 0.50 m (toward the arch)
  std::array<af::DeviceInput, 2> in{af::DeviceInput{0.40, 0.0}, af::DeviceInput{0.50, 0.0}};
  af::feed_to(m, s, w, in, 0.50 / 0.05);
  if (s.s[0].report.contacts == 0 || s.device[1].contacts == 0)
    throw std::runtime_error("bench setup: no contact");
  for (auto _ : bs) {
    in[0].insertion += 2e-6;  // 2 mm/s at 1 kHz
    in[1].insertion += 2e-6;
    af::step(m, s, w, in);
    benchmark::DoNotOptimize(s.s[1].report.f_proximal);
  }
  bs.counters["nodes_each"] = nodes;
  bs.counters["vessel_contacts"] = s.s[0].report.contacts + s.s[1].report.contacts;
  bs.counters["device_contacts"] = s.device[1].contacts;
}

}  // namespace

BENCHMARK(BM_CoaxialStepAorticArch)->Arg(200)->Arg(512)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
