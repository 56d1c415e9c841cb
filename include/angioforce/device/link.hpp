#pragma once
/// The host side of the device protocol: handshake, sequence tracking, range checks and the
/// watchdog (docs/protocol.md §3-4). Used by the haptic thread: every call after construction
/// is noexcept and allocation-free.
///
/// States: kHandshake (no hello yet, or a hello acknowledged and no motion yet), kConnected
/// (from the first accepted motion sample after a hello-ack), kLinkLost (watchdog or device
/// fault; a new hello is needed). Only accepted motion samples feed the watchdog: hellos,
/// heartbeats, faults and rejected or repeated samples never re-arm it.
///
/// Versions (docs/protocol.md §3): the link speaks the version of the device's hello. A
/// version 1 device is one channel and gets version 1 frames only, byte for byte as before
/// version 2; a version 2 device declares 1..3 channels and gets version 2 frames. Either way
/// the link hands out samples and takes commands as proto::MotionV2 / proto::ForceV2 with the
/// negotiated channel count. One watchdog covers all channels: a sample carries them all.

#include <cstdint>
#include <memory>

#include "angioforce/device/link_state.hpp"
#include "angioforce/device/protocol.hpp"
#include "angioforce/device/transport.hpp"

namespace af {

struct LinkConfig {
  double watchdog = 0.050;             ///< [s] no motion sample for this long -> link lost
  double heartbeat_interval = 0.020;   ///< [s] heartbeat when nothing else was sent this long
  double need_hello_interval = 0.020;  ///< [s] rate limit of "send hello" faults
  double hello_ack_interval = 0.020;   ///< [s] rate limit of hello-acks (first hello: at once)
  std::uint32_t rate_hz = 1000;        ///< [Hz] announced in the hello-ack
};

/// Counters of the link; written by the haptic thread only.
struct LinkStats {
  proto::DecoderStats decoder;
  std::uint64_t motion_accepted = 0;
  std::uint64_t out_of_range = 0;  ///< motion outside the declared range: rejected
  /// right size but not finite / inconsistent / wrong channel count / wrong version for the
  /// link: rejected (why in last_reject)
  std::uint64_t bad_payload = 0;
  /// of bad_payload: samples whose channel count is not the negotiated one
  std::uint64_t bad_channels = 0;
  /// of bad_payload: motion of the other version than the device's hello
  std::uint64_t version_mismatch = 0;
  /// hellos while connected that changed the version or the channel count: the connection
  /// ended (force ramped to zero) and the new hello was acknowledged
  std::uint64_t renegotiations = 0;
  std::uint64_t not_connected = 0;     ///< motion before a handshake: ignored
  std::uint64_t sequence_gaps = 0;     ///< frames the device sent that never arrived
  std::uint64_t sequence_repeats = 0;  ///< frames with the previous frame's sequence number
  /// frames numbered before the previous one (reordered, or a counter that jumped back)
  std::uint64_t sequence_stale = 0;
  std::uint64_t motion_repeated = 0;  ///< motion samples dropped as repeated or stale
  std::uint64_t hellos = 0;           ///< hellos received (valid ones)
  std::uint64_t hello_acks = 0;       ///< hello-acks sent
  std::uint64_t handshakes = 0;       ///< connections: a hello-ack followed by an accepted sample
  std::uint64_t watchdog_trips = 0;
  std::uint64_t faults_received = 0;
  std::uint64_t tx_failed = 0;  ///< frames the transport could not take
  std::uint64_t forces_sent = 0;
  std::uint16_t last_fault_code = 0;
  std::uint8_t version = 0;   ///< protocol version of the last accepted hello (0: none yet)
  std::uint8_t channels = 0;  ///< its channel count (0: none yet)
  /// one line naming the problem of the last rejected hello or sample (a static string), or
  /// nullptr
  const char* last_reject = nullptr;
  /// frames dropped as malformed or rejected (decoder drops + bad payload + out of range +
  /// repeated or stale motion samples)
  std::uint64_t frames_dropped() const noexcept {
    return decoder.frames_dropped() + bad_payload + out_of_range + motion_repeated;
  }
};

class DeviceLink {
 public:
  DeviceLink(std::unique_ptr<Transport> transport, LinkConfig config = {});

