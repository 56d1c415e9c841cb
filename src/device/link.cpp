// Host side of the device protocol: handshake, range checks, sequence gaps, watchdog.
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

bool DeviceLink::handle(double now, const proto::Frame& f, proto::Motion& m) noexcept {
  now_ = now;
  std::uint8_t out[proto::kMaxFrame];
  switch (f.type) {
    case proto::MsgType::kHello: {
      // a (re)starting device: accept its capabilities and acknowledge
      proto::Hello h;
      if (!proto::parse_hello(f.payload, h)) {
        ++stats_.bad_payload;
        return false;
      }
      caps_ = h;
      has_caps_ = true;
      proto::HelloAck ack;
      ack.rate_hz = config_.rate_hz;
      ack.watchdog_ms = static_cast<std::uint16_t>(config_.watchdog * 1000.0 + 0.5);
      send(out, proto::encode_hello_ack(ack, tx_sequence_++, out), now);
      // (hellos queued before the host started are all acknowledged but count once)
      if (state_ != LinkState::kConnected) ++stats_.handshakes;
      state_ = LinkState::kConnected;
      have_sequence_ = false;
      last_motion_ = now;
      return false;
    }
    case proto::MsgType::kMotion: {
      if (state_ != LinkState::kConnected) {
        // samples from a device we have not (or no longer) shaken hands with: ask for a hello
        ++stats_.not_connected;
        if (now - last_need_hello_ >= config_.need_hello_interval) {
          proto::Fault fault{static_cast<std::uint16_t>(proto::FaultCode::kNeedHello), 0};
          send(out, proto::encode_fault(fault, tx_sequence_++, out), now);
          last_need_hello_ = now;
        }
        return false;
      }
      // count frames lost in between (sequence numbers wrap at 2^16)
      if (have_sequence_ && f.sequence != expected_sequence_)
        stats_.sequence_gaps += static_cast<std::uint16_t>(f.sequence - expected_sequence_);
      have_sequence_ = true;
      expected_sequence_ = static_cast<std::uint16_t>(f.sequence + 1);
      if (!proto::parse_motion(f.payload, m)) {
        ++stats_.bad_payload;
        return false;
      }
      if (m.insertion < caps_.insertion_min || m.insertion > caps_.insertion_max ||
          m.rotation < caps_.rotation_min || m.rotation > caps_.rotation_max) {
        ++stats_.out_of_range;
        return false;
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
      ++stats_.faults_received;
      stats_.last_fault_code = fault.code;
      if (state_ == LinkState::kConnected) state_ = LinkState::kLinkLost;
      return false;
    }
    case proto::MsgType::kHeartbeat:
    case proto::MsgType::kHelloAck:
    case proto::MsgType::kForce:
      return false;  // heartbeats carry no data; the others are host-to-device messages
  }
  return false;
}

void DeviceLink::housekeeping(double now) noexcept {
  now_ = now;
  // watchdog: a connected device that went silent
  if (state_ == LinkState::kConnected && now - last_motion_ > config_.watchdog) {
    state_ = LinkState::kLinkLost;
    ++stats_.watchdog_trips;
  }
  // heartbeat, also so that a UDP device learns where the host is
  if (now - last_tx_ >= config_.heartbeat_interval) {
    std::uint8_t out[proto::kMaxFrame];
    send(out, proto::encode_heartbeat(tx_sequence_++, out), now);
  }
}

}  // namespace af
