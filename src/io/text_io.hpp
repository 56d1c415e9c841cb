#pragma once
// Internal helpers of af_io shared by the JSON and CSV readers: whole-file reading, JSON parsing
// with file:line:col messages, CSV field splitting and strict number parsing.

#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "angioforce/input_limits.hpp"

namespace af::io_detail {

/// Reads a whole regular file of at most kMaxInputFileBytes (angioforce/input_limits.hpp).
/// Throws InputError "<path>: <problem>" (cannot open, not a regular file, too large).
std::string read_text_file(const std::filesystem::path& path);

/// Throws InputError "<name>:LINE:COL: JSON nested deeper than N levels" at the first bracket
/// past `max_depth` (af::json_too_deep_at).
void check_json_depth(std::string_view text, const std::string& name,
                      int max_depth = kMaxJsonDepth);

/// Parses JSON text strictly (no comments, at most kMaxJsonDepth levels). Throws InputError
/// "<name>:LINE:COL: <message>" with LINE and COL (1-based, COL in bytes) computed from the
/// parser's byte position.
nlohmann::json parse_json_text(const std::string& text, const std::string& name);

/// Splits one CSV line at commas (no quoting: every field of our formats is a number or a
/// plain name). A trailing '\r' is dropped; fields keep surrounding blanks.
std::vector<std::string_view> split_csv_line(std::string_view line);

/// Removes blanks (space, tab) at both ends.
std::string_view trim(std::string_view s) noexcept;

/// Parses a whole field as a double (round-trip exact, std::from_chars), allowing surrounding
/// blanks and a leading '+'. nullopt when the field is not a number; non-finite literals
/// ("nan", "inf") parse and are reported by the caller.
std::optional<double> parse_double(std::string_view field) noexcept;

/// Shortest decimal text that reads back to the same double (std::to_chars).
std::string format_double(double v);

/// `s` as a quoted, escaped JSON string (for messages that show a bad field), cut to 60 bytes
/// plus "..." when longer (af::excerpt).
std::string quoted(std::string_view s);

/// `v` as compact JSON text for an error message, cut like `quoted`.
std::string shown(const nlohmann::json& v);

}  // namespace af::io_detail
