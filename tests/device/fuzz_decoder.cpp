// libFuzzer target for the frame decoder: any bytes, in any chunking, must neither crash, read
// out of bounds, nor stall; every frame handed out must be well-formed, of version 1 or 2, and
// every payload parser of both versions must survive it.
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
      if (f.version != kVersion && f.version != kVersion2) std::abort();
      if (f.version == kVersion && f.payload.size() > kMaxPayloadV1) std::abort();
      if (!payload_size_ok(f.version, static_cast<std::uint8_t>(f.type), f.payload.size()))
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
      // version 2: a parser that accepts must have filled in a consistent message
      HelloV2 h2;
      MotionV2 m2;
      ForceV2 f2;
      HelloAckV2 a2;
      const char* why = nullptr;
      if (parse_hello_v2(f.payload, h2, &why)) {
        if (f.payload.size() != hello_v2_size(h2.n_channels)) std::abort();
        for (int c = 0; c < h2.n_channels; ++c) {
          const ChannelCaps& k = h2.channel[static_cast<std::size_t>(c)];
          if (!(k.max_force > 0 && k.max_force <= kMaxDeclaredForce)) std::abort();
          if (!(k.max_torque > 0 && k.max_torque <= kMaxDeclaredTorque)) std::abort();
          if (!(k.insertion_min <= k.insertion_max && k.rotation_min <= k.rotation_max))
            std::abort();
        }
      } else if (why == nullptr) {
        std::abort();  // every rejection names its reason
      }
      if (parse_motion_v2(f.payload, m2) && f.payload.size() != motion_v2_size(m2.n_channels))
        std::abort();
      if (parse_force_v2(f.payload, f2) && f.payload.size() != force_v2_size(f2.n_channels))
        std::abort();
      parse_hello_ack_v2(f.payload, a2);
    });
  }
  // every byte was either skipped, part of a dropped/ok frame, or is still buffered
  const DecoderStats& s = d.stats();
  if (s.bytes_skipped > size) std::abort();
  if (total_payload > size) std::abort();
  return 0;
}
