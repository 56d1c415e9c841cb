// libFuzzer target for the frame decoder: any bytes, in any chunking, must neither crash, read
// out of bounds, nor stall; every frame handed out must be well-formed.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "angioforce/device/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace af::proto;
  FrameDecoder d;
  // the first byte picks the chunk size, so that splits inside frames are explored
  const std::size_t chunk = size > 0 ? 1 + data[0] % 64 : 1;
  std::size_t total_payload = 0;
  for (std::size_t i = 0; i < size; i += chunk) {
    const std::size_t n = size - i < chunk ? size - i : chunk;
    d.push(data + i, n, [&](const Frame& f) {
      if (f.payload.size() > kMaxPayload) std::abort();
      if (expected_payload_size(static_cast<std::uint8_t>(f.type)) !=
          static_cast<int>(f.payload.size()))
        std::abort();
      total_payload += f.payload.size();
      Hello h;
      Motion m;
      Force fc;
      Fault fl;
      HelloAck a;
      parse_hello(f.payload, h);
      parse_motion(f.payload, m);
      parse_force(f.payload, fc);
      parse_fault(f.payload, fl);
      parse_hello_ack(f.payload, a);
    });
  }
  // every byte was either skipped, part of a dropped/ok frame, or is still buffered
  const DecoderStats& s = d.stats();
  if (s.bytes_skipped > size) std::abort();
  if (total_payload > size) std::abort();
  return 0;
}
