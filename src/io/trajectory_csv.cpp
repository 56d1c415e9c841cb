// Trajectory CSV readers (docs/scenario.md): `t,insertion,rotation` for one instrument, and
// `t,insertion_0,rotation_0,...` for an instrument set; s, m, rad. One reader serves both.
#include <cmath>
#include <string_view>

#include "angioforce/io/scenario.hpp"
#include "ranges.hpp"
#include "text_io.hpp"

namespace af {
namespace {

// the columns of n instruments: t, then (insertion, rotation) per instrument, unsuffixed for one
std::vector<std::string> column_names(int n) {
  if (n == 1) return {"t", "insertion", "rotation"};
  std::vector<std::string> names = {"t"};
  for (int k = 0; k < n; ++k) {
    names.push_back("insertion_" + std::to_string(k));
    names.push_back("rotation_" + std::to_string(k));
  }
  return names;
}

std::vector<Trajectory> read_trajectories(const std::string& path, int n) {
  using io_detail::format_double;
  using io_detail::quoted;
  using io_detail::trim;

  const std::vector<std::string> names = column_names(n);
  const std::size_t width = names.size();
  std::string header;
  for (const auto& c : names) header += (header.empty() ? "" : ",") + c;
  // column i: t (s), then insertion (m) and rotation (rad) in turn
  const auto unit = [](std::size_t i) { return i == 0 ? "s" : (i % 2 == 1 ? "m" : "rad"); };
  // magnitudes no procedure reaches (src/io/ranges.hpp)
  const auto max_of = [](std::size_t i) {
    return i == 0 ? io_detail::kMaxDuration
                  : (i % 2 == 1 ? io_detail::kMaxInsertion : io_detail::kMaxRotation);
  };

  const std::string text = io_detail::read_text_file(path);
  std::string_view rest(text);
  std::size_t line_no = 0;
  bool have_header = false;
  std::vector<Trajectory> set(static_cast<std::size_t>(n));
  std::vector<double> v(width);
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

    // the header comes first and names exactly the columns, in order
    if (!have_header) {
      bool ok = fields.size() == width;
      for (std::size_t i = 0; ok && i < width; ++i) ok = trim(fields[i]) == names[i];
      if (!ok)
        throw InputError(where + ": expected the header " + header + ", got " + quoted(content));
      have_header = true;
      continue;
    }

    if (fields.size() != width) {
      throw InputError(where + ": expected " + std::to_string(width) + " fields (" + header +
                       "), got " + std::to_string(fields.size()));
    }
    for (std::size_t i = 0; i < width; ++i) {
      const std::string_view field = trim(fields[i]);
      const std::string col = ": column " + std::to_string(i + 1) + " (" + names[i] + "): ";
      const auto parsed = io_detail::parse_double(field);
      if (!parsed) throw InputError(where + col + quoted(field) + " is not a number");
      if (!std::isfinite(*parsed)) throw InputError(where + col + quoted(field) + " is not finite");
      v[i] = *parsed;
    }

    // time starts at or after 0 and increases strictly
    const std::vector<double>& t = set[0].t;
    if (t.empty() && v[0] < 0.0) {
      throw InputError(where + ": t = " + format_double(v[0]) + " s must be >= 0");
    }
    if (!t.empty() && !(v[0] > t.back())) {
      throw InputError(where + ": t = " + format_double(v[0]) + " s is not after the previous " +
                       format_double(t.back()) + " s");
    }
    for (std::size_t i = 0; i < width; ++i) {
      if (std::abs(v[i]) > max_of(i)) {
        throw InputError(where + ": " + names[i] + " = " + format_double(v[i]) + " " + unit(i) +
                         " must be in [" + format_double(i == 0 ? 0.0 : -max_of(i)) + ", " +
                         format_double(max_of(i)) + "]");
      }
    }
    for (std::size_t k = 0; k < set.size(); ++k) {
      set[k].t.push_back(v[0]);
      set[k].insertion.push_back(v[1 + 2 * k]);
      set[k].rotation.push_back(v[2 + 2 * k]);
    }
  }
  if (!have_header) throw InputError(path + ": empty file, expected the header " + header);
  if (set[0].t.empty()) throw InputError(path + ": no samples after the header");
  return set;
}

}  // namespace

Trajectory load_trajectory_csv(const std::string& path) {
  return std::move(read_trajectories(path, 1)[0]);
}

std::vector<Trajectory> load_set_trajectory_csv(const std::string& path, int n) {
  if (n < 1)
    throw InputError(path + ": an instrument set has at least 1 instrument, got " +
                     std::to_string(n));
  return read_trajectories(path, n);
}

}  // namespace af
