// The calibration report: one self-contained HTML page with inline SVG figures (Fig. 11-13 of
// the paper for each trace) and tables of weights and errors beside the paper's numbers.
#include "angioforce/calib/report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "angioforce/calib/svg_plot.hpp"
#include "angioforce/calib/weights_json.hpp"
#include "angioforce/io/scenario.hpp"

namespace af::calib {

namespace {

using nlohmann::json;

constexpr const char* kOurs = "#1f77b4";
constexpr const char* kRef = "#111111";
constexpr const char* kUnfused = "#ff7f0e";
constexpr const char* kLs = "#2ca02c";
constexpr const char* kRelative = "#9467bd";

std::string fmt(double v, int sig = 4) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", sig, v);
  return buf;
}

// a table cell with a number from the weights document: the page shows value * scale with 4
// significant digits and carries the exact JSON number for machines (and the consistency test)
std::string cell(const json& doc, const std::string& pointer, double scale = 1.0) {
  const json::json_pointer ptr(pointer);
  if (!doc.contains(ptr) || !doc.at(ptr).is_number()) return "<td class=\"na\">&ndash;</td>";
  const double v = doc.at(ptr).get<double>();
  return "<td data-key=\"" + pointer + "\" data-value=\"" + doc.at(ptr).dump() +
         "\" data-scale=\"" + fmt(scale, 17) + "\">" + fmt(v * scale) + "</td>";
}

// a number inside running text, same attributes as a cell
std::string span(const json& doc, const std::string& pointer, double scale = 1.0) {
  std::string c = cell(doc, pointer, scale);
  c.replace(1, 2, "span");
  c.replace(c.size() - 3, 2, "span");
  return c;
}

std::string file_stem(const std::string& path) {
  std::string s = std::filesystem::path(path).stem().string();
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s.empty() ? "trace" : s;
}

std::vector<double> to_mn(const std::vector<double>& f) {
  std::vector<double> out(f.size());
  for (std::size_t k = 0; k < f.size(); ++k) out[k] = 1e3 * f[k];
  return out;
}

std::vector<double> abs_err_mn(const std::vector<double>& f, const std::vector<double>& ref) {
  std::vector<double> out(f.size());
  for (std::size_t k = 0; k < f.size(); ++k) out[k] = 1e3 * std::abs(f[k] - ref[k]);
  return out;
}

struct Figure {
  std::string file;  ///< file name inside the report dir
  std::string caption;
  std::string svg;
};

// Fig. 11-13 for one trace
std::vector<Figure> trace_figures(const AlignedTrace& a, const CalibResult& r, int index) {
  const std::string tag =
      (a.held_out ? "test" : "train") + std::to_string(index) + "_" + file_stem(a.name);
  const std::string which = std::string(a.held_out ? "held-out" : "training") + " trace " +
                            std::filesystem::path(a.name).filename().string();
  std::vector<Figure> figs;
  const char* x_label = "time t [s]";

  // Fig. 11: each component with a reference, ours vs reference
  for (int i = 0; i < 2; ++i) {
    if (!r.used[i]) continue;
    PlotSpec p;
    p.id = "fig11" + std::string(i == 0 ? "a" : "b") + "-" + tag;
    p.title = std::string("Fig. 11") + (i == 0 ? "a" : "b") + ": " + component_name(i) +
              " force \u2014 " + which;
    p.x_label = x_label;
    p.y_label = std::string(component_name(i)) + " force [mN]";
    p.y_from_zero = true;
    p.series.push_back({"reference", a.t, to_mn(a.ref[i]), kRef, false, 1.8});
    p.series.push_back({"ours (angioforce)", a.t, to_mn(a.ours[i]), kOurs, false, 1.6});
    figs.push_back({p.id + ".svg",
                    std::string("Fig. 11") + (i == 0 ? "a" : "b") + ": " + component_name(i) +
                        " force over time, our engine (blue) against the reference (black).",
                    svg_line_plot(p)});
  }

  // Fig. 12: fused vs unfused vs least squares vs the reference total
  const CombinedSignals c = combine(a, r);
  {
    PlotSpec p;
    p.id = "fig12-" + tag;
    p.title = "Fig. 12: total force \u2014 " + which;
    p.x_label = x_label;
    p.y_label = "total force [mN]";
    p.y_from_zero = true;
    p.series.push_back({"reference total", a.t, to_mn(a.ref_total), kRef, true, 1.8});
    p.series.push_back({"fused (weights, eq. 12)", a.t, to_mn(c.fused), kOurs, false, 1.6});
    p.series.push_back({"unfused (plain sum)", a.t, to_mn(c.unfused), kUnfused, false, 1.6});
    p.series.push_back({"least-squares gains", a.t, to_mn(c.least_squares), kLs, true, 1.4});
    p.series.push_back(
        {"fused (relative variances)", a.t, to_mn(c.fused_relative), kRelative, true, 1.4});
    figs.push_back({p.id + ".svg",
                    "Fig. 12: the reference total (black) and our combinations of the "
                    "component forces: fused with the calibrated weights (blue), the plain sum "
                    "(orange), the least-squares gains (green, dashed) and fused with the "
                    "weights from the relative variances (purple, dashed).",
                    svg_line_plot(p)});
  }

  // the force at the hand: reference f_proximal, ours, and what the default feedback commands
  if (!a.ref_proximal.empty() && std::isfinite(a.ref_proximal.front())) {
    PlotSpec p;
    p.id = "hand-" + tag;
    p.title = "Force at the hand \u2014 " + which;
    p.x_label = x_label;
    p.y_label = "axial force at the hand [mN]";
    p.series.push_back({"reference f_proximal", a.t, to_mn(a.ref_proximal), kRef, false, 1.8});
    p.series.push_back({"ours f_proximal", a.t, to_mn(a.ours_proximal), kOurs, false, 1.6});
    p.series.push_back({"commanded (hand feedback)", a.t, to_mn(c.hand), kLs, true, 1.4});
    figs.push_back({p.id + ".svg",
                    "The force at the hand: the reference's f_proximal (black), ours (blue) and "
                    "the force the default feedback commands to the device (green, dashed; "
                    "f_proximal with each component's motion share scaled by its component "
                    "gain).",
                    svg_line_plot(p)});
  }

  // Fig. 13: absolute error over time with and without fusion
  {
    PlotSpec p;
    p.id = "fig13-" + tag;
    p.title = "Fig. 13: |error| of the total force \u2014 " + which;
    p.x_label = x_label;
    p.y_label = "|F - F_ref| [mN]";
    p.y_from_zero = true;
    p.series.push_back({"with fusion", a.t, abs_err_mn(c.fused, a.ref_total), kOurs, false, 1.6});
    p.series.push_back(
        {"without fusion", a.t, abs_err_mn(c.unfused, a.ref_total), kUnfused, false, 1.6});
    p.series.push_back(
        {"least-squares gains", a.t, abs_err_mn(c.least_squares, a.ref_total), kLs, true, 1.4});
    figs.push_back({p.id + ".svg",
                    "Fig. 13: absolute error of the total force against the reference total, "
                    "with fusion (blue), without (orange) and with least-squares gains (green).",
                    svg_line_plot(p)});
  }
  return figs;
}

// rows of the error table for one set ("train" or "test") in the weights document
std::string error_rows(const json& doc, const std::string& set, const std::string& label) {
  const std::string base = "/errors/" + set + "/";
  std::string o;
  struct Row {
    const char* key;
    const char* name;
    const char* paper;
  };
  const Row rows[] = {
      {"fused", "fused (eq. 12, calibrated weights)", "/paper/mean_abs_fused_N"},
      {"unfused", "unfused (plain sum)", "/paper/mean_abs_unfused_N"},
      {"fused_relative", "fused (eq. 12, weights from relative variances)", ""},
      {"least_squares", "least-squares gains", ""},
      {"proximal", "f_proximal (hand reaction) vs reference f_proximal", ""},
      {"hand", "commanded to the hand (default feedback) vs reference f_proximal", ""}};
  for (const Row& row : rows) {
    const std::string p = base + row.key + "/";
    if (!doc.contains(json::json_pointer(p + "mean_abs_N"))) continue;
    o += "<tr><td>" + label + "</td><td>" + row.name + "</td>" + cell(doc, p + "mean_abs_N", 1e3) +
         cell(doc, p + "max_abs_N", 1e3) + cell(doc, p + "rms_N", 1e3) +
         (row.paper[0] && set == "train" ? cell(doc, row.paper, 1e3)
                                         : std::string("<td class=\"na\">&ndash;</td>")) +
         "</tr>\n";
  }
  return o;
}

const char* kCss = R"(body{font-family:Helvetica,Arial,sans-serif;max-width:1100px;margin:24px auto;
padding:0 16px;color:#222;line-height:1.45}
h1{font-size:22px}h2{font-size:18px;margin-top:32px;border-bottom:1px solid #ccc}h3{font-size:15px}
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:4px 10px;
text-align:right}th{background:#f2f2f2;text-align:center}td:first-child,td:nth-child(2){text-align:left}
td.na{color:#999;text-align:center}.summary{background:#f6f9fc;border-left:4px solid #1f77b4;
padding:8px 14px}figure{margin:12px 0 24px}figcaption{font-size:13px;color:#555;max-width:760px}
code{background:#f2f2f2;padding:0 3px}
)";

}  // namespace

std::vector<OutputText> render_report(const std::string& dir, const CalibResult& r,
                                      const std::vector<AlignedTrace>& traces, const json& doc) {
  std::vector<OutputText> files;

  // figures, as files and inline
  std::vector<std::pair<const AlignedTrace*, std::vector<Figure>>> figs;
  int n_train = 0, n_test = 0;
  for (const AlignedTrace& a : traces)
    figs.emplace_back(&a, trace_figures(a, r, a.held_out ? ++n_test : ++n_train));
  for (const auto& [a, list] : figs)
    for (const Figure& f : list) {
      const std::string path = (std::filesystem::path(dir) / f.file).string();
      files.push_back({path, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + f.svg});
    }

  // the page
  std::string h;
  h.reserve(1 << 20);
  const std::string scen = doc["provenance"].value("scenario", std::string("?"));
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>angioforce "
       "calibration: " +
       xml_escape(scen) + "</title>\n<style>" + kCss + "</style></head><body>\n";
  h += "<h1>angioforce calibration report &mdash; scenario <code>" + xml_escape(scen) +
       "</code></h1>\n";

  // summary in one paragraph
  const bool has_test = doc["errors"]["test"].is_object();
  const std::string set = has_test ? "test" : "train";
  h += "<p class=\"summary\">Fusion weights from the training traces: collision " +
       span(doc, "/weights/collision") + ", friction " + span(doc, "/weights/friction") +
       " (paper: 0.856 and 0.144). Mean absolute error of the total force on the " +
       (has_test ? std::string("held-out") : std::string("training")) + " traces: fused " +
       span(doc, "/errors/" + set + "/fused/mean_abs_N", 1e3) + " mN, unfused " +
       span(doc, "/errors/" + set + "/unfused/mean_abs_N", 1e3) + " mN, least-squares gains " +
       span(doc, "/errors/" + set + "/least_squares/mean_abs_N", 1e3) +
       " mN (paper, on its calibration run: 9.8 mN fused vs 14 mN unfused).</p>\n";

  // weights table
  h += "<h2>Weights</h2>\n<table><tr><th>component</th><th>used</th><th>&sigma;<sub>i</sub>"
       "<sup>2</sup> [mN<sup>2</sup>]</th><th>weight W<sub>i</sub> (eq. 16)</th><th>paper "
       "W<sub>i</sub></th><th>least-squares gain g<sub>i</sub></th><th>relative variance "
       "[-]</th><th>W<sub>i</sub> from relative variances</th><th>component gain (hand)</th>"
       "</tr>\n";
  for (int i = 0; i < kNumComponents; ++i) {
    const std::string c = component_name(i);
    h += "<tr><td>" + c + "</td><td>" + (r.used[i] ? "yes" : "no (no reference)") + "</td>" +
         cell(doc, "/variances_N2/" + c, 1e6) + cell(doc, "/weights/" + c) +
         cell(doc, "/paper/weights/" + c) + cell(doc, "/gains/" + c) +
         cell(doc, "/variances_relative/" + c) + cell(doc, "/weights_relative/" + c) +
         cell(doc, "/component_gains/" + c) + "</tr>\n";
  }
  h += "<tr><td>&sigma;<sup>2</sup><sub>min</sub> (eq. 15)</td><td></td>" +
       cell(doc, "/sigma2_min_N2", 1e6) +
       "<td></td><td></td><td></td><td></td><td></td><td></td></tr>\n</table>\n";
  h += "<p>&sigma;<sub>i</sub><sup>2</sup> is the mean squared difference between our component "
       "force and the reference's over every training sample. W<sub>i</sub> = 1 / "
       "(&sigma;<sub>i</sub><sup>2</sup> &Sigma;<sub>k</sub> 1/&sigma;<sub>k</sub><sup>2</sup>) "
       "sums to 1; the least-squares gains g<sub>i</sub> minimise the squared error of "
       "&Sigma; g<sub>i</sub>F<sub>i</sub> against the reference total without that "
       "constraint. Reference total: " +
       std::string(doc.value("reference_total", "") == "f_sum"
                       ? "the reference's <code>f_sum</code> column"
                       : "the sum of the reference's component columns") +
       ". The relative variance is &sigma;<sub>i</sub><sup>2</sup> / mean(F<sub>i,ref</sub>"
       "<sup>2</sup>): each component's error against its own size. The component gain is each "
       "component's least-squares scale against its own reference; the default hand feedback "
       "applies it to the component's motion share of the proximal reaction.</p>\n";

  // errors table
  h += "<h2>Errors of the total force against the reference</h2>\n<table><tr><th>set</th>"
       "<th>force</th><th>mean |e| [mN]</th><th>max |e| [mN]</th><th>RMS [mN]</th><th>paper "
       "mean |e| [mN]</th></tr>\n";
  h += error_rows(doc, "train", "training (calibrated on)");
  if (has_test) h += error_rows(doc, "test", "held-out");
  h += "</table>\n<p>f_proximal compares the axial reaction at the driven end (what a force "
       "sensor at the hand reads) when the reference records it.</p>\n";

  // per-trace table
  h += "<h2>Per trace</h2>\n<table><tr><th>trace</th><th>set</th><th>fused mean |e| [mN]</th>"
       "<th>unfused mean |e| [mN]</th><th>least-squares mean |e| [mN]</th><th>fused max |e| "
       "[mN]</th><th>unfused max |e| [mN]</th></tr>\n";
  for (std::size_t k = 0; k < doc["errors"]["per_trace"].size(); ++k) {
    const std::string p = "/errors/per_trace/" + std::to_string(k) + "/";
    const json& e = doc["errors"]["per_trace"][k];
    h += "<tr><td>" + xml_escape(e.value("file", "")) + "</td><td>" +
         xml_escape(e.value("set", "")) + "</td>" + cell(doc, p + "fused/mean_abs_N", 1e3) +
         cell(doc, p + "unfused/mean_abs_N", 1e3) + cell(doc, p + "least_squares/mean_abs_N", 1e3) +
         cell(doc, p + "fused/max_abs_N", 1e3) + cell(doc, p + "unfused/max_abs_N", 1e3) +
         "</tr>\n";
  }
  h += "</table>\n";

  // figures
  h += "<h2>Figures</h2>\n<p>The paper's Fig. 11&ndash;13 for each trace; every figure is also "
       "saved beside this page as an SVG file.</p>\n";
  for (const auto& [a, list] : figs) {
    h += "<h3>" + std::string(a->held_out ? "Held-out" : "Training") + " trace: <code>" +
         xml_escape(a->name) + "</code></h3>\n";
    for (const Figure& f : list)
      h += "<figure>\n" + f.svg + "<figcaption>" + xml_escape(f.caption) + " File: <code>" +
           f.file + "</code></figcaption></figure>\n";
  }

  // provenance
  const json& pv = doc["provenance"];
  h += "<h2>Provenance</h2>\n<table>\n";
  auto prow = [&](const char* k, const std::string& v) {
    h += "<tr><td>" + std::string(k) + "</td><td style=\"text-align:left\">" + xml_escape(v) +
         "</td></tr>\n";
  };
  auto join = [](const json& arr) {
    std::string s;
    for (const auto& v : arr) s += (s.empty() ? "" : ", ") + v.get<std::string>();
    return s.empty() ? std::string("(none)") : s;
  };
  prow("scenario", pv.value("scenario", "") + " (" + pv.value("scenario_source", "") + ")");
  prow("overrides", join(pv.value("overrides", json::array())));
  prow("training references", join(pv.value("train", json::array())));
  prow("held-out references", join(pv.value("test", json::array())));
  prow("instrument", pv.value("instrument", "") + ", " + std::to_string(pv.value("n_nodes", 0)) +
                         " nodes, dt = " + fmt(pv.value("dt_s", 0.0), 6) + " s");
  h += "</table>\n<p>Written by <code>angioforce calibrate</code>; the same numbers are in "
       "<code>weights.json</code>.</p>\n</body></html>\n";

  const std::string index = (std::filesystem::path(dir) / "index.html").string();
  files.push_back({index, std::move(h)});
  return files;
}

std::vector<std::string> write_report(const std::string& dir, const CalibResult& r,
                                      const std::vector<AlignedTrace>& traces, const json& doc) {
  check_output_dir(dir);
  const std::vector<OutputText> files = render_report(dir, r, traces, doc);
  write_files_atomic(files, true);
  std::vector<std::string> written;
  for (const OutputText& f : files) written.push_back(f.path);
  return written;
}

}  // namespace af::calib
