#pragma once
/// Messages between the training-view server and the page (docs/training-view.md §Messages).
///
/// Server -> page: JSON text frames ("hello", "scene", "metrics", "error", "ack") and one binary
/// frame per stream tick with the Snapshot (layout below, little-endian). Page -> server: small
/// JSON text frames, validated strictly by `decode_client_message`.
///
/// All functions are pure (data in, string out), called on the server thread, never on the
/// haptic thread.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "angioforce/runtime/live.hpp"

namespace af::web {

constexpr int kProtocolVersion = 1;
/// Largest client message accepted [bytes]; larger frames are refused by the WebSocket layer.
constexpr std::size_t kMaxClientMessageBytes = 1024;

/// Binary state frame layout (version 1, little-endian):
///   [0]   u32 magic kStateMagic ("AFS1")     [4]  u16 version        [6]  u8 link  [7] u8 run
///   [8]   u32 n_nodes                        [12] u32 flags (StateFlag bits)
///   [16]  u64 tick, scene_generation, frames_dropped, excessive_deformation_events,
///             telemetry.ticks, telemetry.overruns                    (6 x u64 up to 64)
///   [64]  i32 contacts                       [68] i32 tip_branch_index
///   [72]  f64 x kStateScalars, in the order of `state_scalar_names()`
///   [kStateHeaderBytes] f32 x[3 * n_nodes] node positions [m], then f32 contact_force[n_nodes] [N]
///   only with kFlagInstrumentSet (an instrument set, docs/training-view.md "Instrument sets"),
///   then: u32 n_instruments, u32 driven, and per instrument (outer first) u32 first_node,
///   u32 n_nodes, i32 contacts, i32 tip_branch_index, f64 x kInstrumentScalars in the order of
///   `instrument_scalar_names()`. A frame of one instrument has no such part (as before sets).
constexpr std::uint32_t kStateMagic = 0x31534641u;  // bytes 'A' 'F' 'S' '1'
constexpr int kStateScalars = 32;
constexpr std::size_t kStateHeaderBytes = 72 + 8 * kStateScalars;  // 328
constexpr int kInstrumentScalars = 19;
/// bytes of the instrument-set part for n instruments
constexpr std::size_t instrument_part_bytes(int n) {
  return 8 + static_cast<std::size_t>(n) * (16 + 8 * kInstrumentScalars);
}

enum StateFlag : std::uint32_t {
  kFlagForceWarning = 1u << 0,          ///< |f_proximal| above the threshold this tick
  kFlagExcessiveDeformation = 1u << 1,  ///< report.events has kEventExcessiveDeformation
  kFlagNonFinite = 1u << 2,             ///< report.events has kEventNonFinite
  kFlagInputRejected = 1u << 3,         ///< report.events has kEventInputRejected
  kFlagInstrumentSet = 1u << 4,         ///< the frame ends with the instrument-set part
};

/// Names of the f64 fields of the state frame in their order (units in docs/training-view.md).
const std::vector<std::string>& state_scalar_names();

/// Names of the f64 fields of each instrument in the instrument-set part, in their order.
const std::vector<std::string>& instrument_scalar_names();
/// Encodes the snapshot as the binary state frame. n_nodes is clamped to [0, kMaxSnapshotNodes].
std::string encode_state(const Snapshot& s);
/// Decodes a binary state frame (for tests and tools). Returns nullopt on any size, magic or
/// version mismatch.
std::optional<Snapshot> decode_state(std::string_view frame);

/// {"type":"hello","version":1,"scenarios":[...],"stream_hz":..,"max_message_bytes":..}
std::string encode_hello(const std::vector<std::string>& scenarios, double stream_hz);
/// {"type":"scene",...}: names, branches (points [m], radius [m]), surface, instrument radius.
std::string encode_scene(const SceneInfo& scene);
/// {"type":"metrics","run":..,"metrics":{...}}: the session metrics in SI units.
std::string encode_metrics(const SessionMetrics& m, RunState run);
/// Session metrics as a JSON object (the downloadable file) and as a two-line CSV.
std::string metrics_json(const SessionMetrics& m, const std::string& scenario);
std::string metrics_csv(const SessionMetrics& m, const std::string& scenario);
/// {"type":"error","message":..,"count":..}
std::string encode_error(std::string_view message, std::uint64_t count);
/// {"type":"ack","command":..,"queued":true|false}
std::string encode_ack(std::string_view command, bool queued);
/// A short JSON summary of a snapshot for GET /api/state (insertion, forces, run state...).
std::string state_summary_json(const Snapshot& s);

/// What the page may ask for.
struct ClientMessage {
  enum class Kind { kCommand, kPing } kind = Kind::kCommand;
  UiCommand command{};  ///< for kCommand
  std::string name;     ///< the command's wire name ("start", "keys", ...)
};

/// Parses and validates one page message. Accepted (exactly these keys, nothing else):
///   {"type":"start"|"pause"|"reset"|"stop"|"ping"}
///   {"type":"scenario","name":"<one of `scenarios`>"}
///   {"type":"keys","push":b,"pull":b,"ccw":b,"cw":b}
///   {"type":"imaging","generation":g,"fluoro_time_s":x,"fluoro_pulses":n,"cine_runs":n,
///    "cine_frames":n,"cine_time_s":x,"dap_proxy_mGy_cm2":x,"air_kerma_proxy_mGy":x,
///    "contrast_volume_mL":x,"contrast_injections":n}  (the page's X-ray and contrast totals for
///    the scene of generation g; n integers >= 0, x finite >= 0, each below a bound)
/// Returns nullopt and sets `error` to a one-line reason on anything else (not JSON, not an
/// object, unknown type, missing/extra/mistyped field, unknown scenario, a number out of its
/// range, too long).
std::optional<ClientMessage> decode_client_message(std::string_view text,
                                                   const std::vector<std::string>& scenarios,
                                                   std::string& error);

const char* run_state_name(RunState r) noexcept;
const char* link_state_name(LinkState l) noexcept;

}  // namespace af::web
