// Standalone SVG line plots for the calibration report. Hand-written: see svg_plot.hpp for why.
#include "angioforce/calib/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace af::calib {

namespace {

std::string num(double v, int precision = 6) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

// pixel coordinates with 0.1 px resolution keep files small
std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// tick label: as few digits as the tick step needs
std::string tick_label(double v, double step) {
  if (std::abs(v) < 1e-12 * std::max(1.0, std::abs(step))) v = 0.0;
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals, 9), v);
  return buf;
}

}  // namespace

std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (hi <= lo) hi = lo + 1.0;
  // step = 1, 2 or 5 times a power of ten, the one closest above (hi - lo) / target
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double v = first; v <= hi + 1e-9 * step && ticks.size() < 100; v += step) ticks.push_back(v);
  return ticks;
}

std::string svg_line_plot(const PlotSpec& spec) {
  // plot area inside margins for title, tick labels, axis labels and the legend below
  const double w = spec.width, h = spec.height;
  const double left = 70, right = 20, top = 34;
  const int n_series = static_cast<int>(spec.series.size());
  const int legend_rows = (n_series + 2) / 3;
  const double bottom = 52 + 18.0 * legend_rows;
  const double pw = w - left - right, ph = h - top - bottom;

  // data range over every finite point
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
  double y_lo = x_lo, y_hi = -x_lo;
  for (const PlotSeries& s : spec.series)
    for (std::size_t k = 0; k < std::min(s.x.size(), s.y.size()); ++k) {
      if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) continue;
      x_lo = std::min(x_lo, s.x[k]);
      x_hi = std::max(x_hi, s.x[k]);
      y_lo = std::min(y_lo, s.y[k]);
      y_hi = std::max(y_hi, s.y[k]);
    }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  if (spec.y_from_zero) y_lo = std::min(y_lo, 0.0), y_hi = std::max(y_hi, 0.0);
  if (x_hi <= x_lo) x_hi = x_lo + 1.0;
  if (y_hi <= y_lo) y_hi = y_lo + (y_lo == 0.0 ? 1.0 : std::abs(y_lo) * 0.1);
  // y axis: 4 % headroom both ways (0 stays the bottom when the data start there); x axis:
  // snapped to the nearest tick outside when that is within 5 % of the range (t = 0 shows)
  const double y_pad = 0.04 * (y_hi - y_lo);
  if (!(spec.y_from_zero && y_lo == 0.0)) y_lo -= y_pad;
  y_hi += y_pad;
  const std::vector<double> xt0 = nice_ticks(x_lo, x_hi, 8);
  const double xstep0 = xt0.size() > 1 ? xt0[1] - xt0[0] : (x_hi - x_lo);
  const double x_range = x_hi - x_lo;
  const double x_lo_snap = std::floor(x_lo / xstep0 + 1e-9) * xstep0;
  const double x_hi_snap = std::ceil(x_hi / xstep0 - 1e-9) * xstep0;
  if (x_lo - x_lo_snap <= 0.05 * x_range) x_lo = x_lo_snap;
  if (x_hi_snap - x_hi <= 0.05 * x_range) x_hi = x_hi_snap;
  const std::vector<double> xt = nice_ticks(x_lo, x_hi, 8);
  const std::vector<double> yt = nice_ticks(y_lo, y_hi, 6);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : (x_hi - x_lo);

  auto X = [&](double x) { return left + (x - x_lo) / (x_hi - x_lo) * pw; };
  auto Y = [&](double y) { return top + (y_hi - y) / (y_hi - y_lo) * ph; };

  std::string o;
  o.reserve(64 * 1024);
  o += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(w) + "\" height=\"" + num(h) +
       "\" viewBox=\"0 0 " + num(w) + " " + num(h) +
       "\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"12\">\n";
  o += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o += "<text x=\"" + px(w / 2) +
       "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\" "
       "font-weight=\"bold\">" +
       xml_escape(spec.title) + "</text>\n";

  // grid and ticks
  o += "<g stroke=\"#e3e3e3\" stroke-width=\"1\">\n";
  for (double v : xt)
    o += "<line x1=\"" + px(X(v)) + "\" y1=\"" + px(top) + "\" x2=\"" + px(X(v)) + "\" y2=\"" +
         px(top + ph) + "\"/>\n";
  for (double v : yt)
    o += "<line x1=\"" + px(left) + "\" y1=\"" + px(Y(v)) + "\" x2=\"" + px(left + pw) +
         "\" y2=\"" + px(Y(v)) + "\"/>\n";
  o += "</g>\n";
  o += "<g font-size=\"11\" fill=\"#333\">\n";
  for (double v : xt)
    o += "<text x=\"" + px(X(v)) + "\" y=\"" + px(top + ph + 15) + "\" text-anchor=\"middle\">" +
         tick_label(v, xstep) + "</text>\n";
  for (double v : yt)
    o += "<text x=\"" + px(left - 6) + "\" y=\"" + px(Y(v) + 4) + "\" text-anchor=\"end\">" +
         tick_label(v, yt.size() > 1 ? yt[1] - yt[0] : 1.0) + "</text>\n";
  o += "</g>\n";
  // zero line when 0 is inside the y range
  if (y_lo < 0.0 && y_hi > 0.0)
    o += "<line x1=\"" + px(left) + "\" y1=\"" + px(Y(0)) + "\" x2=\"" + px(left + pw) +
         "\" y2=\"" + px(Y(0)) + "\" stroke=\"#999\" stroke-width=\"1\"/>\n";
  // frame and axis labels
  o += "<rect x=\"" + px(left) + "\" y=\"" + px(top) + "\" width=\"" + px(pw) + "\" height=\"" +
       px(ph) + "\" fill=\"none\" stroke=\"#333\" stroke-width=\"1\"/>\n";
  o += "<text x=\"" + px(left + pw / 2) + "\" y=\"" + px(top + ph + 34) +
       "\" text-anchor=\"middle\">" + xml_escape(spec.x_label) + "</text>\n";
  o += "<text transform=\"translate(16," + px(top + ph / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">" + xml_escape(spec.y_label) + "</text>\n";

  // the lines, clipped to the plot area, decimated to min/max per pixel column
  const std::string clip_id = "clip-" + (spec.id.empty() ? std::string("plot") : spec.id);
  o += "<clipPath id=\"" + clip_id + "\"><rect x=\"" + px(left) + "\" y=\"" + px(top) +
       "\" width=\"" + px(pw) + "\" height=\"" + px(ph) + "\"/></clipPath>\n";
  // drawn in reverse order, so the first series (the reference) lies on top of the others
  for (auto sit = spec.series.rbegin(); sit != spec.series.rend(); ++sit) {
    const PlotSeries& s = *sit;
    const std::size_t n = std::min(s.x.size(), s.y.size());
    std::string d;
    bool pen_down = false;
    int col = std::numeric_limits<int>::min();
    double cmin = 0, cmax = 0, cfirst = 0, clast = 0, cx = 0;
    auto flush = [&]() {
      if (col == std::numeric_limits<int>::min()) return;
      // first, extremes in time order are not known: draw first -> min -> max -> last
      d += (pen_down ? " L" : " M") + px(cx) + "," + px(Y(cfirst));
      pen_down = true;
      if (cmin != cfirst || cmax != cfirst) {
        d += " L" + px(cx) + "," + px(Y(cmin)) + " L" + px(cx) + "," + px(Y(cmax));
      }
      if (clast != cmax) d += " L" + px(cx) + "," + px(Y(clast));
    };
    for (std::size_t k = 0; k < n; ++k) {
      if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) {
        flush();
        col = std::numeric_limits<int>::min();
        pen_down = false;
        continue;
      }
      const double xp = X(s.x[k]);
      const int c = static_cast<int>(std::floor(xp));  // one column per pixel
      if (c != col) {
        flush();
        col = c;
        cx = xp;
        cmin = cmax = cfirst = clast = s.y[k];
      } else {
        cmin = std::min(cmin, s.y[k]);
        cmax = std::max(cmax, s.y[k]);
        clast = s.y[k];
      }
    }
    flush();
    if (d.empty()) continue;
    o += "<path clip-path=\"url(#" + clip_id + ")\" fill=\"none\" stroke=\"" + s.color +
         "\" stroke-width=\"" + num(s.width) + "\" stroke-linejoin=\"round\"" +
         (s.dashed ? " stroke-dasharray=\"6,4\"" : "") + " d=\"" + d.substr(1) + "\"/>\n";
  }

  // legend below the x label, three entries per row
  for (int i = 0; i < n_series; ++i) {
    const PlotSeries& s = spec.series[static_cast<std::size_t>(i)];
    const double lx = left + (i % 3) * (pw / 3.0);
    const double ly = top + ph + 50 + 18.0 * (i / 3);
    o += "<line x1=\"" + px(lx) + "\" y1=\"" + px(ly - 4) + "\" x2=\"" + px(lx + 28) + "\" y2=\"" +
         px(ly - 4) + "\" stroke=\"" + s.color + "\" stroke-width=\"" +
         num(std::max(2.0, s.width)) + "\"" + (s.dashed ? " stroke-dasharray=\"6,4\"" : "") +
         "/>\n";
    o +=
        "<text x=\"" + px(lx + 34) + "\" y=\"" + px(ly) + "\">" + xml_escape(s.label) + "</text>\n";
  }
  o += "</svg>\n";
  return o;
}

}  // namespace af::calib
