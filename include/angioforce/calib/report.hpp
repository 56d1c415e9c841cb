#pragma once
/// The calibration report: report/index.html (self-contained: inline SVG, no scripts, opens
/// offline) and the figures as SVG files beside it: Fig. 11 (collision and friction, ours vs
/// reference), Fig. 12 (fused vs unfused vs reference total), Fig. 13 (error over time with and
/// without fusion) for each trace, and the table of weights and errors beside the paper's.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "angioforce/calib/calibrate.hpp"
#include "angioforce/output/output_file.hpp"

namespace af::calib {

/// The report's files under `dir` (index.html and the SVG figures) with their contents, written
/// nowhere. The numbers in the tables are taken from `weights_doc` (weights_to_json of the same
/// result), so the report and weights.json agree by construction; each number's cell carries
/// data-key="<json pointer>" and data-value="<the exact JSON number>".
std::vector<OutputText> render_report(const std::string& dir, const CalibResult& result,
                                      const std::vector<AlignedTrace>& traces,
                                      const nlohmann::json& weights_doc);

/// Writes render_report's files into `dir` (created if missing) as one af::write_files_atomic:
/// all of them or, on failure, none. Returns the paths written. Throws af::OutputError.
std::vector<std::string> write_report(const std::string& dir, const CalibResult& result,
                                      const std::vector<AlignedTrace>& traces,
                                      const nlohmann::json& weights_doc);

}  // namespace af::calib
