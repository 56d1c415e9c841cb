// libFuzzer target: the .afrec recording reader. Its contract: a damaged file is reported
// (std::runtime_error, or a Recording marked truncated), never a crash. Each input is read
// twice: as given (so the CRC check itself is fuzzed) and with every complete record's CRC
// recomputed (so the fuzzer reaches the record decoders behind it).
#include <zlib.h>

#include <cstring>
#include <stdexcept>
#include <vector>

#include "angioforce/runtime/recording.hpp"
#include "fuzz_util.hpp"

namespace {

void read_one(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("input.afrec", data, size);
  try {
    (void)af::read_recording(path);
  } catch (const std::runtime_error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  read_one(data, size);
  // frames after the 8-byte magic: u32 length, u8 type, payload, u32 crc32(type, payload)
  std::vector<std::uint8_t> fixed(data, data + size);
  std::size_t pos = 8;
  while (pos + 9 <= fixed.size()) {
    std::uint32_t len;
    std::memcpy(&len, fixed.data() + pos, 4);
    if (len > fixed.size() - pos - 9) break;
    uLong c = crc32(0L, Z_NULL, 0);
    c = crc32(c, fixed.data() + pos + 4, 1);
    if (len > 0) c = crc32(c, fixed.data() + pos + 5, len);
    const auto crc = static_cast<std::uint32_t>(c);
    std::memcpy(fixed.data() + pos + 5 + len, &crc, 4);
    pos += 9 + std::size_t(len);
  }
  read_one(fixed.data(), fixed.size());
  return 0;
}
