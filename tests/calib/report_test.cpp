#include "angioforce/calib/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>

#include "angioforce/calib/svg_plot.hpp"
#include "angioforce/calib/weights_json.hpp"
#include "angioforce/io/scenario.hpp"

namespace af::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// a short synthetic run: a contact bump, ours biased and noisy against the reference
std::vector<AlignedTrace> short_run() {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<AlignedTrace> out;
  for (int trace = 0; trace < 2; ++trace) {
    std::vector<StepReport> ref, ours;
    for (int k = 0; k < 2400; ++k) {
      const double t = 0.01 * k;
      const double bump = t > 6 && t < 18 ? 0.04 * std::sin(3.14159 * (t - 6) / 12) : 0.0;
      StepReport r;
      r.t = t;
      r.insertion = 0.01 * t;
      r.f_collision = bump;
      r.f_friction = 0.1 * bump;
      r.f_blood = r.f_viscous = r.f_sum = r.f_fused = r.torque_proximal = kNaN;
      r.f_proximal = 1.05 * bump;
      StepReport o = r;
      o.f_collision = 1.1 * bump + 1e-3 * unit(rng);
      o.f_friction = 0.2 * bump + 1e-3 * unit(rng);
      o.f_blood = o.f_viscous = 0.0;
      o.f_proximal = 1.2 * bump;
      ref.push_back(r);
      ours.push_back(o);
    }
    out.push_back(
        align_trace(ref, ours, trace == 0 ? "ref-const.csv" : "ref-pushpull.csv", trace == 1));
  }
  return out;
}

TEST(Report, BuildsAndItsTableNumbersEqualWeightsJson) {
  const std::vector<AlignedTrace> traces = short_run();
  const CalibResult r = calibrate(traces);
  Provenance p;
  p.scenario = "bend";
  p.scenario_source = "built-in";
  p.train = {"ref-const.csv"};
  p.test = {"ref-pushpull.csv"};
  const std::string dir = std::string(AF_BINARY_DIR) + "/test-calib-report";
  std::filesystem::remove_all(dir);
  const std::string wpath = dir + "-weights.json";
  write_file_atomic(wpath, weights_to_json(r, p).dump(2));
  // the report is built from the file as written, as the CLI does
  const nlohmann::json doc = nlohmann::json::parse(slurp(wpath));
  const auto files = write_report(dir, r, traces, doc);
  ASSERT_TRUE(std::filesystem::exists(dir + "/index.html"));
  // 4 figures per trace (11a, 11b, 12, 13), the force at the hand where the reference has
  // f_proximal, plus the page
  std::size_t n_figures = 0;
  for (const AlignedTrace& a : traces)
    n_figures += 4u + (std::isfinite(a.ref_proximal.front()) ? 1u : 0u);
  EXPECT_EQ(files.size(), n_figures + 1u);
  for (const auto& f : files) EXPECT_GT(std::filesystem::file_size(f), 500u) << f;
  const std::string html = slurp(dir + "/index.html");
  EXPECT_EQ(html.find("<script"), std::string::npos);  // self-contained, no JS
  EXPECT_EQ(html.find("http://") == std::string::npos ||
                html.find("http://www.w3.org/2000/svg") != std::string::npos,
            true);
  EXPECT_NE(html.find("Fig. 11a"), std::string::npos);
  EXPECT_NE(html.find("Fig. 12"), std::string::npos);
  EXPECT_NE(html.find("Fig. 13"), std::string::npos);

  // every number cell: its exact value is the JSON's, its shown text the value to 4 digits
  const std::regex cell_re(
      "data-key=\"([^\"]+)\" data-value=\"([^\"]+)\" data-scale=\"([^\"]+)\">([^<]+)<");
  int n_cells = 0;
  std::set<std::string> keys;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), cell_re);
       it != std::sregex_iterator(); ++it) {
    const std::string key = (*it)[1];
    const double exact = std::stod((*it)[2]);
    const double scale = std::stod((*it)[3]);
    const double shown = std::stod((*it)[4]);
    const nlohmann::json::json_pointer ptr(key);
    ASSERT_TRUE(doc.contains(ptr)) << key;
    EXPECT_EQ(exact, doc.at(ptr).get<double>()) << key;
    EXPECT_NEAR(shown, exact * scale, 5e-4 * std::abs(exact * scale) + 1e-300) << key;
    keys.insert(key);
    ++n_cells;
  }
  EXPECT_GT(n_cells, 30);
  for (const char* k :
       {"/weights/collision", "/weights/friction", "/sigma2_min_N2", "/gains/collision",
        "/errors/train/fused/mean_abs_N", "/errors/test/unfused/max_abs_N",
        "/errors/test/least_squares/rms_N", "/variances_N2/friction", "/paper/mean_abs_fused_N"})
    EXPECT_TRUE(keys.count(k)) << "missing cell for " << k;
  // and the JSON matches the result it came from
  EXPECT_DOUBLE_EQ(doc["weights"]["collision"].get<double>(), r.weights.w[0]);
  EXPECT_DOUBLE_EQ(doc["errors"]["test"]["fused"]["mean_abs_N"].get<double>(),
                   r.test->fused.mean_abs);
}

