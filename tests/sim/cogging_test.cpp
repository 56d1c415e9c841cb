// Insertion without cogging: the hand force must not carry the node spacing. In the `bend`
// experiment at 5, 20 and 100 mm/s, f_proximal and f_fused minus their 100 ms moving average
// stay within 2 mN peak to peak over the steady push, and the residual has no spectral line at
// the node-passage frequency v/h above 0.5 mN (docs/physics.md §2, §6).
//
// It runs the shipped scenario, whose lumen answers the arc exactly (BendLumen). In the
// TubeLumen of the phantom's 2 deg polyline the wall has a crease every 1.05 mm, about one node
// spacing, and the rod sliding over those creases carries 2.1 to 2.7 mN p-p: the wall's facets,
// not the rod's nodes (bench/cogging_figure draws both).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af {
namespace {

struct Residual {
  double peak_to_peak = 0.0;  // [N]
  double line = 0.0;          // [N] amplitude at v/h
};

// residual of x minus its centred moving average of `window` samples, over [lo, hi)
Residual residual_of(const std::vector<double>& t, const std::vector<double>& x, int window,
                     double lo, double hi, double f0) {
  const int n = static_cast<int>(x.size());
  std::vector<double> prefix(n + 1, 0.0);
  for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + x[i];
  const int half = window / 2;
  double mn = 1e300, mx = -1e300;
  std::complex<double> acc = 0.0;
  int count = 0;
  for (int i = half; i + half < n; ++i) {
    if (t[i] < lo || t[i] >= hi) continue;
    const double avg = (prefix[i + half + 1] - prefix[i - half]) / (2 * half + 1);
    const double r = x[i] - avg;
    mn = std::min(mn, r);
    mx = std::max(mx, r);
    acc += r * std::exp(std::complex<double>(0.0, -2.0 * kPi * f0 * t[i]));
    ++count;
  }
  return {mx - mn, count > 0 ? 2.0 * std::abs(acc) / count : 0.0};
}

// the shipped `bend` scenario, loaded as `angioforce simulate --scenario bend` loads it: its
// lumen answers the arc exactly (BendLumen), so the wall has no facets for the rod to feel
Model bend_model() {
  const Scenario sc = load_scenario("bend");
  return build_model(sc.spec);
}

struct Ripple {
  Residual proximal, fused;
};

// The steady push: insertion 95 to 120 mm, where the tip lies along the outlet wall. Measured at
// 5 mm/s: the mean f_fused stays within 0.06 % there (266.12 to 265.97 mN), and from 98 mm the
// contact set only slides with the rod (92 to 94 elements). Before, the tip is still settling:
// f_fused falls 19 % from 70 to 95 mm, and at 100 mm/s a 100 ms average spans 10 mm of that fall,
// whose curvature leaves about 1.5 mN in the residual: a change of force, not cogging.
constexpr double kSteadyFrom = 0.095;  // [m]
constexpr double kSteadyTo = 0.12;     // [m]

Ripple ripple_at(const Model& m, double v) {
  const auto reports = simulate(m, make_constant_speed(v, 0.125 / v));
  std::vector<double> t, fp, ff;
  for (const auto& r : reports) {
    t.push_back(r.t);
    fp.push_back(r.f_proximal);
    ff.push_back(r.f_fused);
  }
  const int window = static_cast<int>(std::lround(0.1 / m.spec.dt));
  const double f0 = v / m.h;
  const Ripple out{residual_of(t, fp, window, kSteadyFrom / v, kSteadyTo / v, f0),
                   residual_of(t, ff, window, kSteadyFrom / v, kSteadyTo / v, f0)};
  std::printf(
      "measured: v %.0f mm/s: f_proximal residual %.3f mN p-p, line at v/h %.3f mN; f_fused "
      "%.3f mN p-p, line %.3f mN\n",
      v * 1e3, out.proximal.peak_to_peak * 1e3, out.proximal.line * 1e3,
      out.fused.peak_to_peak * 1e3, out.fused.line * 1e3);
  return out;
}

TEST(Cogging, HandForceCarriesNoNodePassageAtAllSpeeds) {
  const Model m = bend_model();
  for (const double v : {0.005, 0.02, 0.1}) {
    const Ripple r = ripple_at(m, v);
    EXPECT_LE(r.proximal.peak_to_peak, 2e-3) << "v " << v;
    EXPECT_LE(r.fused.peak_to_peak, 2e-3) << "v " << v;
    EXPECT_LE(r.proximal.line, 0.5e-3) << "v " << v;
    EXPECT_LE(r.fused.line, 0.5e-3) << "v " << v;
  }
}

}  // namespace
}  // namespace af
