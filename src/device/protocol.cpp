// Frame encoding and the streaming decoder of docs/protocol.md. Hand-written: the protocol is
// ours and small (a generic serialization library would not give the fixed, firmware-friendly
// byte layout, nor allocation-free decoding on the haptic thread).
#include "angioforce/device/protocol.hpp"

#include <cmath>
#include <cstring>

namespace af::proto {
namespace {

// little-endian writers and readers, independent of the host's byte order
void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f64(std::uint8_t* p, double v) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  put_u64(p, u);
}
std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
double get_f64(const std::uint8_t* p) noexcept {
  const std::uint64_t u = get_u64(p);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}

}  // namespace

std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc) noexcept {
  // bitwise CRC-16/CCITT-FALSE: a table buys nothing at ~30 bytes per frame
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= static_cast<std::uint16_t>(data[i] << 8);
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

bool known_type(std::uint8_t type) noexcept {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello:
    case MsgType::kHelloAck:
    case MsgType::kMotion:
    case MsgType::kForce:
    case MsgType::kHeartbeat:
    case MsgType::kFault:
      return true;
  }
  return false;
}

bool payload_size_ok(std::uint8_t version, std::uint8_t type, std::size_t length) noexcept {
  if (version == kVersion) {
    const int e = expected_payload_size(type);
    return e >= 0 && static_cast<std::size_t>(e) == length;
  }
  if (version != kVersion2) return false;
  // the variable messages: one of the sizes of 1..kMaxChannels channels
  const auto one_of = [length](std::size_t (*size)(int) noexcept) {
    for (int n = 1; n <= kMaxChannels; ++n)
      if (size(n) == length) return true;
    return false;
  };
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello:
      return one_of(hello_v2_size);
    case MsgType::kHelloAck:
      return length == kHelloAckV2Size;
    case MsgType::kMotion:
      return one_of(motion_v2_size);
    case MsgType::kForce:
      return one_of(force_v2_size);
    case MsgType::kHeartbeat:
      return length == 0;
    case MsgType::kFault:
      return length == kFaultSize;
  }
  return false;
}

int expected_payload_size(std::uint8_t type) noexcept {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello:
      return static_cast<int>(kHelloSize);
    case MsgType::kHelloAck:
      return static_cast<int>(kHelloAckSize);
    case MsgType::kMotion:
      return static_cast<int>(kMotionSize);
    case MsgType::kForce:
      return static_cast<int>(kForceSize);
    case MsgType::kHeartbeat:
      return 0;
    case MsgType::kFault:
      return static_cast<int>(kFaultSize);
  }
  return -1;
}

std::size_t encode_frame(MsgType type, std::uint16_t sequence,
                         std::span<const std::uint8_t> payload, std::uint8_t* out,
                         std::uint8_t version) noexcept {
  if (payload.size() > (version == kVersion ? kMaxPayloadV1 : kMaxPayload)) return 0;
  // header, payload, then the CRC over version..payload
  out[0] = kSync0;
  out[1] = kSync1;
  out[2] = version;
  out[3] = static_cast<std::uint8_t>(type);
  put_u16(out + 4, static_cast<std::uint16_t>(payload.size()));
  put_u16(out + 6, sequence);
  if (!payload.empty()) std::memcpy(out + kHeaderSize, payload.data(), payload.size());
  const std::size_t body = kHeaderSize + payload.size();
  put_u16(out + body, crc16(out + 2, body - 2));
  return body + kCrcSize;
}

std::size_t encode_hello(const Hello& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  std::uint8_t p[kHelloSize];
  std::memcpy(p, m.name.data(), kDeviceNameSize);
  p[kDeviceNameSize] = m.dof;
  std::uint8_t* q = p + kDeviceNameSize + 1;
  for (double v : {m.max_force, m.max_torque, m.insertion_resolution, m.rotation_resolution,
                   m.insertion_min, m.insertion_max, m.rotation_min, m.rotation_max}) {
    put_f64(q, v);
    q += 8;
  }
  return encode_frame(MsgType::kHello, seq, {p, sizeof p}, out);
}

std::size_t encode_hello_ack(const HelloAck& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  std::uint8_t p[kHelloAckSize];
  put_u32(p, m.rate_hz);
  put_u16(p + 4, m.watchdog_ms);
  return encode_frame(MsgType::kHelloAck, seq, {p, sizeof p}, out);
}

