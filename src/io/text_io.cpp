#include "text_io.hpp"

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>

#include "angioforce/input_limits.hpp"
#include "angioforce/io/scenario.hpp"

namespace af::io_detail {

std::string read_text_file(const std::filesystem::path& path) {
  return read_regular_file<InputError>(path);
}

void check_json_depth(std::string_view text, const std::string& name, int max_depth) {
  const std::size_t at = json_too_deep_at(text, max_depth);
  if (at == std::string_view::npos) return;
  std::size_t line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  throw InputError(name + ":" + std::to_string(line) + ":" + std::to_string(at - line_start + 1) +
                   ": JSON nested deeper than " + std::to_string(max_depth) + " levels");
}

namespace {

// Captures the parser's position and message instead of throwing, so that a number overflow
// (nlohmann throws out_of_range 406 for 1e999, without a byte position) gets a line and column
// like every syntax error. nlohmann offers no public hook for this; json_sax_dom_parser is its
// documented SAX-to-DOM builder.
struct PositionSax : nlohmann::detail::json_sax_dom_parser<nlohmann::json> {
  using nlohmann::detail::json_sax_dom_parser<nlohmann::json>::json_sax_dom_parser;
  std::size_t position = 0;  // 1-based byte index of the last character read
  std::string token;
  std::string message;
  int id = 0;
  bool parse_error(std::size_t pos, const std::string& last_token,
                   const nlohmann::detail::exception& ex) {
    position = pos;
    token = last_token;
    message = ex.what();
    id = ex.id;
    return false;
  }
};

// "[json.exception.parse_error.101] parse error at line 1, column 3: syntax error ..." ->
// "syntax error ..."
std::string strip_nlohmann_prefix(std::string msg) {
  if (!msg.empty() && msg.front() == '[') {
    const auto close = msg.find("] ");
    if (close != std::string::npos) msg.erase(0, close + 2);
  }
  if (msg.rfind("parse error", 0) == 0) {
    const auto colon = msg.find(": ");
    if (colon != std::string::npos) msg.erase(0, colon + 2);
  }
  return msg;
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& name) {
  check_json_depth(text, name);
  nlohmann::json root;
  PositionSax sax(root, false);
  if (nlohmann::json::sax_parse(text, &sax)) return root;

  // byte position -> 0-based offset of the offending character; for an out-of-range number
  // point at the first character of the number rather than its last
  std::size_t offset = sax.position > 0 ? sax.position - 1 : 0;
  std::string message = strip_nlohmann_prefix(sax.message);
  if (sax.id == 406) {
    if (offset + 1 >= sax.token.size()) offset = offset + 1 - sax.token.size();
    message = "number " + sax.token + " is out of range (not a finite double)";
  }
  if (offset > text.size()) offset = text.size();
  std::size_t line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  const std::size_t col = offset - line_start + 1;
  throw InputError(name + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " + message);
}

std::vector<std::string_view> split_csv_line(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return fields;
    }
    fields.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::optional<double> parse_double(std::string_view field) noexcept {
  field = trim(field);
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return std::nullopt;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
  if (ptr != field.data() + field.size()) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    // from_chars leaves v untouched; strtod says which way: +-HUGE_VAL (reported as not
    // finite by the caller) or an underflow towards 0
    const std::string copy(field);
    return std::strtod(copy.c_str(), nullptr);
  }
  if (ec != std::errc()) return std::nullopt;
  return v;
}

std::string format_double(double v) {
  // shortest round-trip text; plain notation when it is short ("100000", not "1e+05")
  char buf[400];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  const std::string shortest = ec == std::errc() ? std::string(buf, ptr) : std::string("?");
  const auto [fptr, fec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  if (fec == std::errc() && fptr - buf <= 16) return std::string(buf, fptr);
  return shortest;
}

std::string quoted(std::string_view s) {
  return nlohmann::json(excerpt(s)).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string shown(const nlohmann::json& v) {
  return excerpt(v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

}  // namespace af::io_detail
