#pragma once
/// A device emulator: plays a trajectory as a master device would (handshake, motion samples at
/// a fixed rate), logs the force commands it receives and injects faults on demand. Used by
/// `angioforce emulate-device`, the tests and the benchmark. Not real-time critical itself, but
/// it runs its own absolute-deadline loop so it behaves like firmware.

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/device/protocol.hpp"
#include "angioforce/device/transport.hpp"
#include "angioforce/motion.hpp"

namespace af {

struct EmulatorFault {
  enum class Kind : std::uint8_t {
    kStop,        ///< stop sending anything (the device went away)
    kResume,      ///< come back: fresh handshake, then motion again
    kGarbage,     ///< `count` x 64 random bytes
    kDrop,        ///< skip `count` motion frames (their sequence numbers are used up)
    kBadCrc,      ///< the next `count` motion frames with a wrong CRC
    kBadVersion,  ///< the next `count` motion frames with protocol version 3 (unknown)
    kTruncate,    ///< the next `count` motion frames cut in half
    kOutOfRange,  ///< the next `count` motion samples outside the declared insertion range
    /// stop sending motion but send a hello every `count` ms (a device whose motion died while
    /// its firmware keeps saying hello), until `resume`
    kHelloSpam,
    /// from now on every motion frame carries the previous frame's sequence number
    kRepeatSequence,
    /// the next `count` motion frames declare another channel count than the hello (version 2
    /// frames; a version 1 device sends them too, so they are of the wrong version)
    kWrongChannels,
  };
  Kind kind = Kind::kStop;
  double t = 0.0;  ///< [s] playback time at which it happens
  int count = 1;
};

/// Parses "stop@2.0,resume@2.5,garbage@3.0,drop@3.2:10,crc@3.4,version@3.5,truncate@3.6,
/// range@3.7,hellospam@4.0:40,repeatseq@5.0,channels@5.5" (kind@time[:count]). Throws
/// std::invalid_argument naming the bad item.
std::vector<EmulatorFault> parse_faults(const std::string& spec);

/// Capabilities the emulator declares by default (a generous 2-DOF device).
proto::Hello default_emulator_caps();
/// The same values as one version 2 channel.
proto::ChannelCaps default_emulator_channel_caps();

struct EmulatorOptions {
  Trajectory trajectory;  ///< played from the first handshake on
  double rate = 1000.0;   ///< [Hz] motion sample rate
  /// Playback tick j (0, 1, ...) sends the trajectory at t.front() + (j + 1) / rate, and there
  /// are round((t.back() - t.front()) rate) ticks: exactly the inputs af::simulate feeds to
  /// af::step at dt = 1 / rate, so a host that steps once per sample reproduces simulate.
  /// A non-NaN `time_offset` [s] replaces t.front() + 1 / rate.
  double time_offset = std::numeric_limits<double>::quiet_NaN();
  proto::Hello caps = default_emulator_caps();  ///< the version 1 hello (and the name in v2)
  /// Protocol version of the hello: 1 (one channel, `caps`; every frame as before version 2)
  /// or 2 (`channels` channels declared by `channel_caps`).
  int version = 1;
  int channels = 1;  ///< 1..proto::kMaxChannels, version 2 only
  std::array<proto::ChannelCaps, proto::kMaxChannels> channel_caps{default_emulator_channel_caps(),
                                                                   default_emulator_channel_caps(),
                                                                   default_emulator_channel_caps()};
  /// Trajectories of channels 1 and 2 (channel 0 plays `trajectory`, on the same clock); a
  /// channel without one holds still at insertion 0, rotation 0 (clamped into its range).
  std::vector<Trajectory> channel_trajectories;
  /// Version 2 only: after this many hellos went unanswered while version 1 frames came from
  /// the host (a version 1 host, which drops version 2 frames), say hello in version 1 and
  /// play channel 0 alone. 0: never fall back.
  int fallback_after = 3;
  std::vector<EmulatorFault> faults;
  double hello_interval = 0.1;    ///< [s] between hellos while not acknowledged
  double tail = 0.2;              ///< [s] to keep listening after the last sample
  double connect_timeout = 10.0;  ///< [s] give up when no host answers the first hello
};

/// One force command as the emulator received it.
struct ForceLogEntry {
  double t = 0.0;  ///< [s] emulator clock since run() started
  std::uint16_t answered_sequence = 0;
  std::int64_t sample_index = -1;  ///< playback tick of the answered sample, -1 if unknown
  double force = 0.0;              ///< [N]
  double torque = 0.0;             ///< [N m]
  std::uint8_t flags = 0;
  /// [s] from writing the answered motion sample to reading this command (NaN if unknown)
  double latency = 0.0;
  std::uint8_t version = 1;     ///< protocol version of the force frame
  std::uint8_t n_channels = 1;  ///< its channel count (force, torque, flags above: channel 0)
  std::array<proto::ChannelForce, proto::kMaxChannels> channel{};
};

struct EmulatorStats {
  std::uint64_t samples_sent = 0;     ///< well-formed motion frames written
  std::uint64_t samples_faulted = 0;  ///< motion frames dropped or damaged on purpose
  std::uint64_t hellos_sent = 0;
  std::uint64_t handshakes = 0;  ///< hello-acks received
  std::uint64_t need_hello = 0;  ///< "send hello" faults received
  std::uint64_t forces_received = 0;
  std::uint64_t heartbeats_received = 0;
  proto::DecoderStats decoder;
  bool connected_once = false;
  std::uint8_t version = 0;              ///< version of the last hello-ack received (0: none)
  bool fell_back = false;                ///< a version 2 device fell back to version 1
  std::uint64_t frames_v1_received = 0;  ///< valid frames from the host, by version
  std::uint64_t frames_v2_received = 0;
};

class DeviceEmulator {
 public:
  DeviceEmulator(std::unique_ptr<Transport> port, EmulatorOptions options);
  /// Plays the whole trajectory (plus `tail`), or until `*stop` becomes true. Returns false when
  /// no host answered within connect_timeout.
  bool run(const std::atomic<bool>* stop = nullptr);
  const std::vector<ForceLogEntry>& force_log() const noexcept { return log_; }
  /// Motion samples as sent, channel 0 (index = playback tick), for offline comparison.
  const std::vector<proto::Motion>& samples() const noexcept { return samples_; }
  /// The same samples, every channel.
  const std::vector<proto::MotionV2>& samples_all() const noexcept { return samples_all_; }
  const EmulatorStats& stats() const noexcept { return stats_; }
  const Transport& port() const noexcept { return *port_; }

 private:
  std::unique_ptr<Transport> port_;
  EmulatorOptions opt_;
  std::vector<ForceLogEntry> log_;
  std::vector<proto::Motion> samples_;
  std::vector<proto::MotionV2> samples_all_;
  EmulatorStats stats_;
};

/// Writes the force log as CSV "t,answered_sequence,sample_index,force,torque,flags,latency",
/// plus "force_1,torque_1,flags_1[,force_2,torque_2,flags_2]" when a command had more than one
/// channel (af::OutputFile: atomically, docs/output-files.md). Throws af::OutputError naming the
/// file.
void write_force_log_csv(const std::string& path, const std::vector<ForceLogEntry>& log);

}  // namespace af