std::size_t encode_motion(const Motion& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  std::uint8_t p[kMotionSize];
  put_u32(p, m.device_time_us);
  put_f64(p + 4, m.insertion);
  put_f64(p + 12, m.rotation);
  put_u16(p + 20, m.buttons);
  return encode_frame(MsgType::kMotion, seq, {p, sizeof p}, out);
}

std::size_t encode_force(const Force& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  std::uint8_t p[kForceSize];
  put_u16(p, m.answered_sequence);
  put_f64(p + 2, m.force);
  put_f64(p + 10, m.torque);
  p[18] = m.flags;
  return encode_frame(MsgType::kForce, seq, {p, sizeof p}, out);
}

std::size_t encode_heartbeat(std::uint16_t seq, std::uint8_t* out) noexcept {
  return encode_frame(MsgType::kHeartbeat, seq, {}, out);
}

std::size_t encode_fault(const Fault& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  std::uint8_t p[kFaultSize];
  put_u16(p, m.code);
  put_u16(p + 2, m.detail);
  return encode_frame(MsgType::kFault, seq, {p, sizeof p}, out);
}

std::size_t encode_heartbeat(std::uint16_t seq, std::uint8_t* out, std::uint8_t version) noexcept {
  return encode_frame(MsgType::kHeartbeat, seq, {}, out, version);
}

std::size_t encode_fault(const Fault& m, std::uint16_t seq, std::uint8_t* out,
                         std::uint8_t version) noexcept {
  std::uint8_t p[kFaultSize];
  put_u16(p, m.code);
  put_u16(p + 2, m.detail);
  return encode_frame(MsgType::kFault, seq, {p, sizeof p}, out, version);
}

namespace {
bool channels_ok(int n) noexcept { return n >= 1 && n <= kMaxChannels; }
}  // namespace

std::size_t encode_hello_v2(const HelloV2& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  if (!channels_ok(m.n_channels)) return 0;
  std::uint8_t p[hello_v2_size(kMaxChannels)];
  std::memcpy(p, m.name.data(), kDeviceNameSize);
  p[kDeviceNameSize] = m.n_channels;
  std::uint8_t* q = p + kDeviceNameSize + 1;
  for (int c = 0; c < m.n_channels; ++c) {
    const ChannelCaps& k = m.channel[static_cast<std::size_t>(c)];
    for (double v : {k.max_force, k.max_torque, k.insertion_resolution, k.rotation_resolution,
                     k.insertion_min, k.insertion_max, k.rotation_min, k.rotation_max}) {
      put_f64(q, v);
      q += 8;
    }
  }
  return encode_frame(MsgType::kHello, seq, {p, hello_v2_size(m.n_channels)}, out, kVersion2);
}

std::size_t encode_hello_ack_v2(const HelloAckV2& m, std::uint16_t seq,
                                std::uint8_t* out) noexcept {
  if (!channels_ok(m.n_channels)) return 0;
  std::uint8_t p[kHelloAckV2Size];
  put_u32(p, m.rate_hz);
  put_u16(p + 4, m.watchdog_ms);
  p[6] = m.n_channels;
  return encode_frame(MsgType::kHelloAck, seq, {p, sizeof p}, out, kVersion2);
}

std::size_t encode_motion_v2(const MotionV2& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  if (!channels_ok(m.n_channels)) return 0;
  std::uint8_t p[motion_v2_size(kMaxChannels)];
  put_u32(p, m.device_time_us);
  put_u16(p + 4, m.buttons);
  p[6] = m.n_channels;
  for (int c = 0; c < m.n_channels; ++c) {
    const ChannelMotion& k = m.channel[static_cast<std::size_t>(c)];
    put_f64(p + 7 + 16 * c, k.insertion);
    put_f64(p + 15 + 16 * c, k.rotation);
  }
  return encode_frame(MsgType::kMotion, seq, {p, motion_v2_size(m.n_channels)}, out, kVersion2);
}

