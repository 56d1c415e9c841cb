// Host side of the device protocol: handshake, range checks, sequence tracking, watchdog
// (docs/protocol.md §3-4).
#include "angioforce/device/link.hpp"

namespace af {

DeviceLink::DeviceLink(std::unique_ptr<Transport> transport, LinkConfig config)
    : transport_(std::move(transport)), config_(config) {}

void DeviceLink::send(const std::uint8_t* frame, std::size_t n, double now) noexcept {
  if (n == 0 || !transport_->write(frame, n)) {
    ++stats_.tx_failed;
    return;
  }
  last_tx_ = now;
}

void DeviceLink::send_force(const proto::ForceV2& force) noexcept {
  std::uint8_t out[proto::kMaxFrame];
  std::size_t n = 0;
  if (version_ == proto::kVersion2) {
    proto::ForceV2 f = force;
    f.n_channels = caps_.n_channels;  // exactly the negotiated channels
    n = proto::encode_force_v2(f, tx_sequence_++, out);
  } else {
    // a version 1 device: channel 0 in a version 1 frame, as before version 2
    const proto::ChannelForce& c = force.channel[0];
    n = proto::encode_force(proto::Force{force.answered_sequence, c.force, c.torque, c.flags},
                            tx_sequence_++, out);
  }
  send(out, n, now_);
  ++stats_.forces_sent;
}

void DeviceLink::send_force(const proto::Force& force) noexcept {
  proto::ForceV2 f;
  f.answered_sequence = force.answered_sequence;
  f.n_channels = caps_.n_channels;
  for (auto& c : f.channel) c.flags = force.flags;
  f.channel[0] = {force.force, force.torque, force.flags};
  send_force(f);
}

bool DeviceLink::reject(const char* why) noexcept {
  ++stats_.bad_payload;
  stats_.last_reject = why;
  return false;
}

int DeviceLink::track_sequence(std::uint16_t sequence) noexcept {
  if (!have_sequence_) {
    have_sequence_ = true;
    expected_sequence_ = static_cast<std::uint16_t>(sequence + 1);
    return 0;
  }
  // distance from the expected number modulo 2^16: a forward jump of d < 2^15 means d frames
  // were lost; d = 2^16 - 1 is the previous number again; anything else is older
  const auto d = static_cast<std::uint16_t>(sequence - expected_sequence_);
  if (d == 0xFFFFu) {
    ++stats_.sequence_repeats;
    return 1;
  }
  if (d >= 0x8000u) {
    ++stats_.sequence_stale;
    return 2;
  }
  stats_.sequence_gaps += d;
  expected_sequence_ = static_cast<std::uint16_t>(sequence + 1);
  return 0;
}

bool DeviceLink::handle_hello(double now, const proto::Frame& f) noexcept {
  std::uint8_t out[proto::kMaxFrame];
  proto::HelloV2 h;
  if (f.version == proto::kVersion) {
    proto::Hello h1;
    if (!proto::parse_hello(f.payload, h1))
      return reject(
          "hello v1: a value is not finite, a maximum is negative or a range has min > max");
    h = proto::to_v2(h1);
  } else {
    const char* why = nullptr;
    if (!proto::parse_hello_v2(f.payload, h, &why)) return reject(why);
  }
  // a hello may start a new numbering
  have_sequence_ = false;
  track_sequence(f.sequence);
  ++stats_.hellos;
  // another version or channel count while connected is another device: that connection
  // ends here (the force ramps to zero) and this hello is acknowledged below
  if (state_ == LinkState::kConnected &&
      (f.version != version_ || h.n_channels != caps_.n_channels)) {
    state_ = LinkState::kLinkLost;
    acked_ = false;
    ++stats_.renegotiations;
    last_ack_ = -1.0e9;
  }
  caps_ = h;
  version_ = f.version;
  has_caps_ = true;
  stats_.version = version_;
  stats_.channels = caps_.n_channels;
  // a hello never re-arms the watchdog and, while connected, is no new connection: only
  // motion samples keep a link alive. Before the first sample it is acknowledged (again
  // at most every hello_ack_interval, for a device that missed the first ack).
  if (state_ != LinkState::kConnected) {
    if (!acked_ || now - last_ack_ >= config_.hello_ack_interval) {
      const auto watchdog_ms = static_cast<std::uint16_t>(config_.watchdog * 1000.0 + 0.5);
      std::size_t n = 0;
      if (version_ == proto::kVersion2)
        n = proto::encode_hello_ack_v2(
            proto::HelloAckV2{config_.rate_hz, watchdog_ms, caps_.n_channels}, tx_sequence_++, out);
      else
        n = proto::encode_hello_ack(proto::HelloAck{config_.rate_hz, watchdog_ms}, tx_sequence_++,
                                    out);
      send(out, n, now);
      ++stats_.hello_acks;
      last_ack_ = now;
    }
    acked_ = true;
    state_ = LinkState::kHandshake;
  }
  return false;
}

bool DeviceLink::handle_motion(double now, const proto::Frame& f, proto::MotionV2& m) noexcept {
  std::uint8_t out[proto::kMaxFrame];
  const int order = track_sequence(f.sequence);
  if (state_ != LinkState::kConnected && !acked_) {
    // samples from a device we have not (or no longer) shaken hands with: ask for a hello
    ++stats_.not_connected;
    if (now - last_need_hello_ >= config_.need_hello_interval) {
      proto::Fault fault{static_cast<std::uint16_t>(proto::FaultCode::kNeedHello), 0};
      send(out, proto::encode_fault(fault, tx_sequence_++, out, tx_version()), now);
      last_need_hello_ = now;
    }
    return false;
  }
  // a repeated or older sample is not new motion: dropped, and it does not feed the watchdog
  if (order != 0) {
    ++stats_.motion_repeated;
    return false;
  }
  if (f.version != version_) {
    ++stats_.version_mismatch;
    return reject(f.version == proto::kVersion ? "motion v1 from a device that said hello in v2"
                                               : "motion v2 from a device that said hello in v1");
  }
  if (f.version == proto::kVersion) {
    proto::Motion m1;
    if (!proto::parse_motion(f.payload, m1))
      return reject("motion v1: insertion or rotation is not finite");
    m = proto::MotionV2{};
    m.device_time_us = m1.device_time_us;
    m.buttons = m1.buttons;
    m.n_channels = 1;
    m.channel[0] = {m1.insertion, m1.rotation};
  } else {
    const char* why = nullptr;
    if (!proto::parse_motion_v2(f.payload, m, &why)) return reject(why);
    if (m.n_channels != caps_.n_channels) {
      ++stats_.bad_channels;
      return reject("motion v2: channel count differs from the hello's");
    }
  }
  for (int c = 0; c < m.n_channels; ++c) {
    const proto::ChannelMotion& k = m.channel[static_cast<std::size_t>(c)];
    const proto::ChannelCaps& r = caps_.channel[static_cast<std::size_t>(c)];
    if (k.insertion < r.insertion_min || k.insertion > r.insertion_max ||
        k.rotation < r.rotation_min || k.rotation > r.rotation_max) {
      ++stats_.out_of_range;
      return false;
    }
  }
  if (state_ != LinkState::kConnected) {
    // the first sample after a hello-ack: a new connection
    state_ = LinkState::kConnected;
    acked_ = false;
    ++stats_.handshakes;
  }
  last_motion_ = now;
  ++stats_.motion_accepted;
  return true;
}

bool DeviceLink::handle(double now, const proto::Frame& f, proto::MotionV2& m) noexcept {
  now_ = now;
  switch (f.type) {
    case proto::MsgType::kHello:
      return handle_hello(now, f);
    case proto::MsgType::kMotion:
      return handle_motion(now, f, m);
    case proto::MsgType::kFault: {
      // a device fault: treat like a lost link (force to zero) until the device says hello
      proto::Fault fault;
      if (!proto::parse_fault(f.payload, fault)) {
        ++stats_.bad_payload;
        return false;
      }
      track_sequence(f.sequence);
      ++stats_.faults_received;
      stats_.last_fault_code = fault.code;
      if (state_ == LinkState::kConnected || acked_) state_ = LinkState::kLinkLost;
      acked_ = false;
      return false;
    }
    case proto::MsgType::kHeartbeat:
      track_sequence(f.sequence);
      return false;  // carries no data, and is no motion: it does not feed the watchdog
    case proto::MsgType::kHelloAck:
    case proto::MsgType::kForce:
      return false;  // host-to-device messages
  }
  return false;
}

void DeviceLink::housekeeping(double now) noexcept {
  now_ = now;
  // watchdog: a connected device whose motion went silent, whatever else it still sends
  if (state_ == LinkState::kConnected && now - last_motion_ > config_.watchdog) {
    state_ = LinkState::kLinkLost;
    acked_ = false;
    ++stats_.watchdog_trips;
  }
  // heartbeat, also so that a UDP device learns where the host is
  if (now - last_tx_ >= config_.heartbeat_interval) {
    std::uint8_t out[proto::kMaxFrame];
    send(out, proto::encode_heartbeat(tx_sequence_++, out, tx_version()), now);
  }
}

}  // namespace af