TEST(WeightsJson, RoundTripsThroughTheReader) {
  const std::vector<AlignedTrace> traces = short_run();
  const CalibResult r = calibrate(traces);
  const std::string path = std::string(AF_BINARY_DIR) + "/test-calib-roundtrip.json";
  write_file_atomic(path, weights_to_json(r, Provenance{}).dump(2));
  // read back with the reader simulate and the live loop use (io)
  const FusionWeights w = load_weights_json(path);
  EXPECT_EQ(w.w, r.weights.w);
  EXPECT_EQ(w.used, r.weights.used);
  EXPECT_EQ(*w.sigma2_min, *r.weights.sigma2_min);
  // the component gains reach the hand feedback; unused components keep 1
  for (int i = 0; i < kNumComponents; ++i)
    EXPECT_EQ(w.component_gains[i], r.used[i] ? r.component_gains[i] : 1.0) << i;
  EXPECT_EQ(w.source, path);
}

TEST(SvgPlot, NiceTicksAreOneTwoFiveSteps) {
  const auto t = nice_ticks(0.0, 24.0, 8);
  ASSERT_GE(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 5.0);  // 24/8 = 3 -> 5
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.back(), 20.0);
  const auto u = nice_ticks(-0.013, 0.041, 5);
  EXPECT_NEAR(u[1] - u[0], 0.02, 1e-15);  // 0.054/5 = 0.0108 -> 0.02
  EXPECT_NEAR(u.front(), 0.0, 1e-15);
}

TEST(SvgPlot, HasOnePathPerSeriesLegendAndEscapedText) {
  PlotSpec p;
  p.title = "a < b & c";
  p.x_label = "time t [s]";
  p.y_label = "force [mN]";
  std::vector<double> x, y;
  for (int k = 0; k < 100000; ++k) x.push_back(0.001 * k), y.push_back(std::sin(0.001 * k));
  p.series.push_back({"ours", x, y, "#1f77b4", false, 1.6});
  p.series.push_back({"reference", x, y, "#111", true, 1.6});
  const std::string svg = svg_line_plot(p);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  std::size_t n_paths = 0;
  for (std::size_t pos = 0; (pos = svg.find("<path", pos)) != std::string::npos; ++pos) ++n_paths;
  EXPECT_EQ(n_paths, 2u);
  EXPECT_NE(svg.find("a &lt; b &amp; c"), std::string::npos);
  EXPECT_NE(svg.find(">reference</text>"), std::string::npos);
  EXPECT_NE(svg.find("time t [s]"), std::string::npos);
  // decimated: 100 000 points become well under 100 kB
  EXPECT_LT(svg.size(), 100000u);
}

}  // namespace
}  // namespace af::calib
