#pragma once
// Shared by the libFuzzer targets of the file readers: the input is written to a file in a
// per-process scratch directory, then the reader opens it as a user's file would be.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace af::fuzz {

/// Writes `size` bytes to <scratch>/<name> (replacing it) and returns its path. The scratch
/// directory is $AF_FUZZ_TMP, else /dev/shm or the system temp directory, plus the process id.
inline std::string write_input(const std::string& name, const std::uint8_t* data,
                               std::size_t size) {
  static const std::filesystem::path dir = [] {
    const char* env = std::getenv("AF_FUZZ_TMP");
    std::filesystem::path base = env && *env ? env
                                 : std::filesystem::is_directory("/dev/shm")
                                     ? "/dev/shm"
                                     : std::filesystem::temp_directory_path();
    base /= "af-fuzz-" + std::to_string(::getpid());
    std::filesystem::create_directories(base);
    return base;
  }();
  const std::filesystem::path p = dir / name;
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return p.string();
}

}  // namespace af::fuzz
