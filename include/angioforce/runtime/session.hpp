#pragma once
/// A haptic session: the fixed-rate haptic thread (engine step, safety, device link, snapshot),
/// the recorder thread and the scene builder, behind the LiveSession contract (live.hpp).
/// docs/runtime.md.
///
///   af::SessionOptions opt;                 // scenario "aortic-arch", virtual device, 1 kHz
///   auto session = std::make_unique<af::HapticSession>(opt);   // throws af::InputError etc.
///   session->start();                       // threads run; LiveSession calls work from now on
///   ...                                     // session->post(cmd), read_snapshot(), metrics()
///   session->stop();                        // or post(kStop), or wait() for --duration
///   session->wait();                        // joins; telemetry() / link_stats() final

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "angioforce/fusion/fusion.hpp"
#include "angioforce/motion.hpp"
#include "angioforce/runtime/live.hpp"
#include "angioforce/runtime/rt_thread.hpp"
#include "angioforce/runtime/safety.hpp"

namespace af {

struct LinkStats;
class Transport;

/// Which engine force is commanded to the device.
enum class FeedbackForce : std::uint8_t {
  kFused = 0,     ///< F_z of the fusion (paper eq. 12): what the paper feeds back to the hand
  kProximal = 1,  ///< the reaction the simulated rod transmits at the driven end
  /// the reaction with each component's motion share scaled by its calibrated gain
  /// (af::calc_hand_force; docs/physics.md "What the hand feels"): the default
  kHand = 2,
};

enum class LogLevel : std::uint8_t { kInfo, kWarning, kError };

struct SessionOptions {
  std::string scenario = "aortic-arch";  ///< built-in name or path of a scenario JSON
  std::vector<std::string> overrides;    ///< "key.path=value" (as `simulate --set`)
  std::optional<FusionWeights> weights;  ///< replaces the scenario's fusion weights
  std::string weights_source;            ///< file the weights came from (for the recording)
  /// "virtual", "serial:<path>[@baud]" or "udp:<host>:<port>"
  std::string device = "virtual";
  /// when set (and device is not "virtual"), opens the device's transport instead of `device`
  /// (the host-driven device, device/host_link.hpp); `device` then only names it
  std::function<std::unique_ptr<Transport>()> open_transport;
  double rate = 1000.0;   ///< [Hz] haptic rate; the scenario's dt becomes 1/rate
  double duration = 0.0;  ///< [s] of session time; 0 = until stopped
  /// virtual device: play this trajectory; without one, the keys (UiCommand::kKeys) drive it
  std::optional<Trajectory> trajectory;
  /// virtual device and an instrument set: one trajectory per instrument (outer first; as
  /// Scenario::trajectories), played when the scene has as many instruments; otherwise (and
  /// for a scene of one instrument, which plays `trajectory`) the keys drive the driven one
  std::vector<Trajectory> trajectories;
  double key_speed = 0.020;         ///< [m/s] push/pull speed of the keys
  double key_rotation_speed = 1.0;  ///< [rad/s]
  std::string record_path;          ///< .afrec to write; empty: no recording
  /// [N] warning threshold on |force commanded| (and metric threshold on |f_proximal|)
  double force_threshold = 0.5;
  FeedbackForce feedback = FeedbackForce::kHand;
  /// clamps are min(these, the device's declared maxima); validated (validate_safety_limits)
  SafetyLimits safety;
  bool realtime = true;  ///< try SCHED_FIFO (warns through `log` when refused)
  /// virtual device: how the haptic thread waits for each deadline (docs/runtime.md
  /// "Real time"): sleep, sleep-spin (sleep to `spin_before_deadline` before it, spin the
  /// rest), spin (the whole period; a core nothing else uses), adaptive (sleep-spin with the
  /// margin following the measured wake-up lateness, at least `spin_before_deadline`)
  WaitPolicy wait_policy = WaitPolicy::kSleepSpin;
  /// [s] the spin margin of sleep-spin and the smallest margin of adaptive, [0, 0.01]; at most
  /// a quarter of the period (sleep-spin) or half of it (adaptive) is spun. 0 sleeps to the
  /// deadline.
  double spin_before_deadline = 100e-6;
  /// CPU the haptic thread is pinned to, the process's other threads being kept off it while
  /// the session runs (CpuFence); -1: not pinned. Must be one of allowed_cpus(), not the only one.
  int haptic_cpu = -1;
  /// [s] the wait's sleep is made of sleeps of at most this length, so that the CPU is never
  /// idle longer (a virtual CPU idle longer than the host's halt-polling window, ~200 us, is
  /// descheduled and wakes late; docs/runtime.md "Real time"); 0 or [10e-6, 0.01], 0 = one
  /// sleep
  double sleep_chunk = 150e-6;
  /// with `realtime`: mlockall(MCL_CURRENT | MCL_FUTURE) at start() (undone at wait() when the
  /// session locked it), so that no page of the process is paged out or faulted in lazily on
  /// the haptic path; refused -> a warning through `log`
  bool lock_memory = true;
  /// [s] the loop's timing statistics (LoopTelemetry) start this long after the first tick,
  /// so that what happens once at start-up (a view's page loading, cold caches) is left out;
  /// [0, 1e6], 0 = from the first tick
  double telemetry_warmup = 0.0;
  bool start_paused = false;
  /// where the library's messages go (any thread); empty: dropped
  std::function<void(LogLevel, const std::string&)> log;
  double watchdog = 0.050;  ///< [s] device link watchdog
  /// device input reaches the engine at most this fast, so that a device that comes back at
  /// another position (after a link loss) is caught up smoothly instead of in one step;
  /// [m/s] and [rad/s]. Above hand speeds (docs/architecture.md: <= 0.1 m/s), so normal motion
  /// passes unchanged (and bit for bit).
  double max_input_speed = 0.2;
  double max_input_rotation_speed = 50.0;
  /// called on the haptic thread with true just before its first tick and with false after its
  /// last (tests use it to count allocations on that thread); empty: not called
  std::function<void(bool entering)> haptic_thread_hook;
};

/// Empty when every numeric option is finite and in its range (docs/runtime.md "Options"),
/// the safety limits included (safety_limits_problem); otherwise one line naming the first bad
/// field, its value and its range.
std::string session_options_problem(const SessionOptions& options);
/// Throws std::invalid_argument with session_options_problem() when it is not empty.
void validate_session_options(const SessionOptions& options);

/// Implements LiveSession. Construct (validates the options with validate_session_options,
/// loads, builds, opens the device; throws with a one-line message), start(), then
/// stop()/wait(). Not copyable; destroy after wait().
class HapticSession final : public LiveSession {
 public:
  explicit HapticSession(SessionOptions options);
  ~HapticSession() override;
  HapticSession(const HapticSession&) = delete;
  HapticSession& operator=(const HapticSession&) = delete;

