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
#include "angioforce/output/output_file.hpp"
#include "angioforce/runtime/lockfree.hpp"
#include "angioforce/runtime/recording.hpp"
#include "angioforce/runtime/rt_thread.hpp"
#include "angioforce/runtime/telemetry.hpp"
#include "scene.hpp"

namespace af {
namespace {

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}

// scene requests from the haptic thread to the scene builder
struct SceneRequest {
  bool reset = true;  // true: rebuild the current scenario; false: switch
  std::array<char, 128> name{};
};

nlohmann::json metrics_to_json(const SessionMetrics& m) {
  return {{"procedure_time_s", m.procedure_time},
          {"tip_path_length_m", m.tip_path_length},
          {"max_proximal_force_N", m.max_proximal_force},
          {"mean_proximal_force_N", m.mean_proximal_force},
          {"time_above_threshold_s", m.time_above_threshold},
          {"wall_contacts", m.wall_contacts},
          {"excessive_deformation_events", m.excessive_deformation_events}};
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
  SafetyFilter initial_safety;        // built from opt.safety by the constructor (validates)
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
    if (!device_mode && opt.trajectory) {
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

  void setup_haptic_thread() noexcept;
  void haptic_main() noexcept;
  void builder_main();
  void recorder_main();
  void write_scene_records(std::uint64_t upto);
};

// ---------------------------------------------------------------------------------------------
// the haptic thread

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

  const double dt = 1.0 / opt.rate;
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / opt.rate));
  DeadlineWaiter waiter(opt.wait_policy,
                        static_cast<std::int64_t>(std::llround(opt.spin_before_deadline * 1e9)),
                        period_ns, static_cast<std::int64_t>(std::llround(opt.sleep_chunk * 1e9)));
  const std::uint64_t max_ticks =
      opt.duration > 0 && !device_mode
          ? static_cast<std::uint64_t>(std::llround(opt.duration * opt.rate))
          : ~0ull;
  const std::int64_t t_start = mono_ns();
  std::int64_t deadline = t_start;
  std::int64_t last_tick = -1;
  std::uint64_t tick = 0;
  const auto warmup_ticks =
      static_cast<std::uint64_t>(std::llround(opt.telemetry_warmup * opt.rate));

  detail::Scene* cur = first_scene.get();
  RunState run = opt.start_paused ? RunState::kPaused : RunState::kRunning;
  UiCommand keys{UiCommand::Type::kKeys};
  SafetyFilter safety = initial_safety;  // (validated by the constructor)
  std::uint64_t caps_seen = 0;
  std::uint16_t last_sequence = 0;
  double last_sent_force = 0.0, last_sent_torque = 0.0;
  std::int64_t last_force_tx = 0;  // [ns] when the last force frame went out
  const std::int64_t refresh_ns =
      device_mode ? static_cast<std::int64_t>(link->config().heartbeat_interval * 1e9) : 0;
  // the device's declared maxima bind from the first sample after each hello on
  auto bind_device_limits = [&]() noexcept {
    if (link->caps_generation() == caps_seen) return;
    caps_seen = link->caps_generation();
    safety.set_limits(combine_limits(opt.safety, link->caps().max_force, link->caps().max_torque));
  };

  // per-scene state
  std::int64_t j = 0;  // steps in this scene
  DeviceInput vin = cur->state.input;
  std::int32_t tip_hint = -1;
  LumenSample tip_sample;
  bool have_prev_tip = false;
  Vec3 prev_tip = Vec3::Zero();
  int prev_contacts = 0;
  bool prev_excessive = false;
  double sum_abs_force = 0.0;
  std::uint64_t n_metric_steps = 0;
  SessionMetrics metrics;
  metrics_box.store(metrics);
  Snapshot snap;

  auto adopt_scene = [&]() noexcept {
    detail::Scene* s = incoming.load(std::memory_order_acquire);
    if (!s || retired.load(std::memory_order_acquire) != nullptr) return;
    if (!incoming.compare_exchange_strong(s, nullptr, std::memory_order_acq_rel)) return;
    detail::Scene* old = cur;
    cur = s;
    // the first scene belongs to Impl; others go back to the builder thread to be freed
    if (old != first_scene.get()) retired.store(old, std::memory_order_release);
    j = 0;
    vin = cur->state.input;
    tip_hint = -1;
    have_prev_tip = false;
    prev_contacts = 0;
    prev_excessive = false;
    sum_abs_force = 0.0;
    n_metric_steps = 0;
    metrics = SessionMetrics{};
  };

  // one tick: step (when given an input and running), safety, command, snapshot, record
  auto do_tick = [&](std::int64_t now, const DeviceInput* input, std::int64_t sequence) noexcept {
    const std::int64_t c0 = mono_ns();
    bool stepped = false;
    double speed = 0.0;
    if (input && run == RunState::kRunning) {
      const double prev_ins = cur->state.input.insertion;
      ++j;
      const double t = cur->spec.t0 + static_cast<double>(j) * dt;
      step(cur->model, cur->state, cur->workspace, *input);
      cur->state.t = t;  // no drift from summing dt (as af::simulate)
      cur->state.report.t = t;
      stepped = true;
      speed = (cur->state.input.insertion - prev_ins) / dt;
      // session metrics
      const StepReport& r = cur->state.report;
      const double fa = std::abs(r.f_proximal);
      metrics.procedure_time += dt;
      if (have_prev_tip && all_finite(r.p_tip))
        metrics.tip_path_length += (r.p_tip - prev_tip).norm();
      if (all_finite(r.p_tip)) {
        prev_tip = r.p_tip;
        have_prev_tip = true;
      }
      if (std::isfinite(fa)) {
        metrics.max_proximal_force = std::max(metrics.max_proximal_force, fa);
        sum_abs_force += fa;
        ++n_metric_steps;
        metrics.mean_proximal_force = sum_abs_force / static_cast<double>(n_metric_steps);
        if (fa > opt.force_threshold) metrics.time_above_threshold += dt;
      }
      if (prev_contacts == 0 && r.contacts > 0) ++metrics.wall_contacts;
      prev_contacts = r.contacts;
      const bool exc = (r.events & kEventExcessiveDeformation) != 0;
      if (exc && !prev_excessive) ++metrics.excessive_deformation_events;
      prev_excessive = exc;
      metrics_box.store(metrics);
    }
    // safety, then the command to the device
    const LinkState ls = device_mode ? link->state() : LinkState::kVirtual;
    const bool active = run == RunState::kRunning && (!device_mode || ls == LinkState::kConnected);
    const StepReport& r = cur->state.report;
    double fb = r.f_fused;
    if (opt.feedback == FeedbackForce::kProximal) fb = r.f_proximal;
    if (opt.feedback == FeedbackForce::kHand)
      fb = calc_hand_force(r.f_proximal, r.proximal_motion_parts, cur->model.spec.fusion);
    const std::uint8_t sflags = safety.apply(fb, r.torque_proximal, dt, active);
    if (device_mode) {
      // answer every sample; while not connected, send the ramp until it is at zero and then
      // the zero command again every heartbeat interval, so that a device that lost a frame
      // or keeps its last command still ends at zero (docs/protocol.md §4)
      const bool changed = safety.force() != last_sent_force || safety.torque() != last_sent_torque;
      const bool refresh = link->stats().handshakes > 0 && now - last_force_tx >= refresh_ns;
      if (sequence >= 0 || (ls != LinkState::kConnected && (changed || refresh))) {
        proto::Force f;
        f.answered_sequence = sequence >= 0 ? static_cast<std::uint16_t>(sequence) : last_sequence;
        f.force = safety.force();
        f.torque = safety.torque();
        f.flags = sflags;
        link->send_force(f);
        last_sent_force = f.force;
        last_sent_torque = f.torque;
        last_force_tx = now;
      }
    }
    // snapshot for the views
    snap.tick = tick;
    snap.scene_generation = cur->spec.generation;
    snap.t = cur->state.t;
    snap.report = r;
    snap.insertion_speed = speed;
    if (cur->model.spec.lumen && all_finite(r.p_tip)) {
      cur->model.spec.lumen->query_batch(std::span<const Vec3>(&r.p_tip, 1),
                                         std::span<LumenSample>(&tip_sample, 1),
                                         std::span<std::int32_t>(&tip_hint, 1));
      snap.tip_branch_index = tip_sample.branch_index;
      snap.tip_arc_length = tip_sample.arc_length;
    }
    snap.weights = cur->model.spec.fusion.w;
    snap.force_command = safety.force();
    snap.torque_command = safety.torque();
    snap.link = ls;
    snap.run = run;
    snap.force_threshold = opt.force_threshold;
    snap.force_warning = std::abs(safety.force()) > opt.force_threshold;  // what is commanded
    snap.frames_dropped = device_mode ? link->stats().frames_dropped() : 0;
    snap.excessive_deformation_events = metrics.excessive_deformation_events;
    const int n = std::min<int>(static_cast<int>(cur->state.x.size()), kMaxSnapshotNodes);
    snap.n_nodes = n;
    for (int i = 0; i < n; ++i) {
      const Vec3& x = cur->state.x[static_cast<std::size_t>(i)];
      snap.x[static_cast<std::size_t>(i)] = {static_cast<float>(x.x()), static_cast<float>(x.y()),
                                             static_cast<float>(x.z())};
      snap.contact_force[static_cast<std::size_t>(i)] =
          i < static_cast<int>(cur->state.contact.size())
              ? static_cast<float>(cur->state.contact[static_cast<std::size_t>(i)].normal_force)
              : 0.0f;
    }
    snap.telemetry.ticks = tick + 1;
    snapshot_box.store(snap);
    if (device_mode) link_box.store(link->stats());
    // record
    if (writer) {
      TickRecord rec;
      rec.tick = tick;
      rec.generation = cur->spec.generation;
      rec.wall_time = 1e-9 * static_cast<double>(now - t_start);
      rec.flags = (stepped ? kTickStepped : 0u) | (run == RunState::kRunning ? kTickRunning : 0u) |
                  (active ? kTickSafetyActive : 0u) | (static_cast<std::uint32_t>(ls) << 8) |
                  (static_cast<std::uint32_t>(sflags) << 16);
      rec.device_sequence = sequence >= 0 ? static_cast<std::uint32_t>(sequence) : 0xFFFFFFFFu;
      rec.insertion = input ? input->insertion : 0.0;
      rec.rotation = input ? input->rotation : 0.0;
      rec.report = r;
      rec.force_command = safety.force();
      rec.torque_command = safety.torque();
      rec.max_force = safety.limits().max_force;
      rec.max_torque = safety.limits().max_torque;
      if (!records.push(rec)) records_lost.fetch_add(1, std::memory_order_relaxed);
    }
    // telemetry
    const std::int64_t c1 = mono_ns();
    if (last_tick >= 0) {
      const double p = 1e-9 * static_cast<double>(now - last_tick);
      stats.period.add(p);
      stats.period_error.add(std::abs(p - dt));
    }
    stats.compute.add(1e-9 * static_cast<double>(c1 - c0));
    stats.ticks.store(tick + 1, std::memory_order_relaxed);
    last_tick = now;
    ++tick;
  };

  while (!stop_flag.load(std::memory_order_relaxed)) {
    if (warmup_ticks > 0 && tick == warmup_ticks && last_tick >= 0) {
      // statistics from here on; the next period is not measured (this took ~100 us of it)
      stats.restart_timing();
      last_tick = -1;
    }
    // wait for the deadline (or, with a device, for bytes from it)
    if (device_mode) {
      const std::int64_t left = deadline - mono_ns();
      if (left > 0) {
        pollfd p{link->poll_fd(), POLLIN, 0};
        const timespec ts = to_timespec(left);
        ppoll(&p, p.fd >= 0 ? 1 : 0, &ts, nullptr);
      }
    } else {
      // the wait policy (rt_thread.hpp): with a spin margin, the timer's wake-up latency lands
      // in the spin instead of in the period
      const std::int64_t late = waiter.wait_until(deadline, stop_flag);
      if (late >= 0) stats.wake_late.add(1e-9 * static_cast<double>(late));
      stats.spin_margin_ns.store(waiter.margin_ns(), std::memory_order_relaxed);
    }
    const std::int64_t now = mono_ns();
    const bool grid = now >= deadline;

    // commands from the views
    UiCommand c;
    while (commands.pop(c)) {
      switch (c.type) {
        case UiCommand::Type::kStart:
          run = RunState::kRunning;
          break;
        case UiCommand::Type::kPause:
          run = RunState::kPaused;
          break;
        case UiCommand::Type::kStop:
          stop_flag.store(true);
          break;
        case UiCommand::Type::kKeys:
          keys = c;
          break;
        case UiCommand::Type::kReset:
        case UiCommand::Type::kScenario: {
          SceneRequest rq;
          rq.reset = c.type == UiCommand::Type::kReset;
          rq.name = c.scenario;
          rq.name.back() = '\0';
          requests.push(rq);  // full: dropped, the view may ask again
          break;
        }
      }
    }
    adopt_scene();

    if (device_mode) {
      // one engine step per accepted motion sample, answered at once
      bool any = false;
      link->poll(1e-9 * static_cast<double>(now), [&](const proto::Motion& m, std::uint16_t seq) {
        // catch up with a device that jumped (e.g. it moved while the link was down)
        DeviceInput in{m.insertion, m.rotation};
        const DeviceInput& prev = cur->state.input;
        const double dmax = opt.max_input_speed * dt, rmax = opt.max_input_rotation_speed * dt;
        if (std::abs(in.insertion - prev.insertion) > dmax)
          in.insertion = prev.insertion + (in.insertion > prev.insertion ? dmax : -dmax);
        if (std::abs(in.rotation - prev.rotation) > rmax)
          in.rotation = prev.rotation + (in.rotation > prev.rotation ? rmax : -rmax);
        last_sequence = seq;
        bind_device_limits();
        do_tick(now, &in, seq);
        any = true;
      });
      bind_device_limits();
      if (any) {
        // the device sets the pace; an idle tick only when it is late by half a period
        deadline = mono_ns() + period_ns + period_ns / 2;
      } else if (grid) {
        do_tick(now, nullptr, -1);
        deadline += period_ns;
        if (mono_ns() > deadline) {
          stats.overruns.fetch_add(1, std::memory_order_relaxed);
          deadline = mono_ns() + period_ns;
        }
      }
      if (opt.duration > 0 && now - t_start >= static_cast<std::int64_t>(opt.duration * 1e9))
        stop_flag.store(true);
    } else if (grid) {
      // virtual device: trajectory or keys
      DeviceInput in = vin;
      if (run == RunState::kRunning) {
        if (opt.trajectory) {
          in = opt.trajectory->at(cur->spec.t0 + static_cast<double>(j + 1) * dt);
        } else {
          const double dir = (keys.push ? 1.0 : 0.0) - (keys.pull ? 1.0 : 0.0);
          const double rot = (keys.rotate_ccw ? 1.0 : 0.0) - (keys.rotate_cw ? 1.0 : 0.0);
          in.insertion = std::clamp(in.insertion + dir * opt.key_speed * dt, 0.0,
                                    cur->model.spec.instrument.length);
          in.rotation += rot * opt.key_rotation_speed * dt;
        }
        vin = in;
      }
      do_tick(now, &in, -1);
      deadline += period_ns;
      // an overrun: the tick ended after the next deadline; if far behind, do not burst
      const std::int64_t end = mono_ns();
      if (end > deadline) {
        stats.overruns.fetch_add(1, std::memory_order_relaxed);
        if (end - deadline > period_ns) deadline = end;
      }
      if (tick >= max_ticks) stop_flag.store(true);
    }
  }

  // final snapshot says stopped; force ramped off is the device's job now (it has a watchdog)
  snap.run = RunState::kStopped;
  snapshot_box.store(snap);
  if (device_mode) {
    proto::Force f;
    f.answered_sequence = last_sequence;
    f.flags = proto::kForceLinkLost;  // the host goes away
    link->send_force(f);              // a last zero command
    link_box.store(link->stats());
  }
  if (cur != first_scene.get()) {
    // hand the live scene back for destruction off this thread
    while (retired.load(std::memory_order_acquire) != nullptr) std::this_thread::yield();
    retired.store(cur, std::memory_order_release);
  }
  if (opt.haptic_thread_hook) opt.haptic_thread_hook(false);
  haptic_done.store(true, std::memory_order_release);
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
  s.initial_safety = SafetyFilter(s.opt.safety);
  if (s.opt.trajectory) validate(*s.opt.trajectory);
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
  char b[512];
  std::snprintf(b, sizeof b,
                "procedure time %.3f s, tip path %.4f m, proximal force max %.4f N / mean %.4f N, "
                "time above threshold %.3f s, wall contacts %llu, excessive deformations %llu",
                m.procedure_time, m.tip_path_length, m.max_proximal_force, m.mean_proximal_force,
                m.time_above_threshold, static_cast<unsigned long long>(m.wall_contacts),
                static_cast<unsigned long long>(m.excessive_deformation_events));
  return b;
}

}  // namespace af
