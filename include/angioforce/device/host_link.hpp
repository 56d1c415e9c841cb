#pragma once
/// The host-driven device: the embedding application (a Unity MonoBehaviour, a Python loop)
/// is the master device. It writes its motion whenever it likes (e.g. once per frame) and reads
/// the latest force command; the session samples that motion at its own rate through an
/// in-process Transport that speaks the device protocol (docs/protocol.md) like firmware would:
/// hello with the declared limits, one motion frame per period, force commands back. So the
/// host's motion goes through the same DeviceLink range checks, watchdog, clamp and slew limit
/// as a serial or UDP device (docs/embedding.md, docs/runtime.md).
///
/// Host side and device side exchange data through seqlocks only: nothing here locks, and the
/// transport's calls (on the haptic thread) are noexcept and allocation-free.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "angioforce/device/protocol.hpp"
#include "angioforce/device/transport.hpp"
#include "angioforce/lockfree.hpp"

namespace af {

struct HostDeviceConfig {
  double max_force = 5.0;    ///< [N] largest axial force the host's actuator may get
  double max_torque = 0.05;  ///< [N m]
  double insertion_min = 0.0, insertion_max = 10.0;    ///< [m] declared motion range
  double rotation_min = -1.0e6, rotation_max = 1.0e6;  ///< [rad]
  /// [s] motion the host wrote longer ago than this is no longer sampled, so the session's
  /// watchdog trips (force ramps to zero) when the host stalls; fresh motion reconnects.
  double stale_after = 0.1;
  double hello_interval = 0.05;  ///< [s] between hellos while not connected
  /// Instrument channels: 1 speaks protocol version 1 (every frame as before version 2);
  /// 2..3 speak version 2, each channel declaring the limits and ranges above.
  int channels = 1;
};

/// What the host last received (force commands after safety).
struct HostForce {
  double force = 0.0;       ///< [N] channel 0
  double torque = 0.0;      ///< [N m] channel 0
  std::uint32_t flags = 0;  ///< proto::ForceFlag bits of channel 0
  /// every channel's command (channel 0 as above; channels beyond the configured count 0)
  std::array<proto::ChannelForce, proto::kMaxChannels> channel{};
  std::uint32_t connected = 0;  ///< 1 while the session accepts the host's motion
  std::uint64_t commands = 0;   ///< force commands received
};

/// Shared by the host application and the session's transport; outlives both ends.
class HostLink {
 public:
  explicit HostLink(HostDeviceConfig config = {});
  ~HostLink();
  HostLink(const HostLink&) = delete;
  HostLink& operator=(const HostLink&) = delete;

  /// The host's motion now (insertion [m], rotation [rad]) of channel 0; the other channels
  /// keep their last values. Lock-free; one writer at a time.
  void write_motion(double insertion, double rotation) noexcept;
  /// The motion of channel `channel` (0..channels-1; others are ignored), the rest kept.
  void write_motion(int channel, double insertion, double rotation) noexcept;
  /// The latest force command. Lock-free; any thread.
  HostForce read_force() const noexcept;
  const HostDeviceConfig& config() const noexcept { return config_; }

  /// The device end, to hand to the session (SessionOptions::open_transport); call once per
  /// session. This HostLink must outlive the transport. Throws std::runtime_error when the timer
  /// cannot be created.
  std::unique_ptr<Transport> open_transport();

  struct Motion {
    double insertion = 0.0;       ///< [m] channel 0
    double rotation = 0.0;        ///< [rad] channel 0
    std::int64_t written_ns = 0;  ///< CLOCK_MONOTONIC of the write
    std::uint64_t count = 0;      ///< writes so far
    std::array<proto::ChannelMotion, proto::kMaxChannels> channel{};  ///< every channel
  };
  /// Latest host motion (the transport's side); false before the first write.
  bool latest_motion(Motion& out) const noexcept { return motion_.load(out); }
  /// Called by the transport (the only writer of the force box).
  void publish_force(const HostForce& f) noexcept { force_.store(f); }

 private:
  HostDeviceConfig config_;
  SeqlockBox<Motion> motion_;
  SeqlockBox<HostForce> force_;
  std::uint64_t writes_ = 0;  // the one writer's count
  Motion last_;               // the one writer's latest motion, every channel
};

}  // namespace af
