#pragma once
/// The contract between a running haptic session and the threads that watch or steer it (the
/// web training view, loggers): a fixed-size snapshot published by the haptic thread without
/// blocking, commands posted into it without blocking, and the session metrics.
/// Implemented by the runtime (issue 5); consumed by the web view (issue 6).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "angioforce/device/link_state.hpp"
#include "angioforce/runtime/task.hpp"
#include "angioforce/sim/model.hpp"

namespace af {

constexpr int kMaxSnapshotNodes = 1024;
/// Largest number of instruments a snapshot describes (an instrument set, docs/runtime.md
/// "Instrument sets").
constexpr int kMaxSnapshotInstruments = 3;

enum class RunState : std::uint8_t { kRunning = 0, kPaused = 1, kStopped = 2 };

/// Loop timing statistics [s].
struct LoopTelemetry {
  double period_p50 = 0, period_p99 = 0, period_p999 = 0, period_max = 0;
  double compute_p50 = 0, compute_p99 = 0, compute_p999 = 0, compute_max = 0;
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;
  /// |period - nominal period| percentiles [s] (added by the runtime; jitter of the loop)
  double period_error_p99 = 0, period_error_p999 = 0, period_error_max = 0;
  double nominal_period = 0;  ///< [s] 1 / rate
  /// how late the haptic thread's sleep woke after its target [s] (the timer's wake-up
  /// latency, which the wait policy's spin margin must cover; docs/runtime.md "Real time")
  double wake_late_p50 = 0, wake_late_p99 = 0, wake_late_p999 = 0, wake_late_max = 0;
  double spin_margin = 0;  ///< [s] the wait's spin margin at the summary (adaptive moves it)
  /// periods in the period statistics: ticks - 1, or those after the warm-up less one
  std::uint64_t periods = 0;
};

/// One instrument of the snapshot: its nodes in Snapshot::x, its report and its command.
struct InstrumentSnapshot {
  int first_node = 0;                ///< its first node in Snapshot::x / contact_force
  int n_nodes = 0;                   ///< its nodes there (proximal first, tip last)
  StepReport report;                 ///< its own forces at this tick
  double insertion_speed = 0.0;      ///< [m/s]
  double force_command = 0.0;        ///< [N] sent to its device channel after safety
  double torque_command = 0.0;       ///< [N m]
  int tip_branch_index = -1;         ///< branch of the vessel its tip is in
  double tip_arc_length = 0.0;       ///< [m] along that branch
  double device_normal_force = 0.0;  ///< [N] from the lumen of the instrument around it
};

/// State of the session at one tick; trivially copyable, fixed size.
///
/// With one instrument, `n_instruments` is 1 and instruments[0] repeats the top-level fields.
/// With an instrument set, the top-level report, commands, speed and tip fields are those of the
/// driven instrument, x / contact_force hold every instrument's nodes one after the other (outer
/// first) and instruments[k] says where each one's are.
struct Snapshot {
  std::uint64_t tick = 0;
  std::uint64_t scene_generation = 0;            ///< changes when the scenario is switched or reset
  double t = 0.0;                                ///< [s] session time
  StepReport report;                             ///< the engine's forces at this tick
  double insertion_speed = 0.0;                  ///< [m/s]
  int tip_branch_index = -1;                     ///< branch of the lumen the tip is in
  double tip_arc_length = 0.0;                   ///< [m] along that branch
  std::array<double, kNumComponents> weights{};  ///< fusion weights in use
  double force_command = 0.0;   ///< [N] axial force sent to the device after safety
  double torque_command = 0.0;  ///< [N m]
  LinkState link = LinkState::kVirtual;
  RunState run = RunState::kRunning;
  bool force_warning = false;        ///< |f_proximal| above the configured threshold
  double force_threshold = 0.5;      ///< [N]
  std::uint64_t frames_dropped = 0;  ///< malformed / rejected device frames
  std::uint64_t excessive_deformation_events = 0;
  LoopTelemetry telemetry;
  int n_nodes = 0;
  std::array<std::array<float, 3>, kMaxSnapshotNodes> x{};  ///< [m] node positions
  std::array<float, kMaxSnapshotNodes> contact_force{};     ///< [N] per-node F_c
  int n_instruments = 1;  ///< 1, or the instruments of the set (outer first)
  int driven = 0;         ///< the instrument the keys (and a one-channel device) move
  std::array<InstrumentSnapshot, kMaxSnapshotInstruments> instruments{};
};

/// One instrument of the scene, for views.
struct InstrumentInfo {
  std::string name;           ///< preset or user name
  bool catheter = false;      ///< a tube (inner radius > 0): drawn wider, with a tip marker
  double radius = 0.0;        ///< [m] outer radius of its distal section
  double inner_radius = 0.0;  ///< [m] lumen radius, 0 for a solid wire
  double length = 0.0;        ///< [m]
  int n_nodes = 0;
};

/// Static description of the current scene for views (changes only with scene_generation).
struct SceneInfo {
  std::uint64_t generation = 0;
  std::string scenario_name;
  std::string device_name;
  double instrument_radius = 0.0;  ///< [m]
  CenterlineTree centerline;
  std::vector<float> surface_vertices;  ///< [m] xyz triples of the lumen surface (may be empty:
                                        ///  then draw tubes from the centerline)
  std::vector<std::uint32_t> surface_triangles;
  double max_deformation = 3.0e-3;  ///< [m] the collision model's cap (for warnings)
  std::optional<TaskSpec> task;     ///< the scenario's training task, if any
  /// every instrument, outer first (one entry for a single instrument)
  std::vector<InstrumentInfo> instruments;
};

/// What the training view's X-ray and contrast modules counted (docs/training-view.md "Dose and
/// contrast accounting"). The page measures them and reports its totals for the current scene;
/// the session keeps the latest report so that the metrics downloads carry them.
struct ImagingMetrics {
  double fluoro_time = 0.0;               ///< [s] with the fluoroscopy pedal pressed
  std::uint64_t fluoro_pulses = 0;        ///< fluoroscopy pulses fired
  std::uint64_t cine_runs = 0;            ///< cine acquisitions
  std::uint64_t cine_frames = 0;          ///< cine frames in all runs
  double cine_time = 0.0;                 ///< [s] with the cine pedal pressed
  double dap_proxy = 0.0;                 ///< [mGy cm^2] dose-area-product proxy (not a dose)
  double air_kerma_proxy = 0.0;           ///< [mGy] reference air kerma proxy (not a dose)
  double contrast_volume = 0.0;           ///< [m^3] contrast injected
  std::uint64_t contrast_injections = 0;  ///< injections
};

/// Metrics of a session (issue 6 §7), accumulated every tick.
struct SessionMetrics {
  double procedure_time = 0.0;                     ///< [s] time in the running state
  double tip_path_length = 0.0;                    ///< [m]
  double max_proximal_force = 0.0;                 ///< [N] max |f_proximal|
  double mean_proximal_force = 0.0;                ///< [N] mean |f_proximal|
  double time_above_threshold = 0.0;               ///< [s]
  std::uint64_t wall_contacts = 0;                 ///< contact onsets (0 -> >0 contacts)
  std::uint64_t excessive_deformation_events = 0;  ///< onsets of dX > max_deformation
  /// task state, milestones, wall-force exceedances, tip events, the hand's path (task.hpp)
  TaskMetrics task;
  /// the view's X-ray and contrast counters, as last reported for this scene (zero until then)
  ImagingMetrics imaging;
};

/// A command from a view. Keys are held-state: the virtual device moves while held.
struct UiCommand {
  enum class Type : std::uint8_t {
    kStart,
    kPause,
    kReset,
    kStop,
    kScenario,
    kKeys,
    kImaging,     ///< the page's X-ray and contrast totals (`imaging`)
    kInstrument,  ///< drive instrument `instrument` of the set (ignored when it has none)
  } type;
  bool push = false, pull = false, rotate_ccw = false, rotate_cw = false;  ///< for kKeys
  int instrument = 0;                ///< for kInstrument: 0 (outer) .. kMaxSnapshotInstruments - 1
  std::array<char, 128> scenario{};  ///< for kScenario: a built-in name, NUL-terminated
  /// for kImaging: the view's counters for the scene of `generation` (a report for another
  /// scene, e.g. one sent before a reset arrived, is ignored)
  ImagingMetrics imaging{};
  std::uint64_t generation = 0;
};

/// What a running session offers to other threads. Every call is thread-safe and never blocks
/// the haptic thread.
class LiveSession {
 public:
  virtual ~LiveSession() = default;
  /// Latest snapshot; false when none was published yet.
  virtual bool read_snapshot(Snapshot& out) const = 0;
  /// Scene of the given generation or newer.
  virtual std::shared_ptr<const SceneInfo> scene() const = 0;
  /// Queues a command for the haptic thread; false when the queue is full (command dropped).
  virtual bool post(const UiCommand& command) = 0;
  virtual SessionMetrics metrics() const = 0;
  /// Names of the scenarios a view may switch to.
  virtual std::vector<std::string> scenario_names() const = 0;
};

}  // namespace af
