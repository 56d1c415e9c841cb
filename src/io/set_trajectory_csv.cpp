// Trajectory CSV of an instrument set (docs/scenario.md "Instrument sets"):
// `t,insertion_0,rotation_0,insertion_1,rotation_1[,insertion_2,rotation_2]` in s, m, rad.
#include <cmath>
#include <string_view>

#include "angioforce/io/scenario.hpp"
#include "ranges.hpp"
#include "text_io.hpp"

namespace af {

std::vector<Trajectory> load_set_trajectory_csv(const std::string& path, int n) {
  using io_detail::format_double;
  using io_detail::quoted;
  using io_detail::trim;

  std::vector<std::string> names = {"t"};
  for (int k = 0; k < n; ++k) {
    names.push_back("insertion_" + std::to_string(k));
    names.push_back("rotation_" + std::to_string(k));
  }
  std::string header;
  for (const auto& c : names) header += (header.empty() ? "" : ",") + c;
  const std::size_t width = names.size();

  const std::string text = io_detail::read_text_file(path);
  std::string_view rest(text);
  std::size_t line_no = 0;
  bool have_header = false;
  std::vector<Trajectory> set(static_cast<std::size_t>(n));
  while (!rest.empty()) {
    const std::size_t nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    ++line_no;
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    const auto fields = io_detail::split_csv_line(line);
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
    std::vector<double> v(width);
    for (std::size_t i = 0; i < width; ++i) {
      const std::string_view field = trim(fields[i]);
      const std::string col = ": column " + std::to_string(i + 1) + " (" + names[i] + "): ";
      const auto parsed = io_detail::parse_double(field);
      if (!parsed) throw InputError(where + col + quoted(field) + " is not a number");
      if (!std::isfinite(*parsed)) throw InputError(where + col + quoted(field) + " is not finite");
      const bool rot = i > 0 && i % 2 == 0;
      const double lim = i == 0 ? io_detail::kMaxDuration
                                : (rot ? io_detail::kMaxRotation : io_detail::kMaxInsertion);
      if (std::abs(*parsed) > lim || (i == 0 && *parsed < 0.0)) {
        throw InputError(where + col + format_double(*parsed) + " must be in [" +
                         format_double(i == 0 ? 0.0 : -lim) + ", " + format_double(lim) + "]");
      }
      v[i] = *parsed;
    }
    if (!set[0].t.empty() && !(v[0] > set[0].t.back())) {
      throw InputError(where + ": t = " + format_double(v[0]) + " s is not after the previous " +
                       format_double(set[0].t.back()) + " s");
    }
    for (int k = 0; k < n; ++k) {
      set[k].t.push_back(v[0]);
      set[k].insertion.push_back(v[1 + 2 * k]);
      set[k].rotation.push_back(v[2 + 2 * k]);
    }
  }
  if (!have_header) throw InputError(path + ": empty file, expected the header " + header);
  if (set[0].t.empty()) throw InputError(path + ": no samples after the header");
  return set;
}

}  // namespace af
