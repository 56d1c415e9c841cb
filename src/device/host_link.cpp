// The host-driven device: an in-process transport that behaves like device firmware, fed by
// the host application's latest motion (include/angioforce/device/host_link.hpp).
#include "angioforce/device/host_link.hpp"

#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>

#include "angioforce/device/protocol.hpp"

namespace af {

namespace {

std::int64_t mono_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

class HostTransport final : public Transport {
 public:
  explicit HostTransport(HostLink* link) : raw_(link) {
    tfd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (tfd_ < 0)
      throw std::runtime_error(std::string("host device: timerfd_create failed: ") +
                               std::strerror(errno));
    arm(1000);
  }
  ~HostTransport() override {
    if (tfd_ >= 0) ::close(tfd_);
  }

  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    if (pending_pos_ == pending_len_) fill();
    const std::size_t n = std::min(cap, pending_len_ - pending_pos_);
    std::memcpy(buf, pending_.data() + pending_pos_, n);
    pending_pos_ += n;
    return static_cast<std::ptrdiff_t>(n);
  }

  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    decoder_.push(buf, n, [&](const proto::Frame& f) {
      switch (f.type) {
        case proto::MsgType::kHelloAck: {
          std::uint32_t rate = 0;
          bool ok = false;
          if (f.version == proto::kVersion) {
            proto::HelloAck ack;
            ok = !v2() && proto::parse_hello_ack(f.payload, ack);
            rate = ack.rate_hz;
          } else {
            proto::HelloAckV2 ack;
            ok = v2() && proto::parse_hello_ack_v2(f.payload, ack) &&
                 ack.n_channels == raw_->config().channels;
            rate = ack.rate_hz;
          }
          if (ok) {
            connected_ = true;
            if (rate != rate_hz_ && rate > 0) arm(rate);
          }
          break;
        }
        case proto::MsgType::kForce: {
          proto::ForceV2 fc;
          bool ok = false;
          if (f.version == proto::kVersion) {
            proto::Force f1;
            ok = proto::parse_force(f.payload, f1);
            fc.n_channels = 1;
            fc.channel[0] = {f1.force, f1.torque, f1.flags};
          } else {
            ok = proto::parse_force_v2(f.payload, fc);
          }
          if (ok) {
            force_.channel = fc.channel;
            force_.force = fc.channel[0].force;
            force_.torque = fc.channel[0].torque;
            force_.flags = fc.channel[0].flags;
            ++force_.commands;
            publish();
          }
          break;
        }
        case proto::MsgType::kFault: {
          // the host (session) asks for a fresh handshake
          proto::Fault fault;
          if (proto::parse_fault(f.payload, fault) &&
              fault.code == static_cast<std::uint16_t>(proto::FaultCode::kNeedHello)) {
            connected_ = false;
            last_hello_ns_ = kNever;
            publish();
          }
          break;
        }
        default:
          break;  // heartbeats; device-to-host types never arrive here
      }
    });
    return true;
  }

  int poll_fd() const noexcept override { return tfd_; }
  std::string description() const override { return "host"; }

 private:
  static constexpr std::int64_t kNever = -(1LL << 62);

  bool v2() const noexcept { return raw_->config().channels > 1; }

  void arm(std::uint32_t rate_hz) noexcept {
    rate_hz_ = rate_hz;
    const std::int64_t period = std::max<std::int64_t>(1, 1000000000LL / rate_hz);
    itimerspec its{};
    its.it_interval.tv_sec = static_cast<time_t>(period / 1000000000LL);
    its.it_interval.tv_nsec = static_cast<long>(period % 1000000000LL);
    its.it_value = its.it_interval;
    timerfd_settime(tfd_, 0, &its, nullptr);
  }

  void publish() noexcept {
    HostLink::Motion m;
    const bool fresh = raw_->latest_motion(m) && is_fresh(m, mono_ns());
    force_.connected = connected_ && fresh ? 1u : 0u;
    raw_->publish_force(force_);
  }

  bool is_fresh(const HostLink::Motion& m, std::int64_t now) const noexcept {
    return m.count > 0 &&
           static_cast<double>(now - m.written_ns) * 1e-9 <= raw_->config().stale_after;
  }

