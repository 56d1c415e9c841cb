// Static asset resolution for the training-view server: the only place that turns a request
// target into a file path, so every traversal rule lives here (tests/web/static_files_test.cpp).
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "angioforce/web/server.hpp"

namespace af::web {
namespace fs = std::filesystem;

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// true when `inner` is `root` itself or lies below it (both canonical)
bool is_within(const fs::path& root, const fs::path& inner) {
  auto r = root.begin();
  auto i = inner.begin();
  for (; r != root.end(); ++r, ++i) {
    if (i == inner.end() || *r != *i) return false;
  }
  return true;
}

}  // namespace

std::optional<fs::path> resolve_asset(const fs::path& root, std::string_view target, int& status) {
  status = 400;
  if (target.empty() || target.front() != '/' || target.size() > 2048) return std::nullopt;

  // drop query and fragment, then percent-decode (malformed escapes are refused)
  const std::string_view raw = target.substr(0, target.find_first_of("?#"));
  std::string path;
  path.reserve(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    char c = raw[i];
    if (c == '%') {
      if (i + 2 >= raw.size()) return std::nullopt;
      const int hi = hex_value(raw[i + 1]);
      const int lo = hex_value(raw[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    }
    if (c == '\0' || c == '\\') return std::nullopt;
    path += c;
  }

  // walk the segments: "." and ".." are refused outright (never normalised away), empty
  // segments ("//") are skipped so the path can never become absolute
  fs::path rel;
  std::size_t start = 1;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    const std::string_view seg = std::string_view(path).substr(start, end - start);
    if (!seg.empty()) {
      if (seg == "." || seg == "..") return std::nullopt;
      // hidden files (".git", ".env") are not assets
      if (seg.front() == '.') {
        status = 404;
        return std::nullopt;
      }
      rel /= fs::path(std::string(seg));
    }
    start = end + 1;
  }

  // resolve symlinks and require the result to stay inside the canonical root
  status = 404;
  std::error_code ec;
  const fs::path root_canon = fs::canonical(root, ec);
  if (ec) return std::nullopt;
  fs::path candidate = rel.empty() ? root_canon : root_canon / rel;
  if (fs::is_directory(candidate, ec)) candidate /= "index.html";
  const fs::path canon = fs::canonical(candidate, ec);
  if (ec || !is_within(root_canon, canon)) return std::nullopt;
  if (!fs::is_regular_file(canon, ec)) return std::nullopt;
  status = 200;
  return canon;
}

std::string_view content_type_for(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

std::string default_asset_dir() {
  if (const char* env = std::getenv("ANGIOFORCE_WEB_DIR"); env && *env) return env;
#ifdef AF_WEB_DIST_DIR
  return AF_WEB_DIST_DIR;
#else
  return "web-dist";
#endif
}

std::pair<std::string, std::uint16_t> parse_listen_address(std::string_view text) {
  const std::string shown(text);
  std::string host;
  std::string_view port_text;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos || close + 1 >= text.size() || text[close + 1] != ':')
      throw std::invalid_argument("--listen \"" + shown + "\": expected [ipv6]:port");
    host = std::string(text.substr(1, close - 1));
    port_text = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string_view::npos || colon == 0)
      throw std::invalid_argument("--listen \"" + shown + "\": expected host:port");
    host = std::string(text.substr(0, colon));
    port_text = text.substr(colon + 1);
  }
  if (host == "localhost") host = "127.0.0.1";
  if (port_text.empty() || port_text.size() > 5 ||
      !std::all_of(port_text.begin(), port_text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw std::invalid_argument("--listen \"" + shown + "\": port must be a number in [0, 65535]");
  const unsigned long port = std::stoul(std::string(port_text));
  if (port > 65535)
    throw std::invalid_argument("--listen \"" + shown + "\": port " + std::to_string(port) +
                                " must be in [0, 65535]");
  return {host, static_cast<std::uint16_t>(port)};
}

}  // namespace af::web
