// The device emulator: a firmware-like loop over any transport.
#include "angioforce/device/emulator.hpp"

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "angioforce/output/output_file.hpp"

namespace af {
namespace {

double mono_now() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// waits until `deadline` [s, CLOCK_MONOTONIC] or until `fd` is readable
void wait_until(int fd, double deadline) noexcept {
  const double dt = deadline - mono_now();
  if (dt <= 0) return;
  timespec ts;
  ts.tv_sec = static_cast<time_t>(dt);
  ts.tv_nsec = static_cast<long>((dt - static_cast<double>(ts.tv_sec)) * 1e9);
  if (fd >= 0) {
    pollfd p{fd, POLLIN, 0};
    ppoll(&p, 1, &ts, nullptr);
  } else {
    nanosleep(&ts, nullptr);
  }
}

struct FaultName {
  const char* name;
  EmulatorFault::Kind kind;
};
constexpr FaultName kFaultNames[] = {
    {"stop", EmulatorFault::Kind::kStop},
    {"resume", EmulatorFault::Kind::kResume},
    {"garbage", EmulatorFault::Kind::kGarbage},
    {"drop", EmulatorFault::Kind::kDrop},
    {"crc", EmulatorFault::Kind::kBadCrc},
    {"version", EmulatorFault::Kind::kBadVersion},
    {"truncate", EmulatorFault::Kind::kTruncate},
    {"range", EmulatorFault::Kind::kOutOfRange},
    {"hellospam", EmulatorFault::Kind::kHelloSpam},
    {"repeatseq", EmulatorFault::Kind::kRepeatSequence},
};

}  // namespace

std::vector<EmulatorFault> parse_faults(const std::string& spec) {
  std::vector<EmulatorFault> out;
  std::size_t start = 0;
  while (start <= spec.size() && !spec.empty()) {
    const std::size_t comma = std::min(spec.find(',', start), spec.size());
    const std::string item = spec.substr(start, comma - start);
    start = comma + 1;
    const auto bad = [&](const std::string& why) {
      return std::invalid_argument("--fault item '" + item + "': " + why +
                                   " (expected kind@seconds[:count], kinds: stop resume garbage "
                                   "drop crc version truncate range hellospam repeatseq)");
    };
    const auto at = item.find('@');
    if (at == std::string::npos) throw bad("missing '@'");
    EmulatorFault f;
    const std::string name = item.substr(0, at);
    bool found = false;
    for (const auto& fn : kFaultNames)
      if (name == fn.name) {
        f.kind = fn.kind;
        found = true;
      }
    if (!found) throw bad("unknown kind '" + name + "'");
    std::string rest = item.substr(at + 1);
    const auto colon = rest.find(':');
    try {
      std::size_t used = 0;
      f.t = std::stod(rest.substr(0, colon), &used);
      if (used != rest.substr(0, colon).size()) throw bad("bad time");
      if (colon != std::string::npos) {
        f.count = std::stoi(rest.substr(colon + 1), &used);
        if (used != rest.substr(colon + 1).size()) throw bad("bad count");
      }
    } catch (const std::invalid_argument&) {
      throw bad("bad number");
    } catch (const std::out_of_range&) {
      throw bad("number out of range");
    }
    if (!std::isfinite(f.t) || f.t < 0) throw bad("time must be >= 0");
    if (f.count < 1) throw bad("count must be >= 1");
    out.push_back(f);
    if (comma >= spec.size()) break;
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const EmulatorFault& a, const EmulatorFault& b) { return a.t < b.t; });
  return out;
}

proto::Hello default_emulator_caps() {
  proto::Hello h;
  std::snprintf(h.name.data(), h.name.size(), "angioforce-emulator");
  h.dof = 2;
  h.max_force = 10.0;
  h.max_torque = 0.1;
  h.insertion_resolution = 1.0e-6;
  h.rotation_resolution = 1.0e-4;
  h.insertion_min = -0.01;
  h.insertion_max = 2.0;
  h.rotation_min = -1000.0;
  h.rotation_max = 1000.0;
  return h;
}

DeviceEmulator::DeviceEmulator(std::unique_ptr<Transport> port, EmulatorOptions options)
    : port_(std::move(port)), opt_(std::move(options)) {
  validate(opt_.trajectory);
  if (!(opt_.rate > 0 && opt_.rate <= 100000))
    throw std::invalid_argument("emulator rate " + std::to_string(opt_.rate) +
                                " Hz must be in (0, 100000]");
}