  // the next frame the device has to say, if any
  void fill() noexcept {
    pending_pos_ = pending_len_ = 0;
    const std::int64_t now = mono_ns();
    std::uint64_t expirations = 0;
    const bool tick = ::read(tfd_, &expirations, sizeof expirations) ==
                          static_cast<ssize_t>(sizeof expirations) &&
                      expirations > 0;
    const HostDeviceConfig& c = raw_->config();
    if (!connected_) {
      if (static_cast<double>(now - last_hello_ns_) * 1e-9 >= c.hello_interval) {
        proto::Hello h;
        std::strncpy(h.name.data(), "host", h.name.size() - 1);
        h.dof = 2;
        h.max_force = c.max_force;
        h.max_torque = c.max_torque;
        h.insertion_resolution = 0.0;
        h.rotation_resolution = 0.0;
        h.insertion_min = c.insertion_min;
        h.insertion_max = c.insertion_max;
        h.rotation_min = c.rotation_min;
        h.rotation_max = c.rotation_max;
        if (v2()) {
          // every channel declares the same limits and ranges
          proto::HelloV2 h2 = proto::to_v2(h);
          h2.n_channels = static_cast<std::uint8_t>(c.channels);
          for (auto& k : h2.channel) k = h2.channel[0];
          pending_len_ = proto::encode_hello_v2(h2, seq_++, pending_.data());
        } else {
          pending_len_ = proto::encode_hello(h, seq_++, pending_.data());
        }
        last_hello_ns_ = now;
      }
      return;
    }
    if (!tick) return;
    // one motion sample per period, while the host's motion is fresh (a stalled host stops
    // the samples, so the session's watchdog ramps the force to zero)
    HostLink::Motion m;
    if (!raw_->latest_motion(m) || !is_fresh(m, now)) return;
    const auto time_us = static_cast<std::uint32_t>((now / 1000) & 0xFFFFFFFFLL);
    if (v2()) {
      proto::MotionV2 pm;
      pm.device_time_us = time_us;
      pm.n_channels = static_cast<std::uint8_t>(c.channels);
      pm.channel = m.channel;
      pending_len_ = proto::encode_motion_v2(pm, seq_++, pending_.data());
      return;
    }
    proto::Motion pm;
    pm.device_time_us = time_us;
    pm.insertion = m.insertion;
    pm.rotation = m.rotation;
    pending_len_ = proto::encode_motion(pm, seq_++, pending_.data());
  }

  HostLink* raw_;  // outlives the transport
  int tfd_ = -1;
  std::uint32_t rate_hz_ = 0;
  proto::FrameDecoder decoder_;
  bool connected_ = false;
  std::uint16_t seq_ = 0;
  std::int64_t last_hello_ns_ = kNever;
  HostForce force_;
  std::array<std::uint8_t, proto::kMaxFrame> pending_{};
  std::size_t pending_len_ = 0, pending_pos_ = 0;
};

}  // namespace

HostLink::HostLink(HostDeviceConfig config) : config_(config) {
  if (config_.channels < 1 || config_.channels > proto::kMaxChannels)
    throw std::invalid_argument("host device: channels = " + std::to_string(config_.channels) +
                                " must be 1, 2 or 3");
}
HostLink::~HostLink() = default;

void HostLink::write_motion(double insertion, double rotation) noexcept {
  write_motion(0, insertion, rotation);
}

void HostLink::write_motion(int channel, double insertion, double rotation) noexcept {
  if (channel < 0 || channel >= config_.channels) return;
  last_.channel[static_cast<std::size_t>(channel)] = {insertion, rotation};
  last_.insertion = last_.channel[0].insertion;
  last_.rotation = last_.channel[0].rotation;
  last_.written_ns = mono_ns();
  last_.count = ++writes_;
  motion_.store(last_);
}

HostForce HostLink::read_force() const noexcept {
  HostForce f;
  force_.load(f);
  return f;
}

std::unique_ptr<Transport> HostLink::open_transport() {
  return std::make_unique<HostTransport>(this);
}

}  // namespace af
