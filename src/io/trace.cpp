// Trace CSV writer and reader (docs/architecture.md §3, §7; docs/scenario.md "Trace CSV").
#include "angioforce/io/trace.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>

#include "angioforce/io/scenario.hpp"
#include "angioforce/output/output_file.hpp"
#include "text_io.hpp"

namespace af {

namespace {

constexpr int kNumTraceColumns = 15;
constexpr std::array<const char*, kNumTraceColumns> kTraceColumns = {
    "t",     "insertion",   "rotation",   "tip_x",           "tip_y",
    "tip_z", "f_collision", "f_friction", "f_blood",         "f_viscous",
    "f_sum", "f_fused",     "f_proximal", "torque_proximal", "contacts"};
constexpr int kContactsColumn = 14;

// the double fields of a report in column order (contacts, column 14, is separate)
std::array<double*, kNumTraceColumns - 1> double_fields(StepReport& r) {
  return {&r.t,         &r.insertion,   &r.rotation,   &r.p_tip.x(),      &r.p_tip.y(),
          &r.p_tip.z(), &r.f_collision, &r.f_friction, &r.f_blood,        &r.f_viscous,
          &r.f_sum,     &r.f_fused,     &r.f_proximal, &r.torque_proximal};
}

// Appends the shortest round-trip text of v; a non-finite value is written as an empty field
// ("not available", e.g. blood and viscous forces in a MuJoCo reference trace).
void append_double(std::string& line, double v) {
  if (!std::isfinite(v)) return;
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, ec == std::errc() ? ptr : buf);
}

}  // namespace

const char* trace_header() noexcept {
  return "t,insertion,rotation,tip_x,tip_y,tip_z,f_collision,f_friction,f_blood,f_viscous,"
         "f_sum,f_fused,f_proximal,torque_proximal,contacts,tip_rotation,tip_branch";
}

void write_trace_csv(const std::string& path, const std::vector<StepReport>& reports) {
  // one OutputFile: a reader (or a failed run) never sees a half-written trace, and a symlink,
  // device or FIFO given as the path is never replaced (docs/output-files.md)
  OutputFile f(path);
  std::string line;
  line.reserve(512);
  line = trace_header();
  line += '\n';
  f.write(line);
  for (const StepReport& r0 : reports) {
    StepReport r = r0;
    line.clear();
    for (double* v : double_fields(r)) {
      append_double(line, *v);
      line += ',';
    }
    line += std::to_string(r.contacts);
    // appended after the original columns (docs/scenario.md "Trace CSV")
    line += ',';
    append_double(line, r.tip_rotation);
    line += ',';
    line += std::to_string(r.tip_branch);
    line += '\n';
    f.write(line);
  }
  f.commit();
}

