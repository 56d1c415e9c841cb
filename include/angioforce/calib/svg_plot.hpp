#pragma once
/// A small standalone SVG line-plot writer for the calibration report (Fig. 11-13).
///
/// Hand-written on purpose: Debian 12 packages no C++ plotting library that writes standalone
/// SVG (matplot++ and sciplot are not packaged and drive gnuplot; the report must open offline
/// with no external JS). A line plot with axes, 1-2-5 ticks, labels, a legend and units is
/// ~200 lines.

#include <string>
#include <vector>

namespace af::calib {

struct PlotSeries {
  std::string label;         ///< legend text
  std::vector<double> x, y;  ///< same length; non-finite points break the line
  std::string color = "#1f77b4";
  bool dashed = false;
  double width = 1.6;  ///< [px] stroke width
};

struct PlotSpec {
  std::string id = "plot";  ///< unique within one HTML page (names the clip path)
  std::string title;
  std::string x_label;  ///< with its unit, e.g. "time t [s]"
  std::string y_label;  ///< with its unit, e.g. "force [mN]"
  std::vector<PlotSeries> series;
  int width = 760;           ///< [px]
  int height = 340;          ///< [px]
  bool y_from_zero = false;  ///< include 0 in the y range
};

/// Renders `spec` as a standalone <svg> element (no XML prolog, so it can be inlined into
/// HTML as is and also saved as a .svg file). Long series are decimated per pixel column
/// (min and max kept), so a 1 kHz trace of a minute stays a few hundred kB.
std::string svg_line_plot(const PlotSpec& spec);

/// "Nice" tick positions covering [lo, hi] with about `target` steps of 1, 2 or 5 x 10^k.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

/// Escapes &, <, >, " for XML text and attributes.
std::string xml_escape(const std::string& s);

}  // namespace af::calib
