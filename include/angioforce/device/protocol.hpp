#pragma once
/// The angioforce device protocol (docs/protocol.md): framed binary messages between the host
/// (the haptic loop) and a master device, identical over serial and UDP.
///
/// Frame: sync 0xA5 0x5A | version u8 | type u8 | length u16 | sequence u16 | payload | crc u16.
/// Little-endian; crc = CRC-16/CCITT-FALSE over version..payload. Real numbers are IEEE-754
/// binary64. Everything here is allocation-free and noexcept so the haptic thread may use it.
///
/// Two versions share the frame: version 1 (one instrument channel; Hello, Motion, Force,
/// HelloAck) and version 2 (1 to kMaxChannels channels, each with its own motion, force, torque
/// and declared limits; HelloV2, MotionV2, ForceV2, HelloAckV2). The version a device speaks is
/// the version byte of its hello (docs/protocol.md §3 "Negotiation").

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace af::proto {

constexpr std::uint8_t kSync0 = 0xA5;
constexpr std::uint8_t kSync1 = 0x5A;
constexpr std::uint8_t kVersion = 1;    ///< version 1: one channel
constexpr std::uint8_t kVersion2 = 2;   ///< version 2: 1..kMaxChannels channels
constexpr std::size_t kHeaderSize = 8;  ///< sync(2) version type length(2) sequence(2)
constexpr std::size_t kCrcSize = 2;
/// version 1 frames declaring a longer payload are rejected as impossible (as before v2)
constexpr std::size_t kMaxPayloadV1 = 128;
/// longest payload of any version (a 3-channel hello is 225 bytes); longer ones are impossible
constexpr std::size_t kMaxPayload = 256;
constexpr std::size_t kMaxFrame = kHeaderSize + kMaxPayload + kCrcSize;
constexpr std::size_t kDeviceNameSize = 32;
constexpr int kMaxChannels = 3;  ///< instrument channels of a version 2 device: 1..3

/// Bounds of what a version 2 device may declare for each channel (docs/protocol.md §2.2): a
/// hello outside them is rejected. The force and torque bounds equal the host's safety bounds.
constexpr double kMaxDeclaredForce = 100.0;     ///< [N] max_force in (0, this]
constexpr double kMaxDeclaredTorque = 10.0;     ///< [N m] max_torque in (0, this]
constexpr double kMaxDeclaredInsertion = 10.0;  ///< [m] |insertion range| <= this
constexpr double kMaxDeclaredRotation = 1.0e7;  ///< [rad] |rotation range| <= this
constexpr double kMaxDeclaredResolution = 1.0;  ///< [m] or [rad] resolution in [0, this]

enum class MsgType : std::uint8_t {
  kHello = 0x01,      ///< device -> host: capabilities; repeated until acknowledged
  kHelloAck = 0x02,   ///< host -> device: handshake accepted
  kMotion = 0x10,     ///< device -> host: one motion sample (nominally 1 kHz)
  kForce = 0x20,      ///< host -> device: force command (one per accepted motion sample)
  kHeartbeat = 0x30,  ///< either way: "alive", sent when nothing else was sent for 20 ms
  kFault = 0x40,      ///< either way: a fault code
};

/// Hello payload: what the device is and can do. Sizes and ranges in SI.
struct Hello {
  std::array<char, kDeviceNameSize> name{};  ///< NUL-padded UTF-8
  std::uint8_t dof = 2;                      ///< degrees of freedom (2: insertion + rotation)
  double max_force = 0.0;                    ///< [N] largest axial force the actuator may get
  double max_torque = 0.0;                   ///< [N m] largest torque the actuator may get
  double insertion_resolution = 0.0;         ///< [m] per encoder count
  double rotation_resolution = 0.0;          ///< [rad] per encoder count
  double insertion_min = 0.0, insertion_max = 0.0;  ///< [m] declared motion range
  double rotation_min = 0.0, rotation_max = 0.0;    ///< [rad]
};
constexpr std::size_t kHelloSize = kDeviceNameSize + 1 + 8 * 8;  // 97

/// What a version 2 device declares for one instrument channel (the version 1 hello's fields).
struct ChannelCaps {
  double max_force = 0.0;             ///< [N] largest axial force the channel's actuator may get
  double max_torque = 0.0;            ///< [N m] largest torque the channel's actuator may get
  double insertion_resolution = 0.0;  ///< [m] per encoder count
  double rotation_resolution = 0.0;   ///< [rad] per encoder count
  double insertion_min = 0.0, insertion_max = 0.0;  ///< [m] declared motion range
  double rotation_min = 0.0, rotation_max = 0.0;    ///< [rad]
};
constexpr std::size_t kChannelCapsSize = 8 * 8;  // 64

/// Version 2 hello: the device and its channels (channel 0 is the outermost instrument's
/// handle by convention, docs/protocol.md §2.2). Also what the host link keeps for a version 1
/// device (one channel, the v1 hello's values).
struct HelloV2 {
  std::array<char, kDeviceNameSize> name{};  ///< NUL-padded UTF-8
  std::uint8_t n_channels = 1;               ///< 1..kMaxChannels
  std::array<ChannelCaps, kMaxChannels> channel{};
};
/// Payload size of a version 2 hello with n channels: 33 + 64 n (97, 161, 225).
constexpr std::size_t hello_v2_size(int n) noexcept {
  return kDeviceNameSize + 1 + kChannelCapsSize * static_cast<std::size_t>(n);
}

/// HelloAck payload: the host's answer, echoing the rate it expects.
struct HelloAck {
  std::uint32_t rate_hz = 1000;  ///< [Hz] motion sample rate the host runs at
  std::uint16_t watchdog_ms = 50;
};
constexpr std::size_t kHelloAckSize = 6;

/// Version 2 hello-ack: the version 1 fields and the channel count the host drives (the
/// device's count: a host that cannot drive them all does not acknowledge).
struct HelloAckV2 {
  std::uint32_t rate_hz = 1000;  ///< [Hz]
  std::uint16_t watchdog_ms = 50;
  std::uint8_t n_channels = 1;
};
constexpr std::size_t kHelloAckV2Size = 7;

/// Motion sample from the device.
struct Motion {
  std::uint32_t device_time_us = 0;  ///< [us] device clock, wraps
  double insertion = 0.0;            ///< [m] instrument length past the access point
  double rotation = 0.0;             ///< [rad]
  std::uint16_t buttons = 0;         ///< bit mask
};
constexpr std::size_t kMotionSize = 4 + 8 + 8 + 2;  // 22

/// One channel's motion in a version 2 sample.
struct ChannelMotion {
  double insertion = 0.0;  ///< [m] this instrument's length past its entry point
  double rotation = 0.0;   ///< [rad] rotation of its proximal end
};
/// Version 2 motion sample: every channel at once (one sample, one watchdog for all). Also what
/// the host link hands out for a version 1 sample (one channel).
struct MotionV2 {
  std::uint32_t device_time_us = 0;  ///< [us] device clock, wraps
  std::uint16_t buttons = 0;         ///< bit mask
  std::uint8_t n_channels = 1;       ///< 1..kMaxChannels
  std::array<ChannelMotion, kMaxChannels> channel{};
};
/// Payload size of a version 2 motion sample with n channels: 7 + 16 n (23, 39, 55).
constexpr std::size_t motion_v2_size(int n) noexcept {
  return 4 + 2 + 1 + 16 * static_cast<std::size_t>(n);
}

/// Force command bits (Force::flags).
enum ForceFlag : std::uint8_t {
  kForceLinkLost = 1u << 0,  ///< the host's watchdog tripped; the value is ramping to zero
  kForceClamped = 1u << 1,   ///< clamped to the device's declared maxima
  kForceSlewLimited = 1u << 2,
  kForceFault = 1u << 3,  ///< the engine produced a non-finite value; 0 was sent instead
};

/// Force command to the device.
struct Force {
  std::uint16_t answered_sequence = 0;  ///< sequence number of the motion sample answered
  double force = 0.0;                   ///< [N] axial force, > 0 resists insertion
  double torque = 0.0;                  ///< [N m] > 0 resists positive rotation
  std::uint8_t flags = 0;               ///< ForceFlag bits
};
constexpr std::size_t kForceSize = 2 + 8 + 8 + 1;  // 19

/// One channel's command in a version 2 force frame.
struct ChannelForce {
  double force = 0.0;      ///< [N] axial force, > 0 resists insertion
  double torque = 0.0;     ///< [N m] > 0 resists positive rotation
  std::uint8_t flags = 0;  ///< ForceFlag bits of this channel
};
/// Version 2 force command: every channel, each within its own declared limits.
struct ForceV2 {
  std::uint16_t answered_sequence = 0;  ///< sequence number of the motion sample answered
  std::uint8_t n_channels = 1;          ///< the negotiated channel count
  std::array<ChannelForce, kMaxChannels> channel{};
};
/// Payload size of a version 2 force frame with n channels: 3 + 17 n (20, 37, 54).
constexpr std::size_t force_v2_size(int n) noexcept {
  return 2 + 1 + 17 * static_cast<std::size_t>(n);
}

enum class FaultCode : std::uint16_t {
  kNone = 0,
  kNeedHello = 1,  ///< host -> device: not connected, start the handshake
  kOverTemperature = 2,
  kEmergencyStop = 3,
  kEncoderError = 4,
  kOther = 0xFFFF,
};
struct Fault {
  std::uint16_t code = 0;  ///< FaultCode
  std::uint16_t detail = 0;
};
constexpr std::size_t kFaultSize = 4;

/// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
/// check value: crc16("123456789") == 0x29B1.
std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc = 0xFFFF) noexcept;

