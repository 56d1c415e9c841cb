// HapticSession: the haptic thread, the scene builder and the recorder (docs/runtime.md).
#include "angioforce/runtime/session.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "angioforce/device/link.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/lockfree.hpp"
#include "angioforce/output/output_file.hpp"
#include "angioforce/runtime/recording.hpp"
#include "angioforce/runtime/rt_thread.hpp"
#include "angioforce/runtime/telemetry.hpp"
#include "instrument_set.hpp"
#include "scene.hpp"

namespace af {
namespace {

// one safety filter per device channel
static_assert(kMaxSafetyChannels == proto::kMaxChannels);

// scene requests from the haptic thread to the scene builder
struct SceneRequest {
  bool reset = true;  // true: rebuild the current scenario; false: switch
  std::array<char, 128> name{};
};

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

nlohmann::json metrics_to_json(const SessionMetrics& m) {
  return {{"procedure_time_s", m.procedure_time},
          {"tip_path_length_m", m.tip_path_length},
          {"max_proximal_force_N", m.max_proximal_force},
          {"mean_proximal_force_N", m.mean_proximal_force},
          {"time_above_threshold_s", m.time_above_threshold},
          {"wall_contacts", m.wall_contacts},
          {"excessive_deformation_events", m.excessive_deformation_events},
          // the task and the procedure metrics (docs/training-view.md; null: not reached)
          {"task_state", task_state_name(m.task.state)},
          {"time_to_target_s", finite_or_null(m.task.time_to_target)},
          {"task_completed_s", finite_or_null(m.task.completed_at)},
          {"wall_force_limit_N", m.task.wall_force_limit},
          {"wall_force_exceedances", m.task.exceedances},
          {"wall_force_exceedance_time_s", m.task.exceedance_time},
          {"peak_wall_force_N", m.task.peak_wall_force},
          {"buckling_events", m.task.buckling_events},
          {"prolapse_events", m.task.prolapse_events},
          {"hand_path_length_m", m.task.insertion_path_length},
          {"total_rotation_rad", m.task.total_rotation},
          // as the training view reported them (docs/training-view.md)
          {"fluoro_time_s", m.imaging.fluoro_time},
          {"fluoro_pulses", m.imaging.fluoro_pulses},
          {"cine_runs", m.imaging.cine_runs},
          {"cine_frames", m.imaging.cine_frames},
          {"cine_time_s", m.imaging.cine_time},
          {"dap_proxy_mGy_cm2", m.imaging.dap_proxy},
          {"air_kerma_proxy_mGy", m.imaging.air_kerma_proxy},
          {"contrast_volume_mL", m.imaging.contrast_volume * 1e6},
          {"contrast_injections", m.imaging.contrast_injections}};
}

nlohmann::json telemetry_to_json(const LoopTelemetry& t) {
  return {
      {"ticks", t.ticks},
      {"overruns", t.overruns},
      {"nominal_period_s", t.nominal_period},
      {"period_s",
       {{"p50", t.period_p50},
        {"p99", t.period_p99},
        {"p999", t.period_p999},
        {"max", t.period_max}}},
      {"period_error_s",
       {{"p99", t.period_error_p99}, {"p999", t.period_error_p999}, {"max", t.period_error_max}}},
      {"compute_s",
       {{"p50", t.compute_p50},
        {"p99", t.compute_p99},
        {"p999", t.compute_p999},
        {"max", t.compute_max}}},
      {"wake_late_s",
       {{"p50", t.wake_late_p50},
        {"p99", t.wake_late_p99},
        {"p999", t.wake_late_p999},
        {"max", t.wake_late_max}}},
      {"spin_margin_s", t.spin_margin}};
}

}  // namespace

struct HapticSession::Impl {
  SessionOptions opt;
  bool device_mode = false;
  std::string device_name;
  std::unique_ptr<DeviceLink> link;
  std::vector<std::string> names;

  // scenes: built by the builder thread, adopted by the haptic thread through `incoming`,
  // handed back for destruction through `retired`
  std::unique_ptr<detail::Scene> first_scene;
  std::atomic<detail::Scene*> incoming{nullptr};
  std::atomic<detail::Scene*> retired{nullptr};
  std::uint64_t last_generation = 0;  // builder thread
  std::string current_scenario;       // builder thread
  mutable std::mutex info_mutex;      // (never taken by the haptic thread)
  ChannelSafety initial_safety;       // built from opt.safety by the constructor (validates)
  std::shared_ptr<const SceneInfo> info;

  // lock-free channels
  MpscQueue<UiCommand> commands{256};
  SpscRing<SceneRequest> requests{16};
  SpscRing<TickRecord> records{1u << 15};
  SeqlockBox<Snapshot> snapshot_box;
  SeqlockBox<SessionMetrics> metrics_box;
  SeqlockBox<LoopTelemetry> telemetry_box;
  SeqlockBox<LinkStats> link_box;
  LoopStats stats;

  // recorder
  std::unique_ptr<RecordWriter> writer;
  std::mutex scene_records_mutex;  // builder -> recorder (never the haptic thread)
  std::vector<std::pair<std::uint64_t, std::string>> scene_records;
  std::uint64_t scene_records_written_upto = 0;
  std::atomic<std::uint64_t> records_lost{0}, records_written{0};

  std::atomic<bool> stop_flag{false}, haptic_done{false}, joined{false}, started{false};
  std::atomic<bool> rt_granted{false};
  std::atomic<bool> pinned{false};
  bool memory_locked = false, unlock_memory_at_end = false;
  std::unique_ptr<CpuFence> fence;  // the other threads off opt.haptic_cpu while running
  std::thread haptic, builder, recorder;
  std::mutex join_mutex;

  void log(LogLevel l, const std::string& m) const {
    if (opt.log) opt.log(l, m);
  }
  detail::SceneSpec make_spec(const std::string& scenario, std::uint64_t generation) const {
    detail::SceneSpec s;
    s.generation = generation;
    s.scenario = scenario;
    s.overrides = opt.overrides;
    s.weights = opt.weights;
    s.rate = opt.rate;
    if (!device_mode && !opt.trajectories.empty()) {
      // an instrument set's trajectories (used when the scene has as many instruments)
      s.t0 = opt.trajectories.front().t.front();
      for (const Trajectory& tr : opt.trajectories) s.t0 = std::min(s.t0, tr.t.front());
      for (const Trajectory& tr : opt.trajectories) s.set_feed.push_back(tr.at(s.t0));
    } else if (!device_mode && opt.trajectory) {
      s.feed = opt.trajectory->at(opt.trajectory->t.front());
      s.t0 = opt.trajectory->t.front();
    }
    return s;
  }
  void publish_info(const std::shared_ptr<const SceneInfo>& i) {
    std::lock_guard<std::mutex> lock(info_mutex);
    info = i;
  }
  void queue_scene_record(std::uint64_t gen, std::string json) {
    std::lock_guard<std::mutex> lock(scene_records_mutex);
    scene_records.emplace_back(gen, std::move(json));
  }

  struct HapticLoop;
  void setup_haptic_thread() noexcept;
  void haptic_main() noexcept;
  void builder_main();
  void recorder_main();
  void write_scene_records(std::uint64_t upto);
};

// ---------------------------------------------------------------------------------------------
// the haptic thread

// The haptic thread is one HapticLoop: its state lives in members, and each stage of a tick is
// a named function (docs/runtime.md). Stage order within a tick: step, metrics, safety and
// command, snapshot, record, telemetry.
struct HapticSession::Impl::HapticLoop {
  explicit HapticLoop(Impl& impl) noexcept;
  /// Runs ticks until the stop flag is set, then ends the session on the device side.
  void run() noexcept;

 private:
  // what the step stage did this tick
  struct StepResult {
    bool stepped = false;
    double speed = 0.0;  // [m/s] insertion speed of this step (the driven instrument's)
    std::array<double, kMaxSetInstruments> speeds{};  // [m/s] every instrument's
  };
  // what the safety stage decided this tick
  struct Command {
    LinkState link = LinkState::kVirtual;
    bool active = false;     // safety filter active (running and connected)
    std::uint8_t flags = 0;  // safety flags of channel 0 (proto::kForce*)
    std::array<std::uint8_t, kMaxSafetyChannels> channel_flags{};  // every channel's
  };
  // what the engine asks of each device channel: channel k is instrument k, channels without an
  // instrument get zero; a one-channel device carries the driven instrument (docs/runtime.md
  // "Channels", "Instrument sets")
  struct ChannelDemand {
    std::array<double, kMaxSafetyChannels> force{};   // [N]
    std::array<double, kMaxSafetyChannels> torque{};  // [N m]
  };