std::size_t encode_force_v2(const ForceV2& m, std::uint16_t seq, std::uint8_t* out) noexcept {
  if (!channels_ok(m.n_channels)) return 0;
  std::uint8_t p[force_v2_size(kMaxChannels)];
  put_u16(p, m.answered_sequence);
  p[2] = m.n_channels;
  for (int c = 0; c < m.n_channels; ++c) {
    const ChannelForce& k = m.channel[static_cast<std::size_t>(c)];
    put_f64(p + 3 + 17 * c, k.force);
    put_f64(p + 11 + 17 * c, k.torque);
    p[19 + 17 * c] = k.flags;
  }
  return encode_frame(MsgType::kForce, seq, {p, force_v2_size(m.n_channels)}, out, kVersion2);
}

namespace {

// static one-line reasons (no allocation on the haptic thread)
bool fail(const char** why, const char* reason) noexcept {
  if (why) *why = reason;
  return false;
}

// the checks of one channel's declared limits; nullptr when they are valid
const char* channel_caps_problem(const ChannelCaps& k, int c) noexcept {
  static constexpr const char* kForce[] = {
      "hello v2: channel 0: max_force is not a finite number in (0, 100] N",
      "hello v2: channel 1: max_force is not a finite number in (0, 100] N",
      "hello v2: channel 2: max_force is not a finite number in (0, 100] N"};
  static constexpr const char* kTorque[] = {
      "hello v2: channel 0: max_torque is not a finite number in (0, 10] N m",
      "hello v2: channel 1: max_torque is not a finite number in (0, 10] N m",
      "hello v2: channel 2: max_torque is not a finite number in (0, 10] N m"};
  static constexpr const char* kResolution[] = {
      "hello v2: channel 0: a resolution is not a finite number in [0, 1]",
      "hello v2: channel 1: a resolution is not a finite number in [0, 1]",
      "hello v2: channel 2: a resolution is not a finite number in [0, 1]"};
  static constexpr const char* kInsertion[] = {
      "hello v2: channel 0: insertion range is not min <= max within [-10, 10] m",
      "hello v2: channel 1: insertion range is not min <= max within [-10, 10] m",
      "hello v2: channel 2: insertion range is not min <= max within [-10, 10] m"};
  static constexpr const char* kRotation[] = {
      "hello v2: channel 0: rotation range is not min <= max within [-1e7, 1e7] rad",
      "hello v2: channel 1: rotation range is not min <= max within [-1e7, 1e7] rad",
      "hello v2: channel 2: rotation range is not min <= max within [-1e7, 1e7] rad"};
  // (written so that NaN fails every comparison)
  const auto in = [](double v, double lo, double hi, bool lo_open) {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  };
  if (!in(k.max_force, 0.0, kMaxDeclaredForce, true)) return kForce[c];
  if (!in(k.max_torque, 0.0, kMaxDeclaredTorque, true)) return kTorque[c];
  if (!in(k.insertion_resolution, 0.0, kMaxDeclaredResolution, false) ||
      !in(k.rotation_resolution, 0.0, kMaxDeclaredResolution, false))
    return kResolution[c];
  if (!in(k.insertion_min, -kMaxDeclaredInsertion, kMaxDeclaredInsertion, false) ||
      !in(k.insertion_max, -kMaxDeclaredInsertion, kMaxDeclaredInsertion, false) ||
      !(k.insertion_min <= k.insertion_max))
    return kInsertion[c];
  if (!in(k.rotation_min, -kMaxDeclaredRotation, kMaxDeclaredRotation, false) ||
      !in(k.rotation_max, -kMaxDeclaredRotation, kMaxDeclaredRotation, false) ||
      !(k.rotation_min <= k.rotation_max))
    return kRotation[c];
  return nullptr;
}

}  // namespace

bool parse_hello_v2(std::span<const std::uint8_t> p, HelloV2& m, const char** why) noexcept {
  if (p.size() < kDeviceNameSize + 1) return fail(why, "hello v2: payload too short");
  const int n = p[kDeviceNameSize];
  if (!channels_ok(n)) return fail(why, "hello v2: channel count is not 1, 2 or 3");
  if (p.size() != hello_v2_size(n))
    return fail(why, "hello v2: payload size does not match its channel count");
  HelloV2 h;
  std::memcpy(h.name.data(), p.data(), kDeviceNameSize);
  h.name.back() = '\0';
  h.n_channels = static_cast<std::uint8_t>(n);
  const std::uint8_t* q = p.data() + kDeviceNameSize + 1;
  for (int c = 0; c < n; ++c) {
    ChannelCaps& k = h.channel[static_cast<std::size_t>(c)];
    double* fields[] = {&k.max_force,           &k.max_torque,    &k.insertion_resolution,
                        &k.rotation_resolution, &k.insertion_min, &k.insertion_max,
                        &k.rotation_min,        &k.rotation_max};
    for (double* f : fields) {
      *f = get_f64(q);
      q += 8;
    }
    if (const char* problem = channel_caps_problem(k, c)) return fail(why, problem);
  }
  m = h;  // (only a valid hello replaces m)
  return true;
}