  /// Starts the haptic, recorder and scene threads. Call once.
  void start();
  /// Asks the session to stop (any thread); wait() then returns soon.
  void stop() noexcept;
  /// Blocks until the session stopped (stop(), a kStop command, or `duration` elapsed), joins
  /// the threads and finishes the recording (final metrics record).
  void wait();
  /// Like wait() but gives up after `seconds`; true when the session has stopped.
  bool wait_for(double seconds);
  bool running() const noexcept;

  // LiveSession
  bool read_snapshot(Snapshot& out) const override;
  std::shared_ptr<const SceneInfo> scene() const override;
  bool post(const UiCommand& command) override;
  SessionMetrics metrics() const override;
  std::vector<std::string> scenario_names() const override;

  /// Loop telemetry (final after wait()).
  LoopTelemetry telemetry() const;
  /// Device link counters (zero for the virtual device); final after wait().
  LinkStats link_stats() const;
  /// Records the recorder could not take (ring full); 0 in a healthy session.
  std::uint64_t records_lost() const noexcept;
  /// Ticks the recorder wrote.
  std::uint64_t records_written() const noexcept;
  /// Whether SCHED_FIFO was granted to the haptic thread.
  bool realtime_granted() const noexcept;
  /// Whether start() locked the process's memory (SessionOptions::lock_memory).
  bool memory_locked() const noexcept;
  /// Whether the haptic thread is pinned to SessionOptions::haptic_cpu.
  bool pinned() const noexcept;
  /// One line for humans: SCHED_FIFO, memory lock, pinning, wait policy and margin.
  std::string realtime_summary() const;
  const SessionOptions& options() const noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// One line of telemetry for humans: "ticks 5000, period p50 1000.0 us ...".
std::string format_telemetry(const LoopTelemetry& t);
/// One line per metric, for humans.
std::string format_metrics(const SessionMetrics& m);

}  // namespace af