  // loop stages
  void wait_for_deadline() noexcept;
  void drain_commands() noexcept;
  void bind_device_limits() noexcept;
  void adopt_scene() noexcept;
  void adopt_set() noexcept;
  void device_cycle(std::int64_t now, bool grid) noexcept;
  void virtual_cycle(std::int64_t now) noexcept;
  DeviceInput calc_virtual_input() noexcept;
  void calc_device_inputs(const proto::MotionV2& m) noexcept;
  DeviceInput limit_input(DeviceInput in, const DeviceInput& prev) const noexcept;
  void select_instrument(int k) noexcept;
  void bind_virtual_channels() noexcept;
  bool one_channel_set() const noexcept;
  int lead() const noexcept { return cur_->n_instruments() - 1; }
  void finish() noexcept;

  // tick stages
  void do_tick(std::int64_t now, const DeviceInput* input, std::int64_t sequence) noexcept;
  StepResult step_scene(const DeviceInput& input) noexcept;
  StepResult step_set() noexcept;
  void update_metrics() noexcept;
  ChannelDemand calc_demand() const noexcept;
  void query_tip() noexcept;
  void update_task() noexcept;
  Command calc_command() noexcept;
  void send_command(std::int64_t now, std::int64_t sequence, const Command& cmd) noexcept;
  void publish_snapshot(const StepResult& st, const Command& cmd) noexcept;
  void publish_set(const StepResult& st) noexcept;
  /// the device channel of instrument k (-1: none)
  int channel_of(int k) const noexcept {
    if (one_channel_set()) return k == driven_ ? 0 : -1;
    return k < safety_.channels() ? k : -1;
  }
  void record_tick(std::int64_t now, const DeviceInput* input, std::int64_t sequence, bool stepped,
                   const Command& cmd) noexcept;
  void update_telemetry(std::int64_t now, std::int64_t compute_start) noexcept;

  Impl& s_;
  const double dt_;                   // [s] haptic period
  const std::int64_t period_ns_;      // [ns] haptic period
  DeadlineWaiter waiter_;             // the wait policy of the virtual device's clock
  const std::uint64_t warmup_ticks_;  // ticks left out of the timing statistics
  const std::uint64_t max_ticks_;
  const std::int64_t t_start_;     // [ns] monotonic start of the loop
  const std::int64_t refresh_ns_;  // [ns] zero-command refresh interval while not connected
  std::int64_t deadline_;          // [ns] next tick deadline
  std::int64_t last_tick_ = -1;    // [ns] time of the last tick (-1: none yet)
  std::uint64_t tick_ = 0;

  detail::Scene* cur_;
  RunState run_;
  UiCommand keys_{UiCommand::Type::kKeys};
  ChannelSafety safety_;  // one filter per device channel
  std::uint64_t caps_seen_ = 0;
  std::uint16_t last_sequence_ = 0;
  std::array<double, kMaxSafetyChannels> last_sent_force_{};   // [N]
  std::array<double, kMaxSafetyChannels> last_sent_torque_{};  // [N m]
  // the device's latest input per channel after the catch-up limit (channel 0 drives the
  // engine; the others wait for a coaxial simulation)
  std::array<DeviceInput, kMaxSafetyChannels> channel_input_{};
  std::int64_t last_force_tx_ = 0;  // [ns] when the last force frame went out