bool parse_hello_ack_v2(std::span<const std::uint8_t> p, HelloAckV2& m, const char** why) noexcept {
  if (p.size() != kHelloAckV2Size) return fail(why, "hello-ack v2: payload is not 7 bytes");
  if (!channels_ok(p[6])) return fail(why, "hello-ack v2: channel count is not 1, 2 or 3");
  m.rate_hz = get_u32(p.data());
  m.watchdog_ms = get_u16(p.data() + 4);
  m.n_channels = p[6];
  return true;
}

bool parse_motion_v2(std::span<const std::uint8_t> p, MotionV2& m, const char** why) noexcept {
  if (p.size() < motion_v2_size(0)) return fail(why, "motion v2: payload too short");
  const int n = p[6];
  if (!channels_ok(n)) return fail(why, "motion v2: channel count is not 1, 2 or 3");
  if (p.size() != motion_v2_size(n))
    return fail(why, "motion v2: payload size does not match its channel count");
  m.device_time_us = get_u32(p.data());
  m.buttons = get_u16(p.data() + 4);
  m.n_channels = static_cast<std::uint8_t>(n);
  bool finite = true;
  for (int c = 0; c < kMaxChannels; ++c) {
    ChannelMotion& k = m.channel[static_cast<std::size_t>(c)];
    if (c >= n) {
      k = ChannelMotion{};
      continue;
    }
    k.insertion = get_f64(p.data() + 7 + 16 * c);
    k.rotation = get_f64(p.data() + 15 + 16 * c);
    finite = finite && std::isfinite(k.insertion) && std::isfinite(k.rotation);
  }
  return finite || fail(why, "motion v2: a channel's insertion or rotation is not finite");
}

bool parse_force_v2(std::span<const std::uint8_t> p, ForceV2& m, const char** why) noexcept {
  if (p.size() < force_v2_size(0)) return fail(why, "force v2: payload too short");
  const int n = p[2];
  if (!channels_ok(n)) return fail(why, "force v2: channel count is not 1, 2 or 3");
  if (p.size() != force_v2_size(n))
    return fail(why, "force v2: payload size does not match its channel count");
  m.answered_sequence = get_u16(p.data());
  m.n_channels = static_cast<std::uint8_t>(n);
  bool finite = true;
  for (int c = 0; c < kMaxChannels; ++c) {
    ChannelForce& k = m.channel[static_cast<std::size_t>(c)];
    if (c >= n) {
      k = ChannelForce{};
      continue;
    }
    k.force = get_f64(p.data() + 3 + 17 * c);
    k.torque = get_f64(p.data() + 11 + 17 * c);
    k.flags = p[19 + 17 * c];
    finite = finite && std::isfinite(k.force) && std::isfinite(k.torque);
  }
  return finite || fail(why, "force v2: a channel's force or torque is not finite");
}

HelloV2 to_v2(const Hello& h) noexcept {
  HelloV2 v;
  v.name = h.name;
  v.n_channels = 1;
  ChannelCaps& k = v.channel[0];
  k.max_force = h.max_force;
  k.max_torque = h.max_torque;
  k.insertion_resolution = h.insertion_resolution;
  k.rotation_resolution = h.rotation_resolution;
  k.insertion_min = h.insertion_min;
  k.insertion_max = h.insertion_max;
  k.rotation_min = h.rotation_min;
  k.rotation_max = h.rotation_max;
  return v;
}