bool DeviceEmulator::run(const std::atomic<bool>* stop) {
  const double period = 1.0 / opt_.rate;
  const double t_first = opt_.trajectory.t.front();
  const std::int64_t n_samples =
      std::max<std::int64_t>(1, std::llround((opt_.trajectory.t.back() - t_first) * opt_.rate));
  samples_.reserve(static_cast<std::size_t>(n_samples));
  log_.reserve(static_cast<std::size_t>(n_samples) + 1024);

  // per-sequence bookkeeping to attribute force commands to samples and measure latency
  std::vector<double> sent_time(65536, std::numeric_limits<double>::quiet_NaN());
  std::vector<std::int64_t> sent_index(65536, -1);

  proto::FrameDecoder decoder;
  std::uint16_t seq = 0;
  bool connected = false, playing = false, stopped = false;
  std::int64_t j = 0;  // playback tick
  std::size_t next_fault = 0;
  int drop = 0, bad_crc = 0, bad_version = 0, truncate = 0, out_of_range = 0;
  int spam_ms = 0;  // > 0: hello spam instead of motion, every spam_ms ms
  bool repeat_sequence = false;
  double last_spam = -1e9;
  std::uint32_t lcg = 12345u;  // deterministic garbage
  const double t0 = mono_now();
  double next_tick = t0, last_hello = -1e9, end_time = -1.0;
  std::uint8_t frame[proto::kMaxFrame];

  auto send = [&](const std::uint8_t* p, std::size_t n) { port_->write(p, n); };

  while (!(stop && stop->load(std::memory_order_relaxed))) {
    // receive whatever the host sent
    std::uint8_t buf[1024];
    for (;;) {
      const std::ptrdiff_t n = port_->read(buf, sizeof buf);
      if (n <= 0) break;
      const double t_rx = mono_now();
      decoder.push(buf, static_cast<std::size_t>(n), [&](const proto::Frame& f) {
        switch (f.type) {
          case proto::MsgType::kHelloAck:
            if (!stopped && !connected) {
              connected = true;
              playing = true;
              ++stats_.handshakes;
              stats_.connected_once = true;
            }
            break;
          case proto::MsgType::kForce: {
            proto::Force fc;
            if (!proto::parse_force(f.payload, fc)) break;
            ForceLogEntry e;
            e.t = t_rx - t0;
            e.answered_sequence = fc.answered_sequence;
            e.sample_index = sent_index[fc.answered_sequence];
            e.force = fc.force;
            e.torque = fc.torque;
            e.flags = fc.flags;
            e.latency = t_rx - sent_time[fc.answered_sequence];
            log_.push_back(e);
            ++stats_.forces_received;
            break;
          }
          case proto::MsgType::kFault: {
            proto::Fault fl;
            if (proto::parse_fault(f.payload, fl) &&
                fl.code == static_cast<std::uint16_t>(proto::FaultCode::kNeedHello)) {
              ++stats_.need_hello;
              connected = false;
            }
            break;
          }
          case proto::MsgType::kHeartbeat:
            ++stats_.heartbeats_received;
            break;
          default:
            break;
        }
      });
    }

    const double now = mono_now();
    if (now >= next_tick) {
      const double tp = static_cast<double>(j) * period;  // playback time (faults)
      // faults due at this playback time
      while (playing && next_fault < opt_.faults.size() &&
             opt_.faults[next_fault].t <= tp + 1e-12) {
        const EmulatorFault& f = opt_.faults[next_fault++];
        switch (f.kind) {
          case EmulatorFault::Kind::kStop:
            stopped = true;
            connected = false;
            break;
          case EmulatorFault::Kind::kResume:
            stopped = false;
            connected = false;
            spam_ms = 0;
            repeat_sequence = false;
            last_hello = -1e9;
            break;
          case EmulatorFault::Kind::kHelloSpam:
            spam_ms = f.count;
            last_spam = -1e9;
            break;
          case EmulatorFault::Kind::kRepeatSequence:
            repeat_sequence = true;
            break;
          case EmulatorFault::Kind::kGarbage:
            for (int k = 0; k < f.count; ++k) {
              std::uint8_t g[64];
              for (auto& b : g) {
                lcg = lcg * 1664525u + 1013904223u;
                b = static_cast<std::uint8_t>(lcg >> 24);
              }
              g[10] = proto::kSync0;  // false sync bytes that the decoder must survive
              g[11] = proto::kSync1;
              send(g, sizeof g);
            }
            break;
          case EmulatorFault::Kind::kDrop:
            drop += f.count;
            break;
          case EmulatorFault::Kind::kBadCrc:
            bad_crc += f.count;
            break;
          case EmulatorFault::Kind::kBadVersion:
            bad_version += f.count;
            break;
          case EmulatorFault::Kind::kTruncate:
            truncate += f.count;
            break;
          case EmulatorFault::Kind::kOutOfRange:
            out_of_range += f.count;
            break;
        }
      }
      if (!stopped && spam_ms > 0) {
        // motion is gone, hellos keep coming
        if (now - last_spam >= 1e-3 * spam_ms - 1e-6) {
          send(frame, proto::encode_hello(opt_.caps, seq++, frame));
          ++stats_.hellos_sent;
          last_spam = now;
        }
      } else if (!stopped && !connected) {
        // handshake: hello until acknowledged
        if (now - last_hello >= opt_.hello_interval) {
          send(frame, proto::encode_hello(opt_.caps, seq++, frame));
          ++stats_.hellos_sent;
          last_hello = now;
        }
      } else if (!stopped && playing && j < n_samples) {
        // one motion sample of the trajectory
        // the same arithmetic as af::simulate: t0 + (j + 1) dt
        const double tt = std::isnan(opt_.time_offset)
                              ? t_first + static_cast<double>(j + 1) * period
                              : opt_.time_offset + tp;
        const DeviceInput in = opt_.trajectory.at(tt);
        proto::Motion m;
        m.device_time_us =
            static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround((now - t0) * 1e6)));
        m.insertion = in.insertion;
        m.rotation = in.rotation;
        if (out_of_range > 0) {
          m.insertion = opt_.caps.insertion_max + 1.0;
        }
        // (a stuck counter sends the previous frame's number again)
        const std::uint16_t s =
            repeat_sequence && j > 0 ? static_cast<std::uint16_t>(seq - 1) : seq++;
        std::size_t n = proto::encode_motion(m, s, frame);
        bool damaged = true;
        if (drop > 0) {
          --drop;
          n = 0;
        } else if (bad_crc > 0) {
          --bad_crc;
          frame[n - 1] ^= 0x5A;
        } else if (bad_version > 0) {
          --bad_version;
          frame[2] = proto::kVersion + 1;
          const std::uint16_t c = proto::crc16(frame + 2, n - 4);
          frame[n - 2] = static_cast<std::uint8_t>(c);
          frame[n - 1] = static_cast<std::uint8_t>(c >> 8);
        } else if (truncate > 0) {
          --truncate;
          n /= 2;
        } else if (out_of_range > 0) {
          --out_of_range;
        } else {
          damaged = false;
        }
        sent_time[s] = mono_now();
        sent_index[s] = j;
        if (n > 0) send(frame, n);
        if (damaged) {
          ++stats_.samples_faulted;
        } else {
          ++stats_.samples_sent;
          samples_.push_back(m);
        }
      }
      if (playing) {
        ++j;
        if (j >= n_samples && end_time < 0) end_time = now + opt_.tail;
      }
      next_tick += period;
      if (now - next_tick > 0.1) next_tick = now;  // we were suspended: do not burst
    }
    if (end_time >= 0 && now >= end_time) break;
    if (!stats_.connected_once && now - t0 > opt_.connect_timeout) {
      stats_.decoder = decoder.stats();
      return false;
    }
    wait_until(port_->poll_fd(), end_time >= 0 ? std::min(next_tick, end_time) : next_tick);
  }
  stats_.decoder = decoder.stats();
  return true;
}

void write_force_log_csv(const std::string& path, const std::vector<ForceLogEntry>& log) {
  OutputFile f(path);  // atomic, never over a device or FIFO (docs/output-files.md)
  f.write("t,answered_sequence,sample_index,force,torque,flags,latency\n");
  char line[256];
  for (const auto& e : log) {
    const int n = std::snprintf(line, sizeof line, "%.9f,%u,%lld,%.17g,%.17g,%u,%.9f\n", e.t,
                                e.answered_sequence, static_cast<long long>(e.sample_index),
                                e.force, e.torque, e.flags, e.latency);
    f.write(std::string_view(line, static_cast<std::size_t>(std::clamp(n, 0, 255))));
  }
  f.commit();
}

}  // namespace af