std::string set_trace_header(int n) {
  // the single-instrument columns after t, each with the instrument's index
  const std::string single = trace_header();
  std::vector<std::string> cols;
  std::size_t start = single.find(',') + 1;
  for (;;) {
    const std::size_t comma = single.find(',', start);
    cols.push_back(single.substr(start, comma == std::string::npos ? comma : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  for (const char* c : {"f_device_normal", "f_device_friction", "device_contacts"})
    cols.push_back(c);
  std::string h = "t";
  for (int k = 0; k < n; ++k) {
    for (const auto& c : cols) h += "," + c + "_" + std::to_string(k);
  }
  return h;
}

void write_set_trace_csv(const std::string& path, const std::vector<CoaxialStepReport>& reports) {
  OutputFile f(path);
  const int n = reports.empty() ? 2 : reports.front().n;
  std::string line = set_trace_header(n);
  line += '\n';
  f.write(line);
  for (const CoaxialStepReport& cr : reports) {
    line.clear();
    append_double(line, cr.instrument[0].t);
    for (int k = 0; k < cr.n; ++k) {
      StepReport r = cr.instrument[k];
      bool first = true;
      for (double* v : double_fields(r)) {
        if (first) {  // t is the row's, once
          first = false;
          continue;
        }
        line += ',';
        append_double(line, *v);
      }
      line += ',' + std::to_string(r.contacts) + ',';
      append_double(line, r.tip_rotation);
      line += ',' + std::to_string(r.tip_branch) + ',';
      append_double(line, cr.device[k].f_normal);
      line += ',';
      append_double(line, cr.device[k].f_friction);
      line += ',' + std::to_string(cr.device[k].contacts);
    }
    line += '\n';
    f.write(line);
  }
  f.commit();
}

std::vector<TraceRow> read_trace_csv(const std::string& path, int instrument, bool require_forces) {
  using io_detail::parse_double;
  using io_detail::quoted;
  using io_detail::split_csv_line;
  using io_detail::trim;

  const std::string text = io_detail::read_text_file(path);
  std::string_view rest(text);
  std::size_t line_no = 0;
  auto next_line = [&](std::string_view& line) {
    if (rest.empty()) return false;
    const std::size_t nl = rest.find('\n');
    line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    ++line_no;
    return true;
  };

  // header: map each known column to its field index; unknown columns are ignored (measured
  // data may carry more), duplicates and missing required ones are errors
  std::string_view line;
  if (!next_line(line) || trim(line).empty()) {
    throw InputError(path + ": empty file, expected a header starting with t");
  }
  const auto names = split_csv_line(line);
  // the column names read: those of trace_header(), or of instrument k of a set trace (t, then
  // each with the suffix _k)
  if (instrument < -1 || instrument > 99)
    throw InputError(path + ": instrument " + std::to_string(instrument) + " must be in 0..99");
  std::array<std::string, kNumTraceColumns> column;
  std::string suffix;
  if (instrument >= 0) {
    char b[8];
    std::snprintf(b, sizeof b, "_%d", instrument);
    suffix = b;
  }
  for (int c = 0; c < kNumTraceColumns; ++c) {
    column[c] = kTraceColumns[c];
    if (c > 0) column[c].append(suffix);
  }
  std::array<int, kNumTraceColumns> field_of{};
  field_of.fill(-1);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string_view name = trim(names[i]);
    for (int c = 0; c < kNumTraceColumns; ++c) {
      if (name != column[c]) continue;
      if (field_of[c] >= 0) {
        throw InputError(path + ":1: column " + std::to_string(i + 1) + ": duplicate column " +
                         std::string(name));
      }
      field_of[c] = static_cast<int>(i);
    }
  }
  for (int c : {0, 6, 7}) {
    if (field_of[c] < 0 && (c == 0 || require_forces)) {
      throw InputError(path + ":1: missing required column " + column[c] +
                       " (required: " + column[0] + ", " + column[6] + ", " + column[7] + ")");
    }
  }

  // rows
  std::vector<TraceRow> rows;
  double t_prev = 0.0;
  while (next_line(line)) {
    if (trim(line).empty()) continue;
    const auto fields = split_csv_line(line);
    const std::string where = path + ":" + std::to_string(line_no);
    if (fields.size() != names.size()) {
      throw InputError(where + ": expected " + std::to_string(names.size()) +
                       " fields as in the header, got " + std::to_string(fields.size()));
    }
    TraceRow row;
    auto fields_of_row = double_fields(row);
    for (int c = 0; c < kNumTraceColumns; ++c) {
      const int fi = field_of[c];
      const bool required = c == 0 || (require_forces && (c == 6 || c == 7));
      const std::string col = ": column " + std::to_string(fi + 1) + " (" + column[c] + "): ";
      double v = std::nan("");
      if (fi >= 0) {
        const std::string_view field = trim(fields[static_cast<std::size_t>(fi)]);
        if (field.empty()) {
          if (required) throw InputError(where + col + "empty value in a required column");
        } else {
          const auto parsed = parse_double(field);
          if (!parsed) throw InputError(where + col + quoted(field) + " is not a number");
          if (!std::isfinite(*parsed))
            throw InputError(where + col + quoted(field) + " is not finite");
          v = *parsed;
        }
      }
      if (c == kContactsColumn) {
        // contacts is a count; absent or empty reads as 0
        if (std::isnan(v)) v = 0.0;
        if (v < 0.0 || v != std::floor(v) || v > 1e9) {
          throw InputError(where + col + io_detail::format_double(v) +
                           " is not a non-negative integer");
        }
        row.contacts = static_cast<int>(v);
      } else {
        *fields_of_row[static_cast<std::size_t>(c)] = v;
      }
    }
    if (!rows.empty() && !(row.t > t_prev)) {
      throw InputError(where + ": t = " + io_detail::format_double(row.t) +
                       " s is not after the previous " + io_detail::format_double(t_prev) + " s");
    }
    t_prev = row.t;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace af
