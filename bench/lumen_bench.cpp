// Cost of the `bend` scenario's lumen query: BendLumen (exact arc) against the TubeLumen of the
// phantom's 2 deg polyline, for 200 points 1 mm inside the wall along the centerline (where a
// rod in contact lies), with hints kept between calls as the step keeps them.
//   build/bin/bench_lumen
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "angioforce/vessel/bend_lumen.hpp"

namespace {

af::BendParams scenario_bend() {
  af::BendParams p;  // scenarios/bend.json
  p.inlet_length = 0.02;
  p.bend_radius = 0.03;
  p.bend_angle = 30.0 * af::kPi / 180.0;
  p.outlet_length = 0.08;
  p.radius = 4e-3;
  return p;
}

// 200 points along the centerline polyline, each 3 mm off the axis (1 mm inside the wall) in a
// direction that turns about the axis
std::vector<af::Vec3> wall_points(const af::CenterlineTree& t) {
  const af::Branch& b = t.branches[0];
  const double len = af::branch_length(b);
  std::vector<af::Vec3> pts;
  std::size_t k = 0;
  double s0 = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double s = len * (i + 0.5) / 200.0;
    while (k + 2 < b.points.size() && s0 + (b.points[k + 1] - b.points[k]).norm() < s) {
      s0 += (b.points[k + 1] - b.points[k]).norm();
      ++k;
    }
    const af::Vec3 d = (b.points[k + 1] - b.points[k]).normalized();
    const af::Vec3 n1 = af::any_orthogonal(d), n2 = d.cross(n1);
    const double a = 0.7 * i;
    pts.push_back(b.points[k] + (s - s0) * d + 3e-3 * (std::cos(a) * n1 + std::sin(a) * n2));
  }
  return pts;
}

void run(benchmark::State& state, const af::Lumen& lumen) {
  const std::vector<af::Vec3> pts = wall_points(lumen.centerline());
  std::vector<af::LumenSample> out(pts.size());
  std::vector<std::int32_t> hints(pts.size(), -1);
  for (auto _ : state) {
    lumen.query_batch(pts, out, hints);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["ns_per_point"] = benchmark::Counter(
      static_cast<double>(pts.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_BendLumenExactArc200(benchmark::State& state) {
  const af::BendLumen lumen(scenario_bend());
  run(state, lumen);
}
BENCHMARK(BM_BendLumenExactArc200);

void BM_BendTubeLumenPolyline2deg200(benchmark::State& state) {
  const af::TubeLumen lumen(af::make_bend(scenario_bend()).tree);
  run(state, lumen);
}
BENCHMARK(BM_BendTubeLumenPolyline2deg200);

}  // namespace

BENCHMARK_MAIN();