bool parse_hello(std::span<const std::uint8_t> p, Hello& m) noexcept {
  if (p.size() != kHelloSize) return false;
  std::memcpy(m.name.data(), p.data(), kDeviceNameSize);
  m.name.back() = '\0';
  m.dof = p[kDeviceNameSize];
  double v[8];
  for (int i = 0; i < 8; ++i) {
    v[i] = get_f64(p.data() + kDeviceNameSize + 1 + 8 * i);
    if (!std::isfinite(v[i])) return false;
  }
  m.max_force = v[0];
  m.max_torque = v[1];
  m.insertion_resolution = v[2];
  m.rotation_resolution = v[3];
  m.insertion_min = v[4];
  m.insertion_max = v[5];
  m.rotation_min = v[6];
  m.rotation_max = v[7];
  return m.max_force >= 0 && m.max_torque >= 0 && m.insertion_min <= m.insertion_max &&
         m.rotation_min <= m.rotation_max;
}

bool parse_hello_ack(std::span<const std::uint8_t> p, HelloAck& m) noexcept {
  if (p.size() != kHelloAckSize) return false;
  m.rate_hz = get_u32(p.data());
  m.watchdog_ms = get_u16(p.data() + 4);
  return true;
}

bool parse_motion(std::span<const std::uint8_t> p, Motion& m) noexcept {
  if (p.size() != kMotionSize) return false;
  m.device_time_us = get_u32(p.data());
  m.insertion = get_f64(p.data() + 4);
  m.rotation = get_f64(p.data() + 12);
  m.buttons = get_u16(p.data() + 20);
  return std::isfinite(m.insertion) && std::isfinite(m.rotation);
}

bool parse_force(std::span<const std::uint8_t> p, Force& m) noexcept {
  if (p.size() != kForceSize) return false;
  m.answered_sequence = get_u16(p.data());
  m.force = get_f64(p.data() + 2);
  m.torque = get_f64(p.data() + 10);
  m.flags = p[18];
  return std::isfinite(m.force) && std::isfinite(m.torque);
}

bool parse_fault(std::span<const std::uint8_t> p, Fault& m) noexcept {
  if (p.size() != kFaultSize) return false;
  m.code = get_u16(p.data());
  m.detail = get_u16(p.data() + 2);
  return true;
}

bool FrameDecoder::next(std::size_t& pos, Frame& f) noexcept {
  while (pos < len_) {
    // hunt for the two sync bytes
    if (buf_[pos] != kSync0) {
      ++pos;
      ++stats_.bytes_skipped;
      continue;
    }
    if (pos + 1 >= len_) return false;  // a lone 0xA5 at the end: wait for more
    if (buf_[pos + 1] != kSync1) {
      ++pos;
      ++stats_.bytes_skipped;
      continue;
    }
    if (len_ - pos < kHeaderSize) return false;
    const std::uint8_t* h = buf_.data() + pos;
    const std::size_t length = get_u16(h + 4);
    // an impossible length cannot be a frame: resync one byte further (version 1 keeps its
    // own bound, so a version 1 stream is decoded exactly as before version 2)
    if (length > (h[2] == kVersion ? kMaxPayloadV1 : kMaxPayload)) {
      ++stats_.bad_length;
      ++pos;
      continue;
    }
    const std::size_t total = kHeaderSize + length + kCrcSize;
    if (len_ - pos < total) return false;
    const std::uint16_t crc = get_u16(h + kHeaderSize + length);
    if (crc16(h + 2, kHeaderSize - 2 + length) != crc) {
      // a damaged frame, or garbage that happened to contain the sync bytes
      ++stats_.bad_crc;
      ++pos;
      continue;
    }
    // a well-formed frame from here on: consume it whatever its verdict
    pos += total;
    if (h[2] != kVersion && h[2] != kVersion2) {
      ++stats_.bad_version;
      continue;
    }
    if (!known_type(h[3])) {
      ++stats_.unknown_type;
      continue;
    }
    if (!payload_size_ok(h[2], h[3], length)) {
      ++stats_.bad_length;
      continue;
    }
    ++stats_.frames_ok;
    f.version = h[2];
    f.type = static_cast<MsgType>(h[3]);
    f.sequence = get_u16(h + 6);
    f.payload = std::span<const std::uint8_t>(h + kHeaderSize, length);
    return true;
  }
  return false;
}

void FrameDecoder::compact(std::size_t pos) noexcept {
  if (pos == 0) return;
  if (pos >= len_) {
    len_ = 0;
    return;
  }
  std::memmove(buf_.data(), buf_.data() + pos, len_ - pos);
  len_ -= pos;
}

}  // namespace af::proto
