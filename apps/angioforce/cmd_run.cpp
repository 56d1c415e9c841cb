// `angioforce run`: the haptic session with a device (virtual, serial, UDP), the recorder and,
// when built in, the training view. docs/runtime.md.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "angioforce/device/link.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/session.hpp"
#include "commands.hpp"
#if __has_include("web_ui.hpp")
#include "web_ui.hpp"
#define AF_RUN_HAS_WEB_UI 1
#endif

namespace af::cli {
namespace {

std::atomic<bool> g_interrupted{false};  // set by SIGINT/SIGTERM: the process-wide signal
extern "C" void on_signal(int) { g_interrupted.store(true); }

struct RunArgs {
  std::string device = "virtual";
  std::string scenario = "aortic-arch";
  std::vector<std::string> overrides;
  std::string weights;
  std::string record;
  double rate = 1000.0;
  double duration = 0.0;
  std::string trajectory;
  std::string listen = "127.0.0.1:8080";
  bool no_ui = false;
  double force_threshold = 0.5;
  std::string feedback = "hand";
  double max_force = 5.0;
  double max_torque = 0.05;
  double force_slew = 200.0;
  double key_speed = 0.020;
  bool no_realtime = false;
  std::string wait = "sleep-spin";
  double spin_margin_us = 100.0;
  double sleep_chunk_us = 150.0;
  int cpu = -1;
  bool no_mlock = false;
  double warmup = 0.0;
  bool paused = false;
#ifdef AF_RUN_HAS_WEB_UI
  WebUiOptions web;
#endif
};

// a numeric option outside its range: one line naming the option, its value and the range
void check_option(const char* name, double v, double lo, bool lo_open, double hi,
                  const char* unit) {
  if (std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi) return;
  char b[200];
  std::snprintf(b, sizeof b, "%s %g: must be a finite number in %c%g, %g] %s", name, v,
                lo_open ? '(' : '[', lo, hi, unit);
  throw std::invalid_argument(b);
}

// every option that reaches the device or the loop's timing, before anything is opened
void check_run_options(const RunArgs& a) {
  check_option("--max-force", a.max_force, 0.0, true, kMaxForceLimit, "N");
  check_option("--max-torque", a.max_torque, 0.0, true, kMaxTorqueLimit, "N m");
  check_option("--slew", a.force_slew, 0.0, true, kMaxForceSlewLimit, "N/s");
  check_option("--rate", a.rate, 10.0, false, 20000.0, "Hz");
  check_option("--duration", a.duration, 0.0, false, 1e6, "s");
  check_option("--force-threshold", a.force_threshold, 0.0, false, 1e3, "N");
  check_option("--key-speed", a.key_speed, 0.0, false, 1.0, "m/s");
  check_option("--warmup", a.warmup, 0.0, false, 1e6, "s");
  if (!(a.sleep_chunk_us == 0.0 || (a.sleep_chunk_us >= 10.0 && a.sleep_chunk_us <= 10000.0))) {
    char b[160];
    std::snprintf(b, sizeof b, "--sleep-chunk-us %g: must be 0 (one sleep) or in [10, 10000] us",
                  a.sleep_chunk_us);
    throw std::invalid_argument(b);
  }
  check_option("--spin-margin-us", a.spin_margin_us, 0.0, false, 10000.0, "us");
  if (!parse_wait_policy(a.wait))
    throw std::invalid_argument("--wait '" + a.wait +
                                "': must be sleep, sleep-spin, spin or adaptive");
  if (a.cpu != -1) {
    const std::vector<int> cpus = allowed_cpus();
    if (std::find(cpus.begin(), cpus.end(), a.cpu) == cpus.end())
      throw std::invalid_argument("--cpu " + std::to_string(a.cpu) +
                                  ": must be -1 (not pinned) or a CPU this process may use (" +
                                  format_cpu_list(cpus) + ")");
    if (cpus.size() < 2)
      throw std::invalid_argument("--cpu " + std::to_string(a.cpu) +
                                  ": the only CPU this process may use (" + format_cpu_list(cpus) +
                                  "); the other threads could not be kept off it");
  }
}

void run_command(RunArgs& a) {
  check_run_options(a);
  SessionOptions o;
  o.device = a.device;
  o.scenario = a.scenario;
  o.overrides = a.overrides;
  o.rate = a.rate;
  o.duration = a.duration;
  o.record_path = a.record;
  o.force_threshold = a.force_threshold;
  o.realtime = !a.no_realtime;
  o.wait_policy = *parse_wait_policy(a.wait);
  o.spin_before_deadline = a.spin_margin_us * 1e-6;
  o.sleep_chunk = a.sleep_chunk_us * 1e-6;
  o.haptic_cpu = a.cpu;
  o.lock_memory = !a.no_mlock;
  o.telemetry_warmup = a.warmup;
  o.start_paused = a.paused;
  o.key_speed = a.key_speed;
  o.safety.max_force = a.max_force;
  o.safety.max_torque = a.max_torque;
  o.safety.force_slew = a.force_slew;
  if (a.feedback == "hand")
    o.feedback = FeedbackForce::kHand;
  else if (a.feedback == "fused")
    o.feedback = FeedbackForce::kFused;
  else if (a.feedback == "proximal")
    o.feedback = FeedbackForce::kProximal;
  else
    throw std::invalid_argument("--feedback '" + a.feedback + "' must be hand, fused or proximal");
  if (!a.weights.empty()) {
    o.weights = load_weights_json(a.weights);
    o.weights_source = a.weights;
  }
  bool ui = !a.no_ui;
#ifdef AF_RUN_HAS_WEB_UI
  if (!a.web.enabled) ui = false;
  a.web.enabled = ui;
#endif
  if (!a.trajectory.empty()) {
    if (o.device != "virtual") throw std::invalid_argument("--trajectory needs --device virtual");
    // an instrument set reads one insertion and rotation column per instrument
    const Scenario sc = load_scenario(o.scenario, o.overrides);
    if (sc.coaxial_set())
      o.trajectories =
          load_set_trajectory_csv(a.trajectory, static_cast<int>(sc.instruments.size()));
    else
      o.trajectory = load_trajectory_csv(a.trajectory);
  } else if (o.device == "virtual" && !ui) {
    // nothing to steer the virtual device with: play the scenario's own trajectory
    const Scenario sc = load_scenario(o.scenario, o.overrides);
    if (sc.coaxial_set())
      o.trajectories = sc.trajectories;
    else if (sc.trajectory)
      o.trajectory = sc.trajectory;
  }
  if (o.trajectory && !ui && o.duration == 0.0)
    o.duration = o.trajectory->t.back() - o.trajectory->t.front();
  if (!o.trajectories.empty() && !ui && o.duration == 0.0) {
    double t0 = o.trajectories.front().t.front(), t1 = o.trajectories.front().t.back();
    for (const Trajectory& t : o.trajectories) {
      t0 = std::min(t0, t.t.front());
      t1 = std::max(t1, t.t.back());
    }
    o.duration = t1 - t0;
  }
  o.log = [](LogLevel l, const std::string& m) {
    if (l == LogLevel::kError)
      spdlog::error("{}", m);
    else if (l == LogLevel::kWarning)
      spdlog::warn("{}", m);
    else
      spdlog::info("{}", m);
  };

  HapticSession session(o);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  session.start();
  spdlog::info("run: scenario '{}', device {}, {} Hz{}{}", o.scenario, o.device, o.rate,
               o.duration > 0 ? fmt::format(", {} s", o.duration) : std::string(),
               o.record_path.empty() ? std::string() : ", recording to " + o.record_path);
#ifdef AF_RUN_HAS_WEB_UI
  std::unique_ptr<WebUi> web;
  if (ui) {
    web = start_web_ui(session, a.web);
    if (web) spdlog::info("training view: {}", web->url());
  }
#else
  if (ui)
    spdlog::warn("this build has no training view; running without it (--listen {} ignored)",
                 a.listen);
#endif
  if (o.device == "virtual" && !o.trajectory && o.trajectories.empty() && !ui)
    spdlog::warn("virtual device without a trajectory or a view: the instrument stays still");

  // wait for the end, with a status line every few seconds
  auto last = std::chrono::steady_clock::now();
  while (session.running()) {
    if (g_interrupted.load()) {
      spdlog::info("interrupted: stopping");
      session.stop();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (std::chrono::steady_clock::now() - last > std::chrono::seconds(5)) {
      last = std::chrono::steady_clock::now();
      Snapshot s;
      if (session.read_snapshot(s))
        spdlog::info(
            "t {:.2f} s, insertion {:.4f} m, f_fused {:.4f} N, f_proximal {:.4f} N, "
            "command {:.4f} N, contacts {}",
            s.t, s.report.insertion, s.report.f_fused, s.report.f_proximal, s.force_command,
            s.report.contacts);
    }
  }
  session.wait();
#ifdef AF_RUN_HAS_WEB_UI
  web.reset();
#endif
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  // the session report
  const LoopTelemetry t = session.telemetry();
  spdlog::info("loop: {}", format_telemetry(t));
  spdlog::info("real time: {}", session.realtime_summary());
  if (o.device != "virtual") {
    const LinkStats l = session.link_stats();
    spdlog::info(
        "link: protocol version {}, {} channel(s); {} samples accepted, {} handshakes, {} watchdog "
        "trips, {} frames dropped "
        "(crc {}, version {}, length {}, type {}, payload {}, out of range {}), "
        "{} garbage bytes, {} sequence gaps, {} repeated and {} stale sequence numbers, "
        "{} repeated samples dropped, {} hellos ({} acknowledged), {} forces sent",
        static_cast<unsigned>(l.version), static_cast<unsigned>(l.channels), l.motion_accepted,
        l.handshakes, l.watchdog_trips, l.frames_dropped(), l.decoder.bad_crc,
        l.decoder.bad_version, l.decoder.bad_length, l.decoder.unknown_type, l.bad_payload,
        l.out_of_range, l.decoder.bytes_skipped, l.sequence_gaps, l.sequence_repeats,
        l.sequence_stale, l.motion_repeated, l.hellos, l.hello_acks, l.forces_sent);
    if (l.last_reject) spdlog::info("link: last rejected frame: {}", l.last_reject);
  }
  spdlog::info("metrics: {}", format_metrics(session.metrics()));
  if (!o.record_path.empty()) {
    spdlog::info("recording: {} ticks written to {} ({} lost), metrics in {}.metrics.json",
                 session.records_written(), o.record_path, session.records_lost(), o.record_path);
    if (session.records_lost() > 0) exit_code() = 3;
  }
}

}  // namespace

void register_run(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "run the real-time haptic session (the main job)");
  cmd->add_option("--device", a->device,
                  "virtual | serial:<path>[@baud] (921600 default) | udp:<host>:<port>")
      ->capture_default_str();
  cmd->add_option("--scenario", a->scenario, "built-in scenario name or scenario JSON path")
      ->capture_default_str();
  cmd->add_option("--set", a->overrides, "override a scenario value: key.path=value (repeatable)");
  cmd->add_option("--weights", a->weights, "fusion weights.json from `angioforce calibrate`");
  cmd->add_option("--record", a->record, "record every tick to this .afrec file");
  cmd->add_option("--rate", a->rate, "haptic rate [Hz] (10..20000)")->capture_default_str();
  cmd->add_option("--duration", a->duration, "stop after this many seconds (0: until stopped)");
  cmd->add_option("--trajectory", a->trajectory,
                  "CSV t,insertion,rotation driving the virtual device");
#ifdef AF_RUN_HAS_WEB_UI
  add_web_ui_options(*cmd, a->web);
#else
  cmd->add_option("--listen", a->listen, "training view address (not in this build)");
#endif
  cmd->add_flag("--no-ui", a->no_ui, "do not start the training view");
  cmd->add_option("--force-threshold", a->force_threshold,
                  "warning threshold on |force commanded| [N]")
      ->capture_default_str();
  cmd->add_option(
         "--feedback", a->feedback,
         "force commanded to the device: hand (f_proximal with the calibrated component gains on "
         "its motion shares; docs/physics.md §7) | fused (the paper's F_z) | proximal")
      ->capture_default_str();
  cmd->add_option("--max-force", a->max_force,
                  "safety clamp on the axial force [N], (0, 100]; the device's declared maximum "
                  "binds too")
      ->capture_default_str();
  cmd->add_option("--max-torque", a->max_torque,
                  "safety clamp on the torque [N m], (0, 10]; the device's declared maximum "
                  "binds too")
      ->capture_default_str();
  cmd->add_option("--slew", a->force_slew, "safety slew-rate limit of the force [N/s], (0, 1e7]")
      ->capture_default_str();
  cmd->add_option("--key-speed", a->key_speed, "virtual device push/pull speed [m/s]")
      ->capture_default_str();
  cmd->add_flag("--no-realtime", a->no_realtime, "do not ask for SCHED_FIFO");
  cmd->add_option("--wait", a->wait,
                  "how the haptic thread waits for each tick (virtual device): sleep | sleep-spin "
                  "(sleep, then spin the last --spin-margin-us) | spin (whole period; only for a "
                  "core nothing else runs on) | adaptive (the margin follows the measured "
                  "wake-up lateness); docs/runtime.md \"Real time\"")
      ->capture_default_str();
  cmd->add_option("--spin-margin-us", a->spin_margin_us,
                  "spin margin of sleep-spin, smallest margin of adaptive [us], [0, 10000]; at "
                  "most a quarter of the period (half: adaptive) is spun")
      ->capture_default_str();
  cmd->add_option("--sleep-chunk-us", a->sleep_chunk_us,
                  "sleep in pieces of at most this long, so that the CPU is never idle longer "
                  "(a virtual machine's CPU wakes late from longer idles) [us], 0 (one sleep) or "
                  "[10, 10000]")
      ->capture_default_str();
  cmd->add_option("--cpu", a->cpu,
                  "pin the haptic thread to this CPU and keep the process's other threads off "
                  "it (-1: not pinned)")
      ->capture_default_str();
  cmd->add_flag("--no-mlock", a->no_mlock, "do not lock the process's memory (mlockall)");
  cmd->add_option("--warmup", a->warmup,
                  "the loop report leaves out the first this many seconds (a view's page "
                  "loading) [s]")
      ->capture_default_str();
  cmd->add_flag("--paused", a->paused, "start paused (the view's start button runs it)");
  cmd->callback([a] { run_command(*a); });
}

}  // namespace af::cli
