// Figure of the insertion ripple ("cogging") of the hand force in the `bend` experiment of
// tests/sim/cogging_test.cpp: pushes the shipped `bend` scenario (the paper's catheter, 200
// nodes) at 5, 20 and 100 mm/s and plots f_proximal and f_fused minus their 100 ms moving average
// against the insertion, over the steady push (95-120 mm). The scenario's lumen is the exact arc
// (BendLumen); the same rod in the polyline lumen of the phantom's default 2 deg arc (a TubeLumen
// with a wall crease every 1.05 mm, what the scenario used before) is drawn dashed, to show the
// texture of the facets. Prints the peak to peak and the line at v/h of every curve, and writes
// cogging.svg (f_proximal), cogging_fused.svg and cogging.csv into the given directory.
//   build/bin/cogging_figure build/cogging
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <exception>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "angioforce/calib/svg_plot.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/output/output_file.hpp"
#include "angioforce/sim/simulate.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace {

constexpr double kSteadyFrom = 0.095;  // [m] insertion: the steady push (cogging_test.cpp)
constexpr double kSteadyTo = 0.12;     // [m]

// the shipped scenario; with `polyline`, its lumen replaced by the TubeLumen of the phantom's
// 2 deg polyline
af::Model bend_model(bool polyline) {
  af::Scenario sc = af::load_scenario("bend");
  if (polyline) {
    af::BendParams bp;
    bp.inlet_length = 0.02;
    bp.bend_radius = 0.03;
    bp.bend_angle = 30.0 * af::kPi / 180.0;
    bp.outlet_length = 0.08;
    bp.radius = 4e-3;
    bp.max_arc_step = 2.0 * af::kPi / 180.0;
    sc.spec.lumen = std::make_shared<af::TubeLumen>(af::make_bend(bp).tree);
  }
  return af::build_model(sc.spec);
}

struct Curve {
  af::calib::PlotSeries series;
  double peak_to_peak = 0.0;  // [N]
  double line = 0.0;          // [N] amplitude at v/h
};

// x minus its centred moving average of 100 ms, over the steady push
Curve residual_curve(const af::Model& m, const std::vector<af::StepReport>& reports, double v,
                     bool fused, std::ostringstream& csv, const std::string& label) {
  const int n = static_cast<int>(reports.size());
  const int half = static_cast<int>(std::lround(0.05 / m.spec.dt));
  auto value = [&](int i) { return fused ? reports[i].f_fused : reports[i].f_proximal; };
  std::vector<double> prefix(n + 1, 0.0);
  for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + value(i);
  Curve c;
  c.series.label = label;
  double lo = 1e300, hi = -1e300;
  std::complex<double> acc = 0.0;
  int count = 0;
  for (int i = half; i + half < n; ++i) {
    const double t = reports[i].t;
    if (t < kSteadyFrom / v || t >= kSteadyTo / v) continue;
    const double avg = (prefix[i + half + 1] - prefix[i - half]) / (2 * half + 1);
    const double r = value(i) - avg;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
    acc += r * std::exp(std::complex<double>(0.0, -2.0 * af::kPi * v / m.h * t));
    ++count;
    c.series.x.push_back(reports[i].insertion * 1e3);
    c.series.y.push_back(r * 1e3);
    csv << label << ',' << v << ',' << t << ',' << reports[i].insertion << ',' << value(i) << ','
        << r << '\n';
  }
  c.peak_to_peak = count > 0 ? hi - lo : 0.0;
  c.line = count > 0 ? 2.0 * std::abs(acc) / count : 0.0;
  std::printf("%-34s %.3f mN p-p, line at v/h %.3f mN\n", label.c_str(), c.peak_to_peak * 1e3,
              c.line * 1e3);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string dir = argc > 1 ? argv[1] : ".";
    const af::Model fine = bend_model(false);
    const af::Model coarse = bend_model(true);
    af::calib::PlotSpec prox, fused;
    prox.id = "cogging-proximal";
    prox.title = "bend, paper catheter, 200 nodes: f_proximal minus its 100 ms moving average";
    fused.id = "cogging-fused";
    fused.title = "bend, paper catheter, 200 nodes: f_fused minus its 100 ms moving average";
    for (af::calib::PlotSpec* p : {&prox, &fused}) {
      p->x_label = "insertion [mm]";
      p->y_label = "residual [mN]";
    }
    std::ostringstream csv;
    csv << "curve,speed_m_s,t,insertion,force,residual\n";
    const char* colors[] = {"#1f77b4", "#ff7f0e", "#2ca02c"};
    int ci = 0;
    for (const double v : {0.005, 0.02, 0.1}) {
      const std::string speed = std::to_string(static_cast<int>(v * 1e3 + 0.5)) + " mm/s";
      for (const af::Model* m : {&fine, &coarse}) {
        const bool is_fine = m == &fine;
        const std::string arc = is_fine ? ", exact arc" : ", 2 deg polyline";
        const auto reports = af::simulate(*m, af::make_constant_speed(v, 0.125 / v));
        for (const bool f : {false, true}) {
          Curve c = residual_curve(*m, reports, v, f, csv,
                                   (f ? "f_fused " : "f_proximal ") + speed + arc);
          c.series.color = colors[ci];
          c.series.dashed = !is_fine;
          c.series.width = is_fine ? 1.6 : 1.0;
          (f ? fused : prox).series.push_back(std::move(c.series));
        }
      }
      ++ci;
    }
    af::write_files_atomic({{dir + "/cogging.svg", af::calib::svg_line_plot(prox)},
                            {dir + "/cogging_fused.svg", af::calib::svg_line_plot(fused)},
                            {dir + "/cogging.csv", csv.str()}},
                           true);
    std::printf("wrote %s/cogging.svg, cogging_fused.svg and cogging.csv\n", dir.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cogging_figure: %s\n", e.what());
    return 1;
  }
}
