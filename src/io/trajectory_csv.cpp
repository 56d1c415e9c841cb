// Trajectory CSV reader: `t,insertion,rotation` in s, m, rad (docs/scenario.md).
#include <cmath>
#include <string_view>

#include "angioforce/io/scenario.hpp"
#include "ranges.hpp"
#include "text_io.hpp"

namespace af {

Trajectory load_trajectory_csv(const std::string& path) {
  using io_detail::format_double;
  using io_detail::quoted;
  using io_detail::trim;

  const std::string text = io_detail::read_text_file(path);
  std::string_view rest(text);
  std::size_t line_no = 0;
  bool have_header = false;
  Trajectory traj;
  static constexpr const char* kNames[3] = {"t", "insertion", "rotation"};
  static constexpr const char* kUnits[3] = {"s", "m", "rad"};

  while (!rest.empty()) {
    const std::size_t nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    ++line_no;
    // blank lines and '#' comments are skipped everywhere
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    const auto fields = io_detail::split_csv_line(line);

    // the header comes first and names exactly the three columns, in order
    if (!have_header) {
      bool ok = fields.size() == 3;
      for (std::size_t i = 0; ok && i < 3; ++i) ok = trim(fields[i]) == kNames[i];
      if (!ok) {
        throw InputError(where + ": expected the header t,insertion,rotation, got " +
                         quoted(content));
      }
      have_header = true;
      continue;
    }

    if (fields.size() != 3) {
      throw InputError(where + ": expected 3 fields (t,insertion,rotation), got " +
                       std::to_string(fields.size()));
    }
    double v[3];
    for (int i = 0; i < 3; ++i) {
      const std::string_view field = trim(fields[static_cast<std::size_t>(i)]);
      const std::string col = ": column " + std::to_string(i + 1) + " (" + kNames[i] + "): ";
      const auto parsed = io_detail::parse_double(field);
      if (!parsed) throw InputError(where + col + quoted(field) + " is not a number");
      if (!std::isfinite(*parsed)) throw InputError(where + col + quoted(field) + " is not finite");
      v[i] = *parsed;
    }

    // time starts at or after 0 and increases strictly
    if (traj.t.empty() && v[0] < 0.0) {
      throw InputError(where + ": t = " + format_double(v[0]) + " " + kUnits[0] + " must be >= 0");
    }
    if (!traj.t.empty() && !(v[0] > traj.t.back())) {
      throw InputError(where + ": t = " + format_double(v[0]) + " s is not after the previous " +
                       format_double(traj.t.back()) + " s");
    }
    // magnitudes no procedure reaches (src/io/ranges.hpp)
    static constexpr double kMax[3] = {io_detail::kMaxDuration, io_detail::kMaxInsertion,
                                       io_detail::kMaxRotation};
    for (int i = 0; i < 3; ++i) {
      if (std::abs(v[i]) > kMax[i]) {
        throw InputError(where + ": " + kNames[i] + " = " + format_double(v[i]) + " " + kUnits[i] +
                         " must be in [" + format_double(i == 0 ? 0.0 : -kMax[i]) + ", " +
                         format_double(kMax[i]) + "]");
      }
    }
    traj.t.push_back(v[0]);
    traj.insertion.push_back(v[1]);
    traj.rotation.push_back(v[2]);
  }
  if (!have_header)
    throw InputError(path + ": empty file, expected the header t,insertion,rotation");
  if (traj.t.empty()) throw InputError(path + ": no samples after the header");
  return traj;
}

}  // namespace af
