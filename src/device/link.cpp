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

void DeviceLink::send_force(const proto::Force& force) noexcept {
  std::uint8_t out[proto::kMaxFrame];
  const std::size_t n = proto::encode_force(force, tx_sequence_++, out);
  send(out, n, now_);
  ++stats_.forces_sent;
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

bool DeviceLink::handle(double now, const proto::Frame& f, proto::Motion& m) noexcept {
  now_ = now;
  std::uint8_t out[proto::kMaxFrame];
  switch (f.type) {
    case proto::MsgType::kHello: {
      proto::Hello h;
      if (!proto::parse_hello(f.payload, h)) {
        ++stats_.bad_payload;
        return false;
      }
      // a hello may start a new numbering
      have_sequence_ = false;
      track_sequence(f.sequence);
      ++stats_.hellos;
      caps_ = h;
      has_caps_ = true;
      // a hello never re-arms the watchdog and, while connected, is no new connection: only
      // motion samples keep a link alive. Before the first sample it is acknowledged (again
      // at most every hello_ack_interval, for a device that missed the first ack).
      if (state_ != LinkState::kConnected) {
        if (!acked_ || now - last_ack_ >= config_.hello_ack_interval) {
          proto::HelloAck ack;
          ack.rate_hz = config_.rate_hz;
          ack.watchdog_ms = static_cast<std::uint16_t>(config_.watchdog * 1000.0 + 0.5);
          send(out, proto::encode_hello_ack(ack, tx_sequence_++, out), now);
          ++stats_.hello_acks;
          last_ack_ = now;
        }
        acked_ = true;
        state_ = LinkState::kHandshake;
      }
      return false;
    }
    case proto::MsgType::kMotion: {
      const int order = track_sequence(f.sequence);
      if (state_ != LinkState::kConnected && !acked_) {
        // samples from a device we have not (or no longer) shaken hands with: ask for a hello
        ++stats_.not_connected;
        if (now - last_need_hello_ >= config_.need_hello_interval) {
          proto::Fault fault{static_cast<std::uint16_t>(proto::FaultCode::kNeedHello), 0};
          send(out, proto::encode_fault(fault, tx_sequence_++, out), now);
          last_need_hello_ = now;
        }
        return false;
      }
      // a repeated or older sample is not new motion: dropped, and it does not feed the watchdog
      if (order != 0) {
        ++stats_.motion_repeated;
        return false;
      }
      if (!proto::parse_motion(f.payload, m)) {
        ++stats_.bad_payload;
        return false;
      }
      if (m.insertion < caps_.insertion_min || m.insertion > caps_.insertion_max ||
          m.rotation < caps_.rotation_min || m.rotation > caps_.rotation_max) {
        ++stats_.out_of_range;
        return false;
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
    send(out, proto::encode_heartbeat(tx_sequence_++, out), now);
  }
}

}  // namespace af