  /// Reads everything available and handles it; calls `on_motion(const proto::MotionV2&,
  /// std::uint16_t sequence)` for every accepted motion sample, in arrival order (a version 1
  /// sample as one channel; n_channels is always channels()). `now` [s] is the caller's
  /// monotonic clock. Then runs the watchdog and the heartbeat.
  template <class OnMotion>
  void poll(double now, OnMotion&& on_motion) noexcept {
    std::uint8_t buf[512];
    for (int chunk = 0; chunk < 64; ++chunk) {
      const std::ptrdiff_t n = transport_->read(buf, sizeof buf);
      if (n <= 0) break;
      decoder_.push(buf, static_cast<std::size_t>(n), [&](const proto::Frame& f) {
        proto::MotionV2 m;
        if (handle(now, f, m)) on_motion(static_cast<const proto::MotionV2&>(m), f.sequence);
      });
    }
    stats_.decoder = decoder_.stats();
    housekeeping(now);
  }

  /// Sends a force command (values must already be safe): to a version 2 device its first
  /// channels() channels, to a version 1 device channel 0 as a version 1 force frame.
  void send_force(const proto::ForceV2& force) noexcept;
  /// A version 1 command: channel 0 gets it, other channels zero force with its flags.
  void send_force(const proto::Force& force) noexcept;

  LinkState state() const noexcept { return state_; }
  /// Capabilities of the device, every channel (valid once a hello was accepted; a version 1
  /// device is one channel with its hello's values).
  const proto::HelloV2& caps() const noexcept { return caps_; }
  /// Protocol version of the device's last accepted hello (0 before the first).
  std::uint8_t version() const noexcept { return version_; }
  /// Negotiated channel count (1 before the first hello).
  int channels() const noexcept { return caps_.n_channels; }
  bool has_caps() const noexcept { return has_caps_; }
  /// +1 whenever a hello was accepted (the capabilities may have changed).
  std::uint64_t caps_generation() const noexcept { return stats_.hellos; }
  const LinkConfig& config() const noexcept { return config_; }
  const LinkStats& stats() const noexcept { return stats_; }
  /// [s] time of the last accepted motion sample (caller's clock).
  double last_motion_time() const noexcept { return last_motion_; }
  int poll_fd() const noexcept { return transport_->poll_fd(); }
  const Transport& transport() const noexcept { return *transport_; }

 private:
  bool handle(double now, const proto::Frame& f, proto::MotionV2& m) noexcept;
  bool handle_hello(double now, const proto::Frame& f) noexcept;
  bool handle_motion(double now, const proto::Frame& f, proto::MotionV2& m) noexcept;
  bool reject(const char* why) noexcept;
  /// the version the host's frames use: the device's (version 1 before any hello)
  std::uint8_t tx_version() const noexcept { return version_ == 0 ? proto::kVersion : version_; }
  /// Classifies the sequence number of a device frame: 0 the next one (or gaps counted),
  /// 1 a repeat of the previous frame's number, 2 older than that.
  int track_sequence(std::uint16_t sequence) noexcept;
  void housekeeping(double now) noexcept;
  void send(const std::uint8_t* frame, std::size_t n, double now) noexcept;

  std::unique_ptr<Transport> transport_;
  LinkConfig config_;
  proto::FrameDecoder decoder_;
  LinkStats stats_;
  LinkState state_ = LinkState::kHandshake;
  proto::HelloV2 caps_;
  std::uint8_t version_ = 0;
  bool has_caps_ = false;
  bool acked_ = false;  // a hello was acknowledged since the last connection ended
  bool have_sequence_ = false;
  std::uint16_t expected_sequence_ = 0;
  std::uint16_t tx_sequence_ = 0;
  double last_motion_ = 0.0;
  double last_tx_ = -1.0e9;
  double last_need_hello_ = -1.0e9;
  double last_ack_ = -1.0e9;
  double now_ = 0.0;
};

}  // namespace af
