#pragma once
/// Session recordings (.afrec, docs/runtime.md): an append-only file of self-delimiting records
/// with a CRC each, so that a file cut anywhere (kill -9, power loss) still reads up to its last
/// complete record.
///
///   file   = magic "AFREC\0\1\0" (8 bytes), record*
///   record = u32 payload length | u8 type | payload | u32 CRC-32 (zlib) of type + payload
///
/// Records: kHeader (JSON: format, rate, device, options, first scene), kScene (JSON: a scene
/// that becomes live: scenario, overrides, generation, weights, feed), kTick (binary TickRecord),
/// kMetrics (JSON SessionMetrics + telemetry, at the end), kEnd. Little-endian.

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "angioforce/runtime/live.hpp"

namespace af {

enum class RecordType : std::uint8_t {
  kHeader = 1,
  kScene = 2,
  kTick = 3,
  kMetrics = 4,
  kEnd = 5,
};

/// TickRecord::flags bits.
enum TickFlag : std::uint32_t {
  kTickStepped = 1u << 0,  ///< the engine stepped with `insertion`, `rotation` this tick
  kTickRunning = 1u << 1,
  kTickSafetyActive = 1u << 2,  ///< safety ran active (else ramping to zero)
  // bits 8..15: LinkState, bits 16..23: safety flags
};

/// One haptic tick as recorded: inputs, state summary and forces. Fixed size, trivially
/// copyable (pushed through the lock-free ring by the haptic thread).
struct TickRecord {
  std::uint64_t tick = 0;
  std::uint64_t generation = 0;       ///< scene generation
  double wall_time = 0.0;             ///< [s] since session start (monotonic clock)
  std::uint32_t flags = 0;            ///< TickFlag
  std::uint32_t device_sequence = 0;  ///< sequence of the motion sample, 0xFFFFFFFF for none
  double insertion = 0.0;             ///< [m] input given to af::step
  double rotation = 0.0;              ///< [rad]
  StepReport report;                  ///< the engine's report after the step
  double force_command = 0.0;         ///< [N] after safety
  double torque_command = 0.0;        ///< [N m]
  double max_force = 0.0;             ///< [N] safety clamp in effect
  double max_torque = 0.0;            ///< [N m]
};

/// Writes records; the file is flushed to the kernel on every write() call, so it survives
/// the death of the process. Throws std::runtime_error naming the file when it cannot be
/// created or written.
class RecordWriter {
 public:
  explicit RecordWriter(const std::string& path);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  /// Appends one record to the pending buffer; flush() writes the buffer.
  void add(RecordType type, const void* payload, std::size_t n);
  void add_tick(const TickRecord& r);
  void flush();
  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<unsigned char> pending_;
};

/// Serialized size of a tick payload.
std::size_t tick_payload_size() noexcept;
void encode_tick(const TickRecord& r, unsigned char* out) noexcept;
bool decode_tick(const unsigned char* p, std::size_t n, TickRecord& r) noexcept;

/// A whole recording as read back.
struct Recording {
  std::string header_json;
  struct Scene {
    std::uint64_t generation = 0;
    std::size_t record = 0;  ///< index of its record in the file (the header is record 0)
    std::string json;
    std::size_t first_tick_index = 0;  ///< index into `ticks` of the first tick after it
  };
  std::vector<Scene> scenes;
  std::vector<TickRecord> ticks;
  std::optional<std::string> metrics_json;
  bool complete = false;   ///< an end record was read
  bool truncated = false;  ///< stopped at an incomplete or damaged record
  bool damaged = false;    ///< ... and it was damaged (CRC, length, type, size), not cut off
  std::uint64_t valid_bytes = 0;
  std::string problem;  ///< what stopped the reading, when truncated: file, record index, byte
};

/// Reads a recording up to its last complete record. A record cut off by the end of the file
/// (a killed session) ends the reading with `truncated`; a damaged one (CRC mismatch, impossible
/// length, wrong size for its type, bad scene JSON) also sets `damaged`. Throws
/// std::runtime_error when the file cannot be opened or is not a recording (bad magic, no
/// header).
Recording read_recording(const std::string& path);

/// Outcome of re-running a recording's inputs through the engine.
struct ReplayResult {
  std::uint64_t ticks = 0;       ///< tick records read
  std::uint64_t steps = 0;       ///< engine steps re-run
  std::uint64_t mismatches = 0;  ///< steps whose recomputed forces differ in any bit
  std::int64_t first_mismatch_tick = -1;
  double max_abs_difference = 0.0;  ///< [N] over f_* and torque
  bool truncated = false;
  bool complete = false;
  std::string problem;
  std::optional<std::string> metrics_json;
  std::vector<StepReport> reports;  ///< recomputed reports of the steps (for trace.csv)
};

/// Rebuilds the scenes from the recording's scene records (load_scenario with the recorded
/// name and overrides, dt = 1/rate, recorded weights), re-runs every stepped tick's input and
/// compares the recomputed forces with the recorded ones bit for bit. Throws af::InputError /
/// std::runtime_error when the recording or its scenario cannot be loaded, when a record is
/// damaged (Recording::damaged: the message names the file, the record and its byte offset),
/// and when a header or scene record holds a value of the wrong type (one line naming the
/// file, the record and the key).
ReplayResult replay_recording(const std::string& path);

}  // namespace af
