#pragma once
/// A device emulator: plays a trajectory as a master device would (handshake, motion samples at
/// a fixed rate), logs the force commands it receives and injects faults on demand. Used by
/// `angioforce emulate-device`, the tests and the benchmark. Not real-time critical itself, but
/// it runs its own absolute-deadline loop so it behaves like firmware.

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
    kBadVersion,  ///< the next `count` motion frames with protocol version 2
    kTruncate,    ///< the next `count` motion frames cut in half
    kOutOfRange,  ///< the next `count` motion samples outside the declared insertion range
    /// stop sending motion but send a hello every `count` ms (a device whose motion died while
    /// its firmware keeps saying hello), until `resume`
    kHelloSpam,
    /// from now on every motion frame carries the previous frame's sequence number
    kRepeatSequence,
  };
  Kind kind = Kind::kStop;
  double t = 0.0;  ///< [s] playback time at which it happens
  int count = 1;
};

/// Parses "stop@2.0,resume@2.5,garbage@3.0,drop@3.2:10,crc@3.4,version@3.5,truncate@3.6,
/// range@3.7,hellospam@4.0:40,repeatseq@5.0" (kind@time[:count]). Throws std::invalid_argument
/// naming the bad item.
std::vector<EmulatorFault> parse_faults(const std::string& spec);

/// Capabilities the emulator declares by default (a generous 2-DOF device).
proto::Hello default_emulator_caps();

struct EmulatorOptions {
  Trajectory trajectory;  ///< played from the first handshake on
  double rate = 1000.0;   ///< [Hz] motion sample rate
  /// Playback tick j (0, 1, ...) sends the trajectory at t.front() + (j + 1) / rate, and there
  /// are round((t.back() - t.front()) rate) ticks: exactly the inputs af::simulate feeds to
  /// af::step at dt = 1 / rate, so a host that steps once per sample reproduces simulate.
  /// A non-NaN `time_offset` [s] replaces t.front() + 1 / rate.
  double time_offset = std::numeric_limits<double>::quiet_NaN();
  proto::Hello caps = default_emulator_caps();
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
};

class DeviceEmulator {
 public:
  DeviceEmulator(std::unique_ptr<Transport> port, EmulatorOptions options);
  /// Plays the whole trajectory (plus `tail`), or until `*stop` becomes true. Returns false when
  /// no host answered within connect_timeout.
  bool run(const std::atomic<bool>* stop = nullptr);
  const std::vector<ForceLogEntry>& force_log() const noexcept { return log_; }
  /// Motion samples as sent (index = playback tick), for offline comparison.
  const std::vector<proto::Motion>& samples() const noexcept { return samples_; }
  const EmulatorStats& stats() const noexcept { return stats_; }
  const Transport& port() const noexcept { return *port_; }

 private:
  std::unique_ptr<Transport> port_;
  EmulatorOptions opt_;
  std::vector<ForceLogEntry> log_;
  std::vector<proto::Motion> samples_;
  EmulatorStats stats_;
};

/// Writes the force log as CSV "t,answered_sequence,sample_index,force,torque,flags,latency"
/// (af::OutputFile: atomically, docs/output-files.md). Throws af::OutputError naming the file.
void write_force_log_csv(const std::string& path, const std::vector<ForceLogEntry>& log);

}  // namespace af
