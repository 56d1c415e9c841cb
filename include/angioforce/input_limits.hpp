#pragma once
/// Limits on untrusted input, shared by every reader (surfaces, scenarios, CSV, weights,
/// recordings, web messages): only regular files are read, and never more than a cap, so that
/// /dev/zero, a FIFO or an endless file is a one-line error naming the file instead of a hang
/// or an exhausted memory; JSON nesting is bounded before a recursive parser or dump sees it;
/// quoted input is cut. Header-only so that modules without a common library can use it.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

namespace af {

/// Largest input file read by default [bytes]: 256 MiB, 25x the largest CT surface in
/// data/vessels and far above any scenario, trajectory or trace written by hand.
inline constexpr std::size_t kMaxInputFileBytes = std::size_t(256) << 20;

/// Reads the whole regular file at `path` (symlinks followed). Throws `Error(message)` with a
/// one-line message "<path>: <problem>" when the file cannot be opened, is not a regular file
/// (directory, FIFO, device), is larger than `max_bytes`, or a read fails.
template <class Error>
std::string read_regular_file(const std::filesystem::path& path,
                              std::size_t max_bytes = kMaxInputFileBytes) {
  const std::string name = path.string();
  // O_NONBLOCK: opening a FIFO without a writer must not hang before fstat can reject it
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw Error(name + ": cannot open: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Error(name + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) {
    const char* what = S_ISDIR(st.st_mode)    ? "a directory"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                       : S_ISCHR(st.st_mode)  ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    throw Error(name + ": cannot read: is " + what + ", not a regular file");
  }
  const auto too_big = [&] {
    return Error(name + ": file is larger than the limit of " + std::to_string(max_bytes >> 20) +
                 " MiB");
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) throw too_big();
  std::string data(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  // the file may grow while read: read up to the cap and one byte more to notice
  for (;;) {
    if (got == data.size()) {
      if (data.size() > max_bytes) throw too_big();
      data.resize(std::min(max_bytes + 1, std::max<std::size_t>(4096, 2 * data.size())));
    }
    const ssize_t n = ::read(fd, data.data() + got, data.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(name + ": read error: " + std::strerror(errno));
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got > max_bytes) throw too_big();
  data.resize(got);
  return data;
}

/// At most `max_chars` bytes of `s`, with "..." appended when cut: for error messages that
/// quote input, so that a 50 MB line is not echoed.
inline std::string excerpt(std::string_view s, std::size_t max_chars = 60) {
  if (s.size() <= max_chars) return std::string(s);
  return std::string(s.substr(0, max_chars)) + "...";
}

/// Deepest JSON nesting accepted (objects and arrays): our formats need fewer than 10 levels;
/// the limit keeps nlohmann's recursive dump, copy and comparison far from the stack's end.
inline constexpr int kMaxJsonDepth = 64;

/// Where JSON text first nests deeper than `max_depth`: the 0-based byte offset of the
/// offending bracket, or npos when it does not. Linear, no recursion, brackets inside strings
/// ignored; run it before parsing text of unknown origin.
inline std::size_t json_too_deep_at(std::string_view text, int max_depth = kMaxJsonDepth) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (in_string) {
      if (ch == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (ch == '"') {
        in_string = false;
      }
    } else if (ch == '"') {
      in_string = true;
    } else if (ch == '[' || ch == '{') {
      if (++depth > max_depth) return i;
    } else if (ch == ']' || ch == '}') {
      --depth;
    }
  }
  return std::string_view::npos;
}

}  // namespace af