/// Writes one frame of `version` into `out` (capacity >= kMaxFrame); returns its size, 0 when
/// the payload is longer than that version allows (kMaxPayloadV1, kMaxPayload).
std::size_t encode_frame(MsgType type, std::uint16_t sequence,
                         std::span<const std::uint8_t> payload, std::uint8_t* out,
                         std::uint8_t version = kVersion) noexcept;

std::size_t encode_hello(const Hello& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_hello_ack(const HelloAck& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_motion(const Motion& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_force(const Force& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_heartbeat(std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_fault(const Fault& m, std::uint16_t seq, std::uint8_t* out) noexcept;

/// Version 2 encoders; 0 when n_channels is not in 1..kMaxChannels.
std::size_t encode_hello_v2(const HelloV2& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_hello_ack_v2(const HelloAckV2& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_motion_v2(const MotionV2& m, std::uint16_t seq, std::uint8_t* out) noexcept;
std::size_t encode_force_v2(const ForceV2& m, std::uint16_t seq, std::uint8_t* out) noexcept;
/// Heartbeat and fault frames of `version` (same payloads in both versions).
std::size_t encode_heartbeat(std::uint16_t seq, std::uint8_t* out, std::uint8_t version) noexcept;
std::size_t encode_fault(const Fault& m, std::uint16_t seq, std::uint8_t* out,
                         std::uint8_t version) noexcept;

/// A frame that passed the checks; `payload` points into the decoder's buffer and is valid
/// only during the callback.
struct Frame {
  std::uint8_t version;  ///< kVersion or kVersion2
  MsgType type;
  std::uint16_t sequence;
  std::span<const std::uint8_t> payload;
};

/// Payload parsers; false when the payload size is wrong or a real number is not finite.
bool parse_hello(std::span<const std::uint8_t> p, Hello& m) noexcept;
bool parse_hello_ack(std::span<const std::uint8_t> p, HelloAck& m) noexcept;
bool parse_motion(std::span<const std::uint8_t> p, Motion& m) noexcept;
bool parse_force(std::span<const std::uint8_t> p, Force& m) noexcept;
bool parse_fault(std::span<const std::uint8_t> p, Fault& m) noexcept;

/// Version 2 parsers; false when the size does not match the channel count it declares, the
/// count is not in 1..kMaxChannels, or a value is not finite (or, for the hello, outside the
/// declared-limit bounds: max_force in (0, kMaxDeclaredForce], max_torque in
/// (0, kMaxDeclaredTorque], resolutions in [0, kMaxDeclaredResolution], min <= max and the
/// ranges within +-kMaxDeclaredInsertion / +-kMaxDeclaredRotation). `why`, when given, gets a
/// static one-line reason naming the field, e.g. "hello v2: channel 2: max_force is not in
/// (0, 100] N".
bool parse_hello_v2(std::span<const std::uint8_t> p, HelloV2& m,
                    const char** why = nullptr) noexcept;
bool parse_hello_ack_v2(std::span<const std::uint8_t> p, HelloAckV2& m,
                        const char** why = nullptr) noexcept;
bool parse_motion_v2(std::span<const std::uint8_t> p, MotionV2& m,
                     const char** why = nullptr) noexcept;
bool parse_force_v2(std::span<const std::uint8_t> p, ForceV2& m,
                    const char** why = nullptr) noexcept;

/// A version 1 hello as a one-channel HelloV2 (the link's view of any device).
HelloV2 to_v2(const Hello& h) noexcept;

/// Why bytes or frames were dropped.
struct DecoderStats {
  std::uint64_t frames_ok = 0;
  std::uint64_t bytes_skipped = 0;  ///< bytes discarded while hunting for the sync bytes
  /// declared length impossible (> kMaxPayloadV1 in version 1, > kMaxPayload otherwise), or
  /// wrong for the type and version
  std::uint64_t bad_length = 0;
  std::uint64_t bad_crc = 0;
  std::uint64_t bad_version = 0;
  std::uint64_t unknown_type = 0;
  /// frames dropped for any reason (bad_length + bad_crc + bad_version + unknown_type)
  std::uint64_t frames_dropped() const noexcept {
    return bad_length + bad_crc + bad_version + unknown_type;
  }
};

/// Payload size a version 1 message type must have; -1 for an unknown type.
int expected_payload_size(std::uint8_t type) noexcept;
/// Whether `length` is a payload size that `type` may have in `version` (for version 2 the
/// sizes of 1..kMaxChannels channels); false for an unknown version or type.
bool payload_size_ok(std::uint8_t version, std::uint8_t type, std::size_t length) noexcept;
/// Whether `type` is a known message type.
bool known_type(std::uint8_t type) noexcept;

/// Streaming decoder: feed it any chunks of bytes (garbage, partial frames, several frames);
/// it calls `on_frame(const Frame&)` for every valid frame in order and resynchronizes on the
/// sync bytes after any error. Fixed memory, no allocation; one thread at a time.
class FrameDecoder {
 public:
  template <class OnFrame>
  void push(const std::uint8_t* data, std::size_t n, OnFrame&& on_frame) noexcept {
    while (n > 0) {
      const std::size_t take = n < (kBufSize - len_) ? n : (kBufSize - len_);
      for (std::size_t i = 0; i < take; ++i) buf_[len_ + i] = data[i];
      len_ += take;
      data += take;
      n -= take;
      std::size_t pos = 0;
      Frame f{};
      while (next(pos, f)) on_frame(static_cast<const Frame&>(f));
      compact(pos);
    }
  }
  const DecoderStats& stats() const noexcept { return stats_; }
  /// Forgets buffered bytes (e.g. after reopening a port); keeps the statistics.
  void clear() noexcept { len_ = 0; }

 private:
  static constexpr std::size_t kBufSize = 4 * kMaxFrame;
  /// Scans from `pos`; on a valid frame fills `f`, advances `pos` past it and returns true;
  /// otherwise advances `pos` to the first byte that may start a frame and returns false.
  bool next(std::size_t& pos, Frame& f) noexcept;
  void compact(std::size_t pos) noexcept;
  std::array<std::uint8_t, kBufSize> buf_{};
  std::size_t len_ = 0;
  DecoderStats stats_;
};

}  // namespace af::proto
