// Figure of the insertion ripple ("cogging") of the hand force in the `bend` experiment: pushes
// the paper's catheter at 5, 20 and 100 mm/s and plots f_proximal minus its 100 ms moving
// average against the insertion, over the steady push (70-120 mm). tests/sim/cogging_test.cpp
// checks the same numbers. Writes cogging.svg and cogging.csv into the given directory.
//   build/bin/cogging_figure build/cogging
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/calib/svg_plot.hpp"
#include "angioforce/sim/simulate.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

int main(int argc, char** argv) {
  const std::filesystem::path dir = argc > 1 ? argv[1] : ".";
  std::filesystem::create_directories(dir);
  af::BendParams bp;
  bp.inlet_length = 0.02;
  bp.bend_radius = 0.03;
  bp.bend_angle = 30.0 * af::kPi / 180.0;
  bp.outlet_length = 0.08;
  bp.radius = 4e-3;
  const af::Phantom ph = af::make_bend(bp);
  af::ModelSpec spec;
  spec.lumen = std::make_shared<af::TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = af::instrument_preset("paper-catheter");
  spec.instrument.length = 0.2;
  spec.instrument.n_nodes = 200;
  const af::Model m = af::build_model(spec);
  af::calib::PlotSpec plot;
  plot.title = "bend: f_proximal minus its 100 ms moving average (paper catheter, 200 nodes)";
  plot.x_label = "insertion [mm]";
  plot.y_label = "residual [mN]";
  std::ofstream csv(dir / "cogging.csv");
  csv << "speed_m_s,t,insertion,f_proximal,residual\n";
  const char* colors[] = {"#1f77b4", "#ff7f0e", "#2ca02c"};
  int ci = 0;
  for (const double v : {0.005, 0.02, 0.1}) {
    const auto reports = af::simulate(m, af::make_constant_speed(v, 0.125 / v));
    const int n = static_cast<int>(reports.size());
    const int half = static_cast<int>(0.05 / m.spec.dt);
    std::vector<double> prefix(n + 1, 0.0);
    for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + reports[i].f_proximal;
    af::calib::PlotSeries series;
    series.label = std::to_string(static_cast<int>(v * 1e3 + 0.5)) + " mm/s";
    series.color = colors[ci++];
    double lo = 1e300, hi = -1e300;
    for (int i = half; i + half < n; ++i) {
      const double q = reports[i].insertion;
      if (q < 0.07 || q >= 0.12) continue;
      const double avg = (prefix[i + half + 1] - prefix[i - half]) / (2 * half + 1);
      const double r = reports[i].f_proximal - avg;
      lo = std::min(lo, r);
      hi = std::max(hi, r);
      series.x.push_back(q * 1e3);
      series.y.push_back(r * 1e3);
      csv << v << ',' << reports[i].t << ',' << q << ',' << reports[i].f_proximal << ',' << r
          << '\n';
    }
    std::printf("v %.0f mm/s: residual of f_proximal %.3f mN peak to peak\n", v * 1e3,
                (hi - lo) * 1e3);
    plot.series.push_back(std::move(series));
  }
  std::ofstream(dir / "cogging.svg") << af::calib::svg_line_plot(plot);
  std::printf("wrote %s and %s\n", (dir / "cogging.svg").c_str(), (dir / "cogging.csv").c_str());
  return 0;
}