  // per-scene state (reset by adopt_scene)
  std::int64_t j_ = 0;  // steps in this scene
  DeviceInput vin_;
  std::int32_t tip_hint_ = -1;
  std::int32_t wall_hint_ = -1;
  LumenSample tip_sample_;
  // an instrument set: the inputs of this step per instrument, the driven one, the clutch of
  // a one-channel device (instrument input minus device input, valid after the first sample
  // since the instrument was chosen), and where each tip is
  int driven_ = 0;
  std::array<DeviceInput, kMaxSetInstruments> set_in_{};
  DeviceInput clutch_{};  // [m], [rad]
  bool clutch_valid_ = false;
  bool driven_chosen_ = false;  // a view chose the driven instrument (kept over resets)
  std::array<std::int32_t, kMaxSetInstruments> set_tip_hint_{};
  std::array<LumenSample, kMaxSetInstruments> set_tip_sample_{};
  bool have_prev_tip_ = false;
  Vec3 prev_tip_ = Vec3::Zero();  // [m]
  int prev_contacts_ = 0;
  bool prev_excessive_ = false;
  double sum_abs_force_ = 0.0;  // [N]
  std::uint64_t n_metric_steps_ = 0;
  SessionMetrics metrics_;
  Snapshot snap_;
};

// pinning, SCHED_FIFO, timer slack and a prefaulted stack, before the first tick (this may
// allocate and log; the haptic path after it does neither)
void HapticSession::Impl::setup_haptic_thread() noexcept {
  if (opt.haptic_cpu >= 0) {
    const std::string p = pin_current_thread(opt.haptic_cpu);
    pinned.store(p.empty());
    if (!p.empty()) log(LogLevel::kWarning, p + "; the haptic thread runs unpinned");
  }
  if (opt.realtime) {
    const std::string p = set_fifo_priority(80);
    rt_granted.store(p.empty());
    if (!p.empty())
      log(LogLevel::kWarning, "real-time priority (SCHED_FIFO) refused: " + p +
                                  "; the haptic loop runs with normal scheduling (grant "
                                  "CAP_SYS_NICE or an rtprio limit for better timing)");
  }
  // the default 50 us slack of a normal thread would land in every sleep (SCHED_FIFO has none)
  (void)set_timer_slack(1);
  prefault_stack(256 * 1024);
  if (opt.wait_policy == WaitPolicy::kSpin && !device_mode && rt_granted.load()) {
    const std::optional<long> rt = rt_runtime_us();
    if (!rt || *rt != -1)
      log(LogLevel::kWarning,
          "wait policy spin at SCHED_FIFO with RT throttling on (kernel.sched_rt_runtime_us = " +
              (rt ? std::to_string(*rt) : std::string("?")) +
              "): the kernel stops this thread for about 50 ms each second while another task "
              "wants its CPU; use spin only on a core nothing else runs on, else sleep-spin or "
              "adaptive");
  }
}

void HapticSession::Impl::haptic_main() noexcept {
  setup_haptic_thread();  // (before the hook: this may log)
  if (opt.haptic_thread_hook) opt.haptic_thread_hook(true);
  {
    HapticLoop loop(*this);
    loop.run();
  }
  if (opt.haptic_thread_hook) opt.haptic_thread_hook(false);
  haptic_done.store(true, std::memory_order_release);
}

HapticSession::Impl::HapticLoop::HapticLoop(Impl& impl) noexcept
    : s_(impl),
      dt_(1.0 / impl.opt.rate),
      period_ns_(static_cast<std::int64_t>(std::llround(1e9 / impl.opt.rate))),
      waiter_(impl.opt.wait_policy,
              static_cast<std::int64_t>(std::llround(impl.opt.spin_before_deadline * 1e9)),
              period_ns_, static_cast<std::int64_t>(std::llround(impl.opt.sleep_chunk * 1e9))),
      warmup_ticks_(
          static_cast<std::uint64_t>(std::llround(impl.opt.telemetry_warmup * impl.opt.rate))),
      max_ticks_(impl.opt.duration > 0 && !impl.device_mode
                     ? static_cast<std::uint64_t>(std::llround(impl.opt.duration * impl.opt.rate))
                     : ~0ull),
      t_start_(mono_ns()),
      refresh_ns_(impl.device_mode
                      ? static_cast<std::int64_t>(impl.link->config().heartbeat_interval * 1e9)
                      : 0),
      deadline_(t_start_),
      cur_(impl.first_scene.get()),
      run_(impl.opt.start_paused ? RunState::kPaused : RunState::kRunning),
      safety_(impl.initial_safety),  // (validated by the constructor)
      vin_(cur_->state_of(0).input) {
  adopt_set();
  metrics_.task = cur_->task.metrics();
  s_.metrics_box.store(metrics_);
}

void HapticSession::Impl::HapticLoop::run() noexcept {
  while (!s_.stop_flag.load(std::memory_order_relaxed)) {
    if (warmup_ticks_ > 0 && tick_ == warmup_ticks_ && last_tick_ >= 0) {
      // statistics from here on; the next period is not measured (this took ~100 us of it)
      s_.stats.restart_timing();
      last_tick_ = -1;
    }
    wait_for_deadline();
    const std::int64_t now = mono_ns();
    const bool grid = now >= deadline_;
    drain_commands();
    adopt_scene();
    if (s_.device_mode)
      device_cycle(now, grid);
    else if (grid)
      virtual_cycle(now);
  }
  finish();
}

// wait for the deadline (or, with a device, for bytes from it)
void HapticSession::Impl::HapticLoop::wait_for_deadline() noexcept {
  if (s_.device_mode) {
    const std::int64_t left = deadline_ - mono_ns();
    if (left > 0) {
      pollfd p{s_.link->poll_fd(), POLLIN, 0};
      const timespec ts = to_timespec(left);
      ppoll(&p, p.fd >= 0 ? 1 : 0, &ts, nullptr);
    }
    return;
  }
  // the wait policy (rt_thread.hpp): with a spin margin, the timer's wake-up latency lands in
  // the spin instead of in the period
  const std::int64_t late = waiter_.wait_until(deadline_, s_.stop_flag);
  if (late >= 0) s_.stats.wake_late.add(1e-9 * static_cast<double>(late));
  s_.stats.spin_margin_ns.store(waiter_.margin_ns(), std::memory_order_relaxed);
}

// commands from the views
void HapticSession::Impl::HapticLoop::drain_commands() noexcept {
  UiCommand c;
  while (s_.commands.pop(c)) {
    switch (c.type) {
      case UiCommand::Type::kStart:
        run_ = RunState::kRunning;
        break;
      case UiCommand::Type::kPause:
        run_ = RunState::kPaused;
        break;
      case UiCommand::Type::kStop:
        s_.stop_flag.store(true);
        break;
      case UiCommand::Type::kKeys:
        keys_ = c;
        break;
      case UiCommand::Type::kInstrument:
        select_instrument(c.instrument);
        break;
      case UiCommand::Type::kReset:
      case UiCommand::Type::kScenario: {
        SceneRequest rq;
        rq.reset = c.type == UiCommand::Type::kReset;
        rq.name = c.scenario;
        rq.name.back() = '\0';
        s_.requests.push(rq);  // full: dropped, the view may ask again
        break;
      }
      case UiCommand::Type::kImaging:
        // the view's totals for this scene; a report for an older scene is stale
        if (c.generation == cur_->spec.generation) {
          metrics_.imaging = c.imaging;
          s_.metrics_box.store(metrics_);
        }
        break;
    }
  }
}

// the device's declared maxima bind from the first sample after each hello on
void HapticSession::Impl::HapticLoop::bind_device_limits() noexcept {
  if (s_.link->caps_generation() == caps_seen_) return;
  caps_seen_ = s_.link->caps_generation();
  // each channel's own declared maxima
  const proto::HelloV2& caps = s_.link->caps();
  std::array<double, kMaxSafetyChannels> max_force{}, max_torque{};
  for (int c = 0; c < caps.n_channels && c < kMaxSafetyChannels; ++c) {
    max_force[static_cast<std::size_t>(c)] = caps.channel[static_cast<std::size_t>(c)].max_force;
    max_torque[static_cast<std::size_t>(c)] = caps.channel[static_cast<std::size_t>(c)].max_torque;
  }
  safety_.bind(caps.n_channels, max_force, max_torque);
}

// a scene built by the builder thread replaces the current one
void HapticSession::Impl::HapticLoop::adopt_scene() noexcept {
  detail::Scene* s = s_.incoming.load(std::memory_order_acquire);
  if (!s || s_.retired.load(std::memory_order_acquire) != nullptr) return;
  if (!s_.incoming.compare_exchange_strong(s, nullptr, std::memory_order_acq_rel)) return;
  detail::Scene* old = cur_;
  cur_ = s;
  // the first scene belongs to Impl; others go back to the builder thread to be freed
  if (old != s_.first_scene.get()) s_.retired.store(old, std::memory_order_release);
  j_ = 0;
  vin_ = cur_->state_of(0).input;
  adopt_set();
  tip_hint_ = -1;
  wall_hint_ = -1;
  have_prev_tip_ = false;
  prev_contacts_ = 0;
  prev_excessive_ = false;
  sum_abs_force_ = 0.0;
  n_metric_steps_ = 0;
  metrics_ = SessionMetrics{};
  metrics_.task = cur_->task.metrics();
  s_.metrics_box.store(metrics_);
}

// one engine step per accepted motion sample, answered at once
void HapticSession::Impl::HapticLoop::device_cycle(std::int64_t now, bool grid) noexcept {
  bool any = false;
  s_.link->poll(1e-9 * static_cast<double>(now), [&](const proto::MotionV2& m, std::uint16_t seq) {
    // catch up with a device that jumped (e.g. it moved while the link was down), per channel;
    // channel 0 from the engine's input
    if (cur_->set) {
      // an instrument set: every instrument from its own channel (docs/runtime.md)
      last_sequence_ = seq;
      bind_device_limits();
      calc_device_inputs(m);
      do_tick(now, &set_in_[static_cast<std::size_t>(driven_)], seq);
      any = true;
      return;
    }
    channel_input_[0] = cur_->state.input;
    for (int c = 0; c < m.n_channels && c < kMaxSafetyChannels; ++c) {
      const proto::ChannelMotion& mc = m.channel[static_cast<std::size_t>(c)];
      DeviceInput& prev = channel_input_[static_cast<std::size_t>(c)];
      prev = limit_input({mc.insertion, mc.rotation}, prev);
    }
    const DeviceInput in = channel_input_[0];
    last_sequence_ = seq;
    bind_device_limits();
    do_tick(now, &in, seq);
    any = true;
  });
  bind_device_limits();
  if (any) {
    // the device sets the pace; an idle tick only when it is late by half a period
    deadline_ = mono_ns() + period_ns_ + period_ns_ / 2;
  } else if (grid) {
    do_tick(now, nullptr, -1);
    deadline_ += period_ns_;
    if (mono_ns() > deadline_) {
      s_.stats.overruns.fetch_add(1, std::memory_order_relaxed);
      deadline_ = mono_ns() + period_ns_;
    }
  }
  if (s_.opt.duration > 0 && now - t_start_ >= static_cast<std::int64_t>(s_.opt.duration * 1e9))
    s_.stop_flag.store(true);
}

// virtual device: one step per deadline, driven by the trajectory or the keys
void HapticSession::Impl::HapticLoop::virtual_cycle(std::int64_t now) noexcept {
  const DeviceInput in = calc_virtual_input();
  do_tick(now, &in, -1);
  deadline_ += period_ns_;
  // an overrun: the tick ended after the next deadline; if far behind, do not burst
  const std::int64_t end = mono_ns();
  if (end > deadline_) {
    s_.stats.overruns.fetch_add(1, std::memory_order_relaxed);
    if (end - deadline_ > period_ns_) deadline_ = end;
  }
  if (tick_ >= max_ticks_) s_.stop_flag.store(true);
}

DeviceInput HapticSession::Impl::HapticLoop::calc_virtual_input() noexcept {
  if (cur_->set) {
    // an instrument set: every instrument its own trajectory, or the keys the driven one
    const int n = cur_->n_instruments();
    for (int k = 0; k < n; ++k) set_in_[static_cast<std::size_t>(k)] = cur_->state_of(k).input;
    if (run_ == RunState::kRunning) {
      if (static_cast<int>(s_.opt.trajectories.size()) == n) {
        const double t = cur_->spec.t0 + static_cast<double>(j_ + 1) * dt_;
        for (int k = 0; k < n; ++k)
          set_in_[static_cast<std::size_t>(k)] =
              s_.opt.trajectories[static_cast<std::size_t>(k)].at(t);
      } else {
        DeviceInput& in = set_in_[static_cast<std::size_t>(driven_)];
        const double dir = (keys_.push ? 1.0 : 0.0) - (keys_.pull ? 1.0 : 0.0);
        const double rot = (keys_.rotate_ccw ? 1.0 : 0.0) - (keys_.rotate_cw ? 1.0 : 0.0);
        in.insertion = std::clamp(in.insertion + dir * s_.opt.key_speed * dt_, 0.0,
                                  cur_->model_of(driven_).spec.instrument.length);
        in.rotation += rot * s_.opt.key_rotation_speed * dt_;
      }
    }
    return set_in_[static_cast<std::size_t>(driven_)];
  }
  DeviceInput in = vin_;
  if (run_ != RunState::kRunning) return in;
  if (s_.opt.trajectory) {
    in = s_.opt.trajectory->at(cur_->spec.t0 + static_cast<double>(j_ + 1) * dt_);
  } else {
    const double dir = (keys_.push ? 1.0 : 0.0) - (keys_.pull ? 1.0 : 0.0);
    const double rot = (keys_.rotate_ccw ? 1.0 : 0.0) - (keys_.rotate_cw ? 1.0 : 0.0);
    in.insertion = std::clamp(in.insertion + dir * s_.opt.key_speed * dt_, 0.0,
                              cur_->model.spec.instrument.length);
    in.rotation += rot * s_.opt.key_rotation_speed * dt_;
  }
  vin_ = in;
  return in;
}

// ---- instrument sets (docs/runtime.md "Instrument sets") ----

// a set on a one-channel device (version 1, or version 2 with one channel): the channel drives
// the driven instrument through a clutch
bool HapticSession::Impl::HapticLoop::one_channel_set() const noexcept {
  return cur_->set && s_.device_mode && safety_.channels() == 1;
}

// a new scene: the driven instrument (the innermost unless one was chosen that exists), the
// inputs held where the instruments are, the clutch open, the tips not yet found
void HapticSession::Impl::HapticLoop::adopt_set() noexcept {
  const int n = cur_->n_instruments();
  if (!driven_chosen_ || driven_ >= n) driven_ = n - 1;
  clutch_valid_ = false;
  for (int k = 0; k < kMaxSetInstruments; ++k) {
    const auto i = static_cast<std::size_t>(k);
    set_in_[i] = k < n ? cur_->state_of(k).input : DeviceInput{};
    set_tip_hint_[i] = -1;
    set_tip_sample_[i] = LumenSample{};
  }
  bind_virtual_channels();
}

// the virtual device commands one channel per instrument (within our own limits)
void HapticSession::Impl::HapticLoop::bind_virtual_channels() noexcept {
  const int n = std::min(cur_->n_instruments(), kMaxSafetyChannels);
  if (s_.device_mode || n == safety_.channels()) return;
  std::array<double, kMaxSafetyChannels> mf{}, mt{};
  mf.fill(safety_.ours().max_force);
  mt.fill(safety_.ours().max_torque);
  safety_.bind(n, mf, mt);
}

// Tab / 1 / 2 / 3: the keys (and a one-channel device, through a fresh clutch) move instrument k
void HapticSession::Impl::HapticLoop::select_instrument(int k) noexcept {
  if (!cur_->set || k < 0 || k >= cur_->n_instruments()) return;
  driven_chosen_ = true;
  if (k == driven_) return;
  driven_ = k;
  clutch_valid_ = false;
}

// every instrument's input from the device's sample: channel k drives instrument k (absolute),
// instruments without a channel hold; a one-channel device moves the driven instrument relative
// to where both were when it was chosen. Each is caught up at the input speed limits.
void HapticSession::Impl::HapticLoop::calc_device_inputs(const proto::MotionV2& m) noexcept {
  const int n = cur_->n_instruments();
  for (int k = 0; k < n; ++k) set_in_[static_cast<std::size_t>(k)] = cur_->state_of(k).input;
  if (m.n_channels <= 1) {
    const proto::ChannelMotion& mc = m.channel[0];
    DeviceInput& in = set_in_[static_cast<std::size_t>(driven_)];
    if (!clutch_valid_) {
      clutch_ = {in.insertion - mc.insertion, in.rotation - mc.rotation};
      clutch_valid_ = true;
    }
    in = limit_input({mc.insertion + clutch_.insertion, mc.rotation + clutch_.rotation}, in);
    return;
  }
  for (int k = 0; k < std::min<int>(n, m.n_channels); ++k) {
    const proto::ChannelMotion& mc = m.channel[static_cast<std::size_t>(k)];
    DeviceInput& in = set_in_[static_cast<std::size_t>(k)];
    in = limit_input({mc.insertion, mc.rotation}, in);
  }
}

// a device sample caught up with the engine's input at the input speed limits (a device that
// jumped, e.g. it moved while the link was down, is followed at that speed)
DeviceInput HapticSession::Impl::HapticLoop::limit_input(DeviceInput in,
                                                         const DeviceInput& prev) const noexcept {
  const double dmax = s_.opt.max_input_speed * dt_, rmax = s_.opt.max_input_rotation_speed * dt_;
  if (std::abs(in.insertion - prev.insertion) > dmax)
    in.insertion = prev.insertion + (in.insertion > prev.insertion ? dmax : -dmax);
  if (std::abs(in.rotation - prev.rotation) > rmax)
    in.rotation = prev.rotation + (in.rotation > prev.rotation ? rmax : -rmax);
  return in;
}

// one coaxial step of the set with this tick's inputs
HapticSession::Impl::HapticLoop::StepResult HapticSession::Impl::HapticLoop::step_set() noexcept {
  detail::SetScene& set = *cur_->set;
  const int n = set.model.size();
  std::array<double, kMaxSetInstruments> prev{};
  for (int k = 0; k < n; ++k)
    prev[static_cast<std::size_t>(k)] = set.state.s[static_cast<std::size_t>(k)].input.insertion;
  ++j_;
  step(set.model, set.state, set.workspace,
       std::span<const DeviceInput>(set_in_.data(), static_cast<std::size_t>(n)));
  StepResult r;
  r.stepped = true;
  for (int k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    r.speeds[i] = (set.state.s[i].input.insertion - prev[i]) / dt_;
  }
  r.speed = r.speeds[static_cast<std::size_t>(driven_)];
  return r;
}

// final snapshot says stopped; force ramped off is the device's job now (it has a watchdog)
void HapticSession::Impl::HapticLoop::finish() noexcept {
  snap_.run = RunState::kStopped;
  s_.snapshot_box.store(snap_);
  if (s_.device_mode) {
    proto::Force f;
    f.answered_sequence = last_sequence_;
    f.flags = proto::kForceLinkLost;  // the host goes away
    s_.link->send_force(f);           // a last zero command
    s_.link_box.store(s_.link->stats());
  }
  if (cur_ != s_.first_scene.get()) {
    // hand the live scene back for destruction off this thread
    while (s_.retired.load(std::memory_order_acquire) != nullptr) std::this_thread::yield();
    s_.retired.store(cur_, std::memory_order_release);
  }
}

// one tick: step (when given an input and running), safety, command, snapshot, record
void HapticSession::Impl::HapticLoop::do_tick(std::int64_t now, const DeviceInput* input,
                                              std::int64_t sequence) noexcept {
  const std::int64_t c0 = mono_ns();
  StepResult st;
  if (input && run_ == RunState::kRunning) {
    st = step_scene(*input);
    update_metrics();
  }
  query_tip();
  if (input && run_ == RunState::kRunning && st.stepped) update_task();
  const Command cmd = calc_command();
  send_command(now, sequence, cmd);
  publish_snapshot(st, cmd);
  record_tick(now, input, sequence, st.stepped, cmd);
  update_telemetry(now, c0);
}

HapticSession::Impl::HapticLoop::StepResult HapticSession::Impl::HapticLoop::step_scene(
    const DeviceInput& input) noexcept {
  if (cur_->set) return step_set();
  const double prev_ins = cur_->state.input.insertion;
  ++j_;
  step(cur_->model, cur_->state, cur_->workspace, input);  // t = spec.t0 + j dt (set_time)
  return {true, (cur_->state.input.insertion - prev_ins) / dt_};
}

// session metrics from the step just taken
void HapticSession::Impl::HapticLoop::update_metrics() noexcept {
  const StepReport& r = cur_->state_of(lead()).report;  // (a set: the innermost instrument)
  const double fa = std::abs(r.f_proximal);
  metrics_.procedure_time += dt_;
  if (have_prev_tip_ && all_finite(r.p_tip))
    metrics_.tip_path_length += (r.p_tip - prev_tip_).norm();
  if (all_finite(r.p_tip)) {
    prev_tip_ = r.p_tip;
    have_prev_tip_ = true;
  }
  if (std::isfinite(fa)) {
    metrics_.max_proximal_force = std::max(metrics_.max_proximal_force, fa);
    sum_abs_force_ += fa;
    ++n_metric_steps_;
    metrics_.mean_proximal_force = sum_abs_force_ / static_cast<double>(n_metric_steps_);
    if (fa > s_.opt.force_threshold) metrics_.time_above_threshold += dt_;
  }
  if (prev_contacts_ == 0 && r.contacts > 0) ++metrics_.wall_contacts;
  prev_contacts_ = r.contacts;
  const bool exc = (r.events & kEventExcessiveDeformation) != 0;
  if (exc && !prev_excessive_) ++metrics_.excessive_deformation_events;
  prev_excessive_ = exc;
}

// where the tip is on the centerline (for the snapshot and the task)
void HapticSession::Impl::HapticLoop::query_tip() noexcept {
  if (cur_->set) {
    // every instrument's tip in the vessel; the innermost one's for the task
    const auto& vessel = cur_->vessel();
    for (int k = 0; k < cur_->n_instruments() && vessel; ++k) {
      const auto i = static_cast<std::size_t>(k);
      const Vec3& pk = cur_->state_of(k).report.p_tip;
      if (!all_finite(pk)) continue;
      vessel->query_batch(std::span<const Vec3>(&pk, 1),
                          std::span<LumenSample>(&set_tip_sample_[i], 1),
                          std::span<std::int32_t>(&set_tip_hint_[i], 1));
    }
    tip_sample_ = set_tip_sample_[static_cast<std::size_t>(lead())];
    return;
  }
  const Vec3& p = cur_->state.report.p_tip;
  if (!cur_->model.spec.lumen || !all_finite(p)) return;
  cur_->model.spec.lumen->query_batch(std::span<const Vec3>(&p, 1),
                                      std::span<LumenSample>(&tip_sample_, 1),
                                      std::span<std::int32_t>(&tip_hint_, 1));
}

// the task and the procedure metrics (task.hpp) from the step just taken
void HapticSession::Impl::HapticLoop::update_task() noexcept {
  const State& st = cur_->state_of(lead());  // (a set: the innermost instrument)
  const StepReport& r = st.report;
  TaskSample ts;
  ts.dt = dt_;
  ts.insertion = st.input.insertion;
  ts.rotation = st.input.rotation;
  ts.tip = r.p_tip;
  ts.tip_branch = r.tip_branch < 0 ? -1 : tip_sample_.branch_index;
  ts.tip_arc_length = tip_sample_.arc_length;
  if (cur_->set) {
    // the vessel wall's largest force over every instrument's nodes outside the one around it
    const detail::WallForce wf = detail::calc_set_wall_force(*cur_->set);
    ts.max_wall_force = wf.force;
    ts.max_wall_force_at = wf.at;
  } else {
    std::size_t at = 0;
    const std::size_t n = std::min(cur_->state.contact.size(), cur_->state.x.size());
    for (std::size_t i = 0; i < n; ++i) {
      const double f = cur_->state.contact[i].normal_force;
      if (f > ts.max_wall_force) {
        ts.max_wall_force = f;
        at = i;
      }
    }
    if (n > 0) ts.max_wall_force_at = cur_->state.x[at];
  }
  // where on the vessel, only while above the limit (one more query then)
  if (ts.max_wall_force > cur_->task.metrics().wall_force_limit && cur_->vessel() &&
      all_finite(ts.max_wall_force_at)) {
    LumenSample ls;
    cur_->vessel()->query_batch(std::span<const Vec3>(&ts.max_wall_force_at, 1),
                                std::span<LumenSample>(&ls, 1),
                                std::span<std::int32_t>(&wall_hint_, 1));
    ts.max_wall_force_branch = ls.branch_index;
    ts.max_wall_force_arc_length = ls.arc_length;
  }
  cur_->task.update(ts);
  metrics_.task = cur_->task.metrics();
  s_.metrics_box.store(metrics_);
}

// the engine's demand per channel: the one instrument on channel 0, zero on the others
HapticSession::Impl::HapticLoop::ChannelDemand HapticSession::Impl::HapticLoop::calc_demand()
    const noexcept {
  ChannelDemand d;
  auto feedback_of = [&](int k) {
    const StepReport& r = cur_->state_of(k).report;
    double fb = r.f_fused;
    if (s_.opt.feedback == FeedbackForce::kProximal) fb = r.f_proximal;
    if (s_.opt.feedback == FeedbackForce::kHand)
      fb = calc_hand_force(r.f_proximal, r.proximal_motion_parts, cur_->model_of(k).spec.fusion);
    return fb;
  };
  if (!cur_->set) {
    d.force[0] = feedback_of(0);
    d.torque[0] = cur_->state.report.torque_proximal;
    return d;
  }
  // a set: instrument k on channel k, or the driven one on a one-channel device
  if (one_channel_set()) {
    d.force[0] = feedback_of(driven_);
    d.torque[0] = cur_->state_of(driven_).report.torque_proximal;
    return d;
  }
  for (int k = 0; k < std::min(cur_->n_instruments(), kMaxSafetyChannels); ++k) {
    d.force[static_cast<std::size_t>(k)] = feedback_of(k);
    d.torque[static_cast<std::size_t>(k)] = cur_->state_of(k).report.torque_proximal;
  }
  return d;
}

// the feedback force through the safety filter, every channel through its own
HapticSession::Impl::HapticLoop::Command HapticSession::Impl::HapticLoop::calc_command() noexcept {
  Command cmd;
  cmd.link = s_.device_mode ? s_.link->state() : LinkState::kVirtual;
  cmd.active = run_ == RunState::kRunning && (!s_.device_mode || cmd.link == LinkState::kConnected);
  const ChannelDemand d = calc_demand();
  safety_.apply(d.force, d.torque, dt_, cmd.active, cmd.channel_flags);
  cmd.flags = cmd.channel_flags[0];
  return cmd;
}

// the command to the device: answer every sample; while not connected, send the ramp until it
// is at zero and then the zero command again every heartbeat interval, so that a device that
// lost a frame or keeps its last command still ends at zero (docs/protocol.md §4)
void HapticSession::Impl::HapticLoop::send_command(std::int64_t now, std::int64_t sequence,
                                                   const Command& cmd) noexcept {
  if (!s_.device_mode) return;
  bool changed = false;
  for (int c = 0; c < safety_.channels(); ++c) {
    const auto i = static_cast<std::size_t>(c);
    changed = changed || safety_.channel(c).force() != last_sent_force_[i] ||
              safety_.channel(c).torque() != last_sent_torque_[i];
  }
  const bool refresh = s_.link->stats().handshakes > 0 && now - last_force_tx_ >= refresh_ns_;
  if (sequence < 0 && (cmd.link == LinkState::kConnected || !(changed || refresh))) return;
  // every channel's command (a version 1 device gets channel 0 in a version 1 frame)
  proto::ForceV2 f;
  f.answered_sequence = sequence >= 0 ? static_cast<std::uint16_t>(sequence) : last_sequence_;
  f.n_channels = static_cast<std::uint8_t>(safety_.channels());
  for (int c = 0; c < kMaxSafetyChannels; ++c) {
    const auto i = static_cast<std::size_t>(c);
    f.channel[i] = {safety_.channel(c).force(), safety_.channel(c).torque(), cmd.channel_flags[i]};
    last_sent_force_[i] = f.channel[i].force;
    last_sent_torque_[i] = f.channel[i].torque;
  }
  s_.link->send_force(f);
  last_force_tx_ = now;
}

// snapshot for the views
void HapticSession::Impl::HapticLoop::publish_snapshot(const StepResult& st,
                                                       const Command& cmd) noexcept {
  if (cur_->set) {
    publish_set(st);
    snap_.link = cmd.link;
    snap_.run = run_;
    snap_.frames_dropped = s_.device_mode ? s_.link->stats().frames_dropped() : 0;
    snap_.excessive_deformation_events = metrics_.excessive_deformation_events;
    snap_.telemetry.ticks = tick_ + 1;
    s_.snapshot_box.store(snap_);
    if (s_.device_mode) s_.link_box.store(s_.link->stats());
    return;
  }
  const double speed = st.speed;
  const StepReport& r = cur_->state.report;
  snap_.tick = tick_;
  snap_.scene_generation = cur_->spec.generation;
  snap_.t = cur_->state.t;
  snap_.report = r;
  snap_.insertion_speed = speed;
  snap_.tip_branch_index = tip_sample_.branch_index;
  snap_.tip_arc_length = tip_sample_.arc_length;
  snap_.weights = cur_->model.spec.fusion.w;
  snap_.force_command = safety_.channel(0).force();
  snap_.torque_command = safety_.channel(0).torque();
  snap_.link = cmd.link;
  snap_.run = run_;
  snap_.force_threshold = s_.opt.force_threshold;
  snap_.force_warning =
      std::abs(safety_.channel(0).force()) > s_.opt.force_threshold;  // what is commanded
  snap_.frames_dropped = s_.device_mode ? s_.link->stats().frames_dropped() : 0;
  snap_.excessive_deformation_events = metrics_.excessive_deformation_events;
  const int n = std::min<int>(static_cast<int>(cur_->state.x.size()), kMaxSnapshotNodes);
  snap_.n_nodes = n;
  for (int i = 0; i < n; ++i) {
    const Vec3& x = cur_->state.x[static_cast<std::size_t>(i)];
    snap_.x[static_cast<std::size_t>(i)] = {static_cast<float>(x.x()), static_cast<float>(x.y()),
                                            static_cast<float>(x.z())};
    snap_.contact_force[static_cast<std::size_t>(i)] =
        i < static_cast<int>(cur_->state.contact.size())
            ? static_cast<float>(cur_->state.contact[static_cast<std::size_t>(i)].normal_force)
            : 0.0f;
  }
  snap_.n_instruments = 1;
  snap_.driven = 0;
  InstrumentSnapshot& is = snap_.instruments[0];
  is.first_node = 0;
  is.n_nodes = n;
  is.report = r;
  is.insertion_speed = speed;
  is.force_command = snap_.force_command;
  is.torque_command = snap_.torque_command;
  is.tip_branch_index = snap_.tip_branch_index;
  is.tip_arc_length = snap_.tip_arc_length;
  is.device_normal_force = 0.0;
  snap_.telemetry.ticks = tick_ + 1;
  s_.snapshot_box.store(snap_);
  if (s_.device_mode) s_.link_box.store(s_.link->stats());
}

// a set's snapshot: every instrument, the top-level fields from the driven one
void HapticSession::Impl::HapticLoop::publish_set(const StepResult& st) noexcept {
  const detail::SetScene& set = *cur_->set;
  const int n = set.model.size();
  detail::copy_set_nodes(set, snap_);
  bool warning = false;
  for (int k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    InstrumentSnapshot& is = snap_.instruments[i];
    is.report = set.state.s[i].report;
    is.insertion_speed = st.speeds[i];
    const int c = channel_of(k);
    is.force_command = c >= 0 ? safety_.channel(c).force() : 0.0;
    is.torque_command = c >= 0 ? safety_.channel(c).torque() : 0.0;
    is.tip_branch_index = set_tip_sample_[i].branch_index;
    is.tip_arc_length = set_tip_sample_[i].arc_length;
    is.device_normal_force = set.state.device[i].f_normal;
    warning = warning || std::abs(is.force_command) > s_.opt.force_threshold;
  }
  const InstrumentSnapshot& d = snap_.instruments[static_cast<std::size_t>(driven_)];
  snap_.tick = tick_;
  snap_.scene_generation = cur_->spec.generation;
  snap_.t = set.state.s[0].t;
  snap_.report = d.report;
  snap_.insertion_speed = d.insertion_speed;
  snap_.tip_branch_index = d.tip_branch_index;
  snap_.tip_arc_length = d.tip_arc_length;
  snap_.weights = set.model.models[static_cast<std::size_t>(driven_)].spec.fusion.w;
  snap_.force_command = d.force_command;
  snap_.torque_command = d.torque_command;
  snap_.force_threshold = s_.opt.force_threshold;
  snap_.force_warning = warning;  // any instrument's command (what a hand feels)
  snap_.n_instruments = n;
  snap_.driven = driven_;
}

// the tick's record for the recorder thread
void HapticSession::Impl::HapticLoop::record_tick(std::int64_t now, const DeviceInput* input,
                                                  std::int64_t sequence, bool stepped,
                                                  const Command& cmd) noexcept {
  if (!s_.writer) return;
  TickRecord rec;
  rec.tick = tick_;
  rec.generation = cur_->spec.generation;
  rec.wall_time = 1e-9 * static_cast<double>(now - t_start_);
  rec.flags = (stepped ? kTickStepped : 0u) | (run_ == RunState::kRunning ? kTickRunning : 0u) |
              (cmd.active ? kTickSafetyActive : 0u) | (static_cast<std::uint32_t>(cmd.link) << 8) |
              (static_cast<std::uint32_t>(cmd.flags) << 16);
  rec.device_sequence = sequence >= 0 ? static_cast<std::uint32_t>(sequence) : 0xFFFFFFFFu;
  rec.insertion = input ? input->insertion : 0.0;
  rec.rotation = input ? input->rotation : 0.0;
  // (an instrument set: the driven instrument and its channel)
  rec.report = cur_->state_of(driven_).report;
  const int c = std::max(0, channel_of(driven_));
  rec.force_command = safety_.channel(c).force();
  rec.torque_command = safety_.channel(c).torque();
  rec.max_force = safety_.channel(c).limits().max_force;
  rec.max_torque = safety_.channel(c).limits().max_torque;
  if (!s_.records.push(rec)) s_.records_lost.fetch_add(1, std::memory_order_relaxed);
}

// loop telemetry: period, its error, compute time
void HapticSession::Impl::HapticLoop::update_telemetry(std::int64_t now,
                                                       std::int64_t compute_start) noexcept {
  const std::int64_t c1 = mono_ns();
  if (last_tick_ >= 0) {
    const double p = 1e-9 * static_cast<double>(now - last_tick_);
    s_.stats.period.add(p);
    s_.stats.period_error.add(std::abs(p - dt_));
  }
  s_.stats.compute.add(1e-9 * static_cast<double>(c1 - compute_start));
  s_.stats.ticks.store(tick_ + 1, std::memory_order_relaxed);
  last_tick_ = now;
  ++tick_;
}

// ---------------------------------------------------------------------------------------------
// the scene builder: builds scenes for reset/switch, frees retired ones, summarizes telemetry

void HapticSession::Impl::builder_main() {
  auto last_summary = std::chrono::steady_clock::now();
  LoopTelemetry tel;
  for (;;) {
    const bool done = haptic_done.load(std::memory_order_acquire);
    SceneRequest rq;
    while (!done && requests.pop(rq)) {
      const std::string name = rq.reset ? current_scenario : std::string(rq.name.data());
      try {
        auto sc = detail::build_scene(make_spec(name, last_generation + 1), device_name);
        ++last_generation;
        current_scenario = name;
        queue_scene_record(sc->spec.generation, sc->json);
        publish_info(sc->info);
        detail::Scene* old = incoming.exchange(sc.release(), std::memory_order_acq_rel);
        delete old;  // built but never adopted
        log(LogLevel::kInfo, (rq.reset ? "reset scene '" : "switched to scene '") + name + "'");
      } catch (const std::exception& e) {
        log(LogLevel::kError, std::string("scene '") + name + "' not loaded: " + e.what());
      }
    }
    if (detail::Scene* r = retired.exchange(nullptr, std::memory_order_acq_rel)) delete r;
    const auto now = std::chrono::steady_clock::now();
    if (done || now - last_summary > std::chrono::milliseconds(100)) {
      stats.summarize(tel);
      telemetry_box.store(tel);
      last_summary = now;
    }
    if (done) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (detail::Scene* r = retired.exchange(nullptr)) delete r;
  delete incoming.exchange(nullptr);
}

// ---------------------------------------------------------------------------------------------
// the recorder: drains the tick ring into the file

void HapticSession::Impl::write_scene_records(std::uint64_t upto) {
  std::lock_guard<std::mutex> lock(scene_records_mutex);
  for (auto it = scene_records.begin(); it != scene_records.end();) {
    if (it->first <= upto) {
      writer->add(RecordType::kScene, it->second.data(), it->second.size());
      it = scene_records.erase(it);
    } else {
      ++it;
    }
  }
}

void HapticSession::Impl::recorder_main() {
  std::uint64_t scene_upto = 0;
  auto drain = [&] {
    TickRecord r;
    int n = 0;
    while (records.pop(r)) {
      // a scene's record goes before its first tick
      if (r.generation > scene_upto) {
        write_scene_records(r.generation);
        scene_upto = r.generation;
      }
      writer->add_tick(r);
      ++n;
      if (n % 256 == 0) writer->flush();
    }
    writer->flush();
    records_written.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
  };
  try {
    while (!haptic_done.load(std::memory_order_acquire)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    drain();
  } catch (const std::exception& e) {
    log(LogLevel::kError, e.what());
  }
}

// ---------------------------------------------------------------------------------------------

std::string session_options_problem(const SessionOptions& o) {
  struct Range {
    const char* name;
    double value;
    double lo;
    bool lo_open;  // lo itself not allowed
    double hi;
    const char* unit;
  };
  const Range ranges[] = {
      {"rate", o.rate, 10.0, false, 20000.0, "Hz"},
      {"duration", o.duration, 0.0, false, 1e6, "s"},
      {"force_threshold", o.force_threshold, 0.0, false, 1e3, "N"},
      {"key_speed", o.key_speed, 0.0, false, 1.0, "m/s"},
      {"key_rotation_speed", o.key_rotation_speed, 0.0, false, 100.0, "rad/s"},
      {"spin_before_deadline", o.spin_before_deadline, 0.0, false, 0.01, "s"},
      {"telemetry_warmup", o.telemetry_warmup, 0.0, false, 1e6, "s"},
      {"watchdog", o.watchdog, 0.002, false, 2.0, "s"},
      {"max_input_speed", o.max_input_speed, 0.0, true, 10.0, "m/s"},
      {"max_input_rotation_speed", o.max_input_rotation_speed, 0.0, true, 1000.0, "rad/s"},
  };
  char b[200];
  for (const Range& r : ranges) {
    const bool ok =
        std::isfinite(r.value) && (r.lo_open ? r.value > r.lo : r.value >= r.lo) && r.value <= r.hi;
    if (ok) continue;
    std::snprintf(b, sizeof b, "session option %s = %g %s must be a finite number in %c%g, %g]",
                  r.name, r.value, r.unit, r.lo_open ? '(' : '[', r.lo, r.hi);
    return b;
  }
  if (!(o.sleep_chunk == 0.0 || (o.sleep_chunk >= 10e-6 && o.sleep_chunk <= 0.01))) {
    std::snprintf(b, sizeof b,
                  "session option sleep_chunk = %g s must be 0 (one sleep) or in [1e-05, 0.01]",
                  o.sleep_chunk);
    return b;
  }
  const int wp = static_cast<int>(o.wait_policy);
  if (wp < 0 || wp > static_cast<int>(WaitPolicy::kAdaptive)) {
    std::snprintf(b, sizeof b,
                  "session option wait_policy = %d must be sleep, sleep-spin, spin or adaptive",
                  wp);
    return b;
  }
  if (o.haptic_cpu != -1) {
    const std::vector<int> cpus = allowed_cpus();
    const std::string list = format_cpu_list(cpus);
    if (std::find(cpus.begin(), cpus.end(), o.haptic_cpu) == cpus.end()) {
      std::snprintf(b, sizeof b,
                    "session option haptic_cpu = %d must be -1 (not pinned) or a CPU this "
                    "process may use (%s)",
                    o.haptic_cpu, list.c_str());
      return b;
    }
    if (cpus.size() < 2) {
      std::snprintf(b, sizeof b,
                    "session option haptic_cpu = %d is the only CPU this process may use (%s): "
                    "the other threads could not be kept off it",
                    o.haptic_cpu, list.c_str());
      return b;
    }
  }
  // the watchdog must outlast a couple of samples
  if (o.device != "virtual" && o.watchdog < 2.0 / o.rate) {
    std::snprintf(b, sizeof b,
                  "session option watchdog = %g s must be at least two periods (%g s) at %g Hz",
                  o.watchdog, 2.0 / o.rate, o.rate);
    return b;
  }
  return safety_limits_problem(o.safety);
}

void validate_session_options(const SessionOptions& options) {
  const std::string problem = session_options_problem(options);
  if (!problem.empty()) throw std::invalid_argument(problem);
}

HapticSession::HapticSession(SessionOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.opt = std::move(options);
  validate_session_options(s.opt);
  s.initial_safety = ChannelSafety(s.opt.safety);
  if (s.opt.trajectory) validate(*s.opt.trajectory);
  for (const Trajectory& t : s.opt.trajectories) validate(t);
  for (const auto& [name, desc] : builtin_scenarios()) s.names.push_back(name);

  // the device
  s.device_mode = s.opt.device != "virtual";
  if (s.device_mode) {
    LinkConfig lc;
    lc.watchdog = s.opt.watchdog;
    lc.rate_hz = static_cast<std::uint32_t>(std::llround(s.opt.rate));
    s.link = std::make_unique<DeviceLink>(
        s.opt.open_transport ? s.opt.open_transport() : open_device_transport(s.opt.device), lc);
    s.device_name = s.link->transport().description();
  } else {
    s.device_name = "virtual";
  }

  // the first scene
  s.first_scene = detail::build_scene(s.make_spec(s.opt.scenario, 0), s.device_name);
  s.current_scenario = s.opt.scenario;
  s.publish_info(s.first_scene->info);

  // the recording: header and first scene now, so even an early kill leaves a valid file
  if (!s.opt.record_path.empty()) {
    s.writer = std::make_unique<RecordWriter>(s.opt.record_path);
    char created[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(created, sizeof created, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    nlohmann::json h;
    h["format"] = "angioforce-recording";
    h["version"] = 1;
    h["created"] = created;
    h["device"] = s.device_name;
    h["rate"] = s.opt.rate;
    h["scenario"] = s.opt.scenario;
    h["overrides"] = s.opt.overrides;
    h["weights_source"] = s.opt.weights_source;
    h["feedback"] = s.opt.feedback == FeedbackForce::kProximal ? "proximal"
                    : s.opt.feedback == FeedbackForce::kHand   ? "hand"
                                                               : "fused";
    h["force_threshold"] = s.opt.force_threshold;
    h["safety"] = {{"max_force", s.opt.safety.max_force},
                   {"max_torque", s.opt.safety.max_torque},
                   {"force_slew", s.opt.safety.force_slew},
                   {"torque_slew", s.opt.safety.torque_slew},
                   {"ramp_down_time", s.opt.safety.ramp_down_time}};
    const std::string hs = h.dump();
    s.writer->add(RecordType::kHeader, hs.data(), hs.size());
    s.writer->add(RecordType::kScene, s.first_scene->json.data(), s.first_scene->json.size());
    s.writer->flush();
  }
  s.stats.nominal_period = 1.0 / s.opt.rate;
}

HapticSession::~HapticSession() {
  stop();
  try {
    wait();
  } catch (...) {
  }
}

void HapticSession::start() {
  Impl& s = *impl_;
  if (s.started.exchange(true)) throw std::logic_error("HapticSession::start called twice");
  // process-wide real-time set-up: locked memory, the other threads off the haptic CPU (the
  // threads started here and later by this thread inherit that)
  if (s.opt.realtime && s.opt.lock_memory) {
    const bool had = process_memory_locked();
    const std::string p = lock_process_memory();
    s.memory_locked = p.empty();
    s.unlock_memory_at_end = p.empty() && !had;
    if (!p.empty()) s.log(LogLevel::kWarning, p + "; the session runs with its memory unlocked");
  }
  if (s.opt.haptic_cpu >= 0) {
    s.fence = std::make_unique<CpuFence>(s.opt.haptic_cpu);
    if (!s.fence->problem().empty())
      s.log(LogLevel::kWarning, s.fence->problem() + "; the other threads are not kept off it");
  }
  s.builder = std::thread([&s] { s.builder_main(); });
  if (s.writer) s.recorder = std::thread([&s] { s.recorder_main(); });
  s.haptic = std::thread([&s] { s.haptic_main(); });
}

void HapticSession::stop() noexcept { impl_->stop_flag.store(true); }

bool HapticSession::running() const noexcept {
  return impl_->started.load() && !impl_->haptic_done.load();
}

bool HapticSession::wait_for(double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (running()) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  wait();
  return true;
}

void HapticSession::wait() {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.join_mutex);
  if (!s.started.load() || s.joined.load()) return;
  if (s.haptic.joinable()) s.haptic.join();
  if (s.builder.joinable()) s.builder.join();
  if (s.recorder.joinable()) s.recorder.join();
  s.joined.store(true);
  s.fence.reset();  // the threads' CPUs as before
  if (s.unlock_memory_at_end) unlock_process_memory();
  // the end of the recording: metrics, telemetry, end marker; plus a sidecar JSON
  if (s.writer) {
    nlohmann::json m;
    m["metrics"] = metrics_to_json(metrics());
    m["telemetry"] = telemetry_to_json(telemetry());
    m["records_lost"] = s.records_lost.load();
    const std::string ms = m.dump();
    s.writer->add(RecordType::kMetrics, ms.data(), ms.size());
    s.writer->add(RecordType::kEnd, nullptr, 0);
    s.writer->flush();
    write_file_atomic(s.opt.record_path + ".metrics.json", m.dump(2) + "\n");
  }
}

bool HapticSession::read_snapshot(Snapshot& out) const {
  if (!impl_->snapshot_box.load(out)) return false;
  LoopTelemetry t;
  if (impl_->telemetry_box.load(t)) out.telemetry = t;
  return true;
}

std::shared_ptr<const SceneInfo> HapticSession::scene() const {
  std::lock_guard<std::mutex> lock(impl_->info_mutex);
  return impl_->info;
}

bool HapticSession::post(const UiCommand& command) { return impl_->commands.push(command); }

SessionMetrics HapticSession::metrics() const {
  SessionMetrics m;
  impl_->metrics_box.load(m);
  return m;
}

std::vector<std::string> HapticSession::scenario_names() const { return impl_->names; }

LoopTelemetry HapticSession::telemetry() const {
  LoopTelemetry t;
  impl_->stats.summarize(t);
  return t;
}

LinkStats HapticSession::link_stats() const {
  LinkStats l;
  impl_->link_box.load(l);
  return l;
}

std::uint64_t HapticSession::records_lost() const noexcept { return impl_->records_lost.load(); }
std::uint64_t HapticSession::records_written() const noexcept {
  return impl_->records_written.load();
}
bool HapticSession::realtime_granted() const noexcept { return impl_->rt_granted.load(); }
bool HapticSession::memory_locked() const noexcept { return impl_->memory_locked; }
bool HapticSession::pinned() const noexcept { return impl_->pinned.load(); }

std::string HapticSession::realtime_summary() const {
  const Impl& s = *impl_;
  std::string out = std::string("SCHED_FIFO ") + (s.rt_granted.load() ? "granted" : "not granted");
  out += s.memory_locked ? ", memory locked" : ", memory not locked";
  if (s.opt.haptic_cpu >= 0) {
    out += s.pinned.load() ? ", haptic thread on CPU " + std::to_string(s.opt.haptic_cpu)
                           : ", haptic thread not pinned";
    if (s.fence && s.fence->active()) out += " (the process's other threads kept off it)";
  }
  if (!s.device_mode) {
    out += std::string(", wait ") + wait_policy_name(s.opt.wait_policy);
    if (s.opt.wait_policy == WaitPolicy::kSleepSpin || s.opt.wait_policy == WaitPolicy::kAdaptive)
      out += " (margin " + std::to_string(std::llround(s.opt.spin_before_deadline * 1e6)) + " us" +
             (s.opt.wait_policy == WaitPolicy::kAdaptive ? " at least)" : ")");
    if (s.opt.wait_policy != WaitPolicy::kSpin)
      out += s.opt.sleep_chunk > 0
                 ? ", sleeps of at most " + std::to_string(std::llround(s.opt.sleep_chunk * 1e6)) +
                       " us"
                 : ", one sleep per tick";
  }
  return out;
}
const SessionOptions& HapticSession::options() const noexcept { return impl_->opt; }

std::string format_telemetry(const LoopTelemetry& t) {
  char b[768];
  int n = std::snprintf(
      b, sizeof b,
      "ticks %llu, overruns %llu; period p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us; "
      "|period error| p99.9 %.1f us; compute p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f "
      "us",
      static_cast<unsigned long long>(t.ticks), static_cast<unsigned long long>(t.overruns),
      t.period_p50 * 1e6, t.period_p99 * 1e6, t.period_p999 * 1e6, t.period_max * 1e6,
      t.period_error_p999 * 1e6, t.compute_p50 * 1e6, t.compute_p99 * 1e6, t.compute_p999 * 1e6,
      t.compute_max * 1e6);
  // the wait's numbers when it slept or spun (the virtual device's clock)
  if (n > 0 && n < static_cast<int>(sizeof b) && (t.wake_late_max > 0 || t.spin_margin > 0))
    std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n),
                  "; wake-up lateness p50 %.1f us, p99.9 %.1f us, max %.1f us; spin margin %.1f us",
                  t.wake_late_p50 * 1e6, t.wake_late_p999 * 1e6, t.wake_late_max * 1e6,
                  t.spin_margin * 1e6);
  return b;
}

std::string format_metrics(const SessionMetrics& m) {
  char b[1024];
  const TaskMetrics& t = m.task;
  int n = std::snprintf(
      b, sizeof b,
      "procedure time %.3f s, tip path %.4f m, proximal force max %.4f N / mean %.4f N, "
      "time above threshold %.3f s, wall contacts %llu, excessive deformations %llu; wall force "
      "above %.3g N %llu times (%.3f s, peak %.4f N), buckling %llu, prolapse %llu, hand path "
      "%.4f m, rotation %.3f rad",
      m.procedure_time, m.tip_path_length, m.max_proximal_force, m.mean_proximal_force,
      m.time_above_threshold, static_cast<unsigned long long>(m.wall_contacts),
      static_cast<unsigned long long>(m.excessive_deformation_events), t.wall_force_limit,
      static_cast<unsigned long long>(t.exceedances), t.exceedance_time, t.peak_wall_force,
      static_cast<unsigned long long>(t.buckling_events),
      static_cast<unsigned long long>(t.prolapse_events), t.insertion_path_length,
      t.total_rotation);
  // the task, when there is one: state, time to target, milestones
  if (t.state != TaskState::kNone && n > 0 && n < static_cast<int>(sizeof b)) {
    n += std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n),
                       "; task %s, time to target %.3f s, milestones", task_state_name(t.state),
                       t.time_to_target);
    for (int i = 0; i < t.n_milestones && n > 0 && n < static_cast<int>(sizeof b); ++i)
      n += std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n), " %s %.3f s",
                         t.milestones[static_cast<std::size_t>(i)].name.data(),
                         t.milestones[static_cast<std::size_t>(i)].time);
  }
  // what the training view reported of its X-ray and contrast, when it used them
  const ImagingMetrics& x = m.imaging;
  if ((x.fluoro_pulses > 0 || x.cine_frames > 0 || x.contrast_injections > 0) && n > 0 &&
      n < static_cast<int>(sizeof b))
    std::snprintf(b + n, sizeof b - static_cast<std::size_t>(n),
                  "; fluoroscopy %.1f s (%llu pulses), cine %llu frames, DAP proxy %.0f mGy cm2, "
                  "contrast %.1f mL",
                  x.fluoro_time, static_cast<unsigned long long>(x.fluoro_pulses),
                  static_cast<unsigned long long>(x.cine_frames), x.dap_proxy,
                  x.contrast_volume * 1e6);
  return b;
}

}  // namespace af
