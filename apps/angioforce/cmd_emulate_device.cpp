// `angioforce emulate-device`: a master device in software (docs/protocol.md).
#include <atomic>
#include <csignal>
#include <cstdio>
#include <stdexcept>

#include "angioforce/device/emulator.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/output/output_file.hpp"
#include "commands.hpp"

namespace af::cli {
namespace {

std::atomic<bool> g_stop{false};  // set by SIGINT/SIGTERM
extern "C" void on_emu_signal(int) { g_stop.store(true); }

struct EmuArgs {
  std::string port = "pty";
  std::string trajectory;
  std::string log;
  std::string faults;
  double rate = 1000.0;
  double speed = 0.01;
  double duration = 5.0;
  double max_force = 10.0;
  double max_torque = 0.1;
  double tail = 0.2;
  int protocol = 1;
  int channels = 1;
};

void emulate(const EmuArgs& a) {
  if (!a.log.empty()) (void)plan_output(a.log);  // before the session, not after it
  EmulatorOptions o;
  o.rate = a.rate;
  o.tail = a.tail;
  o.caps.max_force = a.max_force;
  o.caps.max_torque = a.max_torque;
  o.version = a.protocol;
  o.channels = a.channels;
  for (auto& k : o.channel_caps) {
    k.max_force = a.max_force;
    k.max_torque = a.max_torque;
  }
  o.faults = parse_faults(a.faults);
  if (!a.trajectory.empty())
    o.trajectory = load_trajectory_csv(a.trajectory);
  else
    o.trajectory = make_constant_speed(a.speed, a.duration);

  // the port: our own pseudo-terminal, an existing tty, or UDP
  std::unique_ptr<Transport> port;
  if (a.port == "pty") {
    std::string slave;
    port = open_pty_master(slave);
    std::printf("%s\n", slave.c_str());  // stdout: just the path, for scripts
    std::fflush(stdout);
    // stderr: stdout carries only the path
    std::fprintf(stderr, "emulated device on %s: run `angioforce run --device serial:%s`\n",
                 slave.c_str(), slave.c_str());
  } else if (a.port.rfind("udp:", 0) == 0) {
    const std::string rest = a.port.substr(4);
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos)
      throw std::invalid_argument("--port '" + a.port + "': expected udp:<host>:<port>");
    port = open_udp_server(rest.substr(0, colon), std::stoi(rest.substr(colon + 1)));
    std::fprintf(stderr, "emulated device on %s: run `angioforce run --device %s`\n",
                 a.port.c_str(), a.port.c_str());
  } else {
    port = open_serial(a.port);
  }

  DeviceEmulator emu(std::move(port), o);
  std::signal(SIGINT, on_emu_signal);
  std::signal(SIGTERM, on_emu_signal);
  const bool ok = emu.run(&g_stop);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  const EmulatorStats& s = emu.stats();
  if (!a.log.empty()) write_force_log_csv(a.log, emu.force_log());
  std::fprintf(stderr,
               "emulator: protocol version %u%s, %llu samples sent, %llu faulted on purpose, %llu "
               "handshakes, %llu force commands received, %llu need-hello, %llu frames from the "
               "host dropped\n",
               static_cast<unsigned>(s.version), s.fell_back ? " (fell back from 2)" : "",
               static_cast<unsigned long long>(s.samples_sent),
               static_cast<unsigned long long>(s.samples_faulted),
               static_cast<unsigned long long>(s.handshakes),
               static_cast<unsigned long long>(s.forces_received),
               static_cast<unsigned long long>(s.need_hello),
               static_cast<unsigned long long>(s.decoder.frames_dropped()));
  if (!ok) throw std::runtime_error("no host answered the device's hello on " + a.port);
}

}  // namespace

void register_emulate_device(CLI::App& app) {
  auto a = std::make_shared<EmuArgs>();
  CLI::App* cmd = app.add_subcommand(
      "emulate-device", "play a trajectory as a master device would (protocol, handshake, faults)");
  cmd->add_option("--port", a->port, "pty (create a pseudo-terminal) | /dev/pts/N | udp:host:port")
      ->capture_default_str();
  cmd->add_option("--trajectory", a->trajectory,
                  "CSV t,insertion,rotation (default: constant push at --speed for --duration)");
  cmd->add_option("--log", a->log, "write the received force commands to this CSV");
  cmd->add_option("--fault", a->faults,
                  "faults at playback times: stop@2.0,resume@2.5,garbage@3.0,drop@3.2:10,"
                  "crc@t,version@t,truncate@t,range@t,hellospam@t:ms,repeatseq@t,channels@t:n");
  cmd->add_option("--rate", a->rate, "motion sample rate [Hz]")->capture_default_str();
  cmd->add_option("--speed", a->speed, "[m/s] push speed without --trajectory")
      ->capture_default_str();
  cmd->add_option("--duration", a->duration, "[s] without --trajectory")->capture_default_str();
  cmd->add_option("--max-force", a->max_force, "declared max force [N]")->capture_default_str();
  cmd->add_option("--max-torque", a->max_torque, "declared max torque [N m]")
      ->capture_default_str();
  cmd->add_option("--tail", a->tail, "[s] to keep listening after the last sample")
      ->capture_default_str();
  cmd->add_option("--protocol", a->protocol,
                  "protocol version of the hello: 1, or 2 (N channels; falls back to 1 against a "
                  "version 1 host)")
      ->capture_default_str();
  cmd->add_option("--channels", a->channels,
                  "instrument channels, 1..3 (version 2; channel 0 plays the trajectory, the "
                  "others hold still)")
      ->capture_default_str();
  cmd->callback([a] { emulate(*a); });
}

}  // namespace af::cli
