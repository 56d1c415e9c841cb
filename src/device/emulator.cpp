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
    {"channels", EmulatorFault::Kind::kWrongChannels},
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
                                   "drop crc version truncate range hellospam repeatseq channels)");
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

proto::ChannelCaps default_emulator_channel_caps() {
  return proto::to_v2(default_emulator_caps()).channel[0];
}

DeviceEmulator::DeviceEmulator(std::unique_ptr<Transport> port, EmulatorOptions options)
    : port_(std::move(port)), opt_(std::move(options)) {
  validate(opt_.trajectory);
  for (const Trajectory& t : opt_.channel_trajectories) validate(t);
  if (!(opt_.rate > 0 && opt_.rate <= 100000))
    throw std::invalid_argument("emulator rate " + std::to_string(opt_.rate) +
                                " Hz must be in (0, 100000]");
  if (opt_.version != 1 && opt_.version != 2)
    throw std::invalid_argument("emulator protocol version " + std::to_string(opt_.version) +
                                " must be 1 or 2");
  if (opt_.channels < 1 || opt_.channels > proto::kMaxChannels ||
      (opt_.version == 1 && opt_.channels != 1))
    throw std::invalid_argument("emulator channel count " + std::to_string(opt_.channels) +
                                " must be 1 for version 1 and 1..3 for version 2");
  if (opt_.channel_trajectories.size() + 1 > static_cast<std::size_t>(opt_.channels))
    throw std::invalid_argument("emulator: " + std::to_string(opt_.channel_trajectories.size()) +
                                " channel trajectories for " + std::to_string(opt_.channels) +
                                " channels (at most channels - 1: channel 0 plays the trajectory)");
  if (opt_.fallback_after < 0) throw std::invalid_argument("emulator fallback_after must be >= 0");
}

bool DeviceEmulator::run(const std::atomic<bool>* stop) {
  const double period = 1.0 / opt_.rate;
  const double t_first = opt_.trajectory.t.front();
  const std::int64_t n_samples =
      std::max<std::int64_t>(1, std::llround((opt_.trajectory.t.back() - t_first) * opt_.rate));
  samples_.reserve(static_cast<std::size_t>(n_samples));
  samples_all_.reserve(static_cast<std::size_t>(n_samples));
  log_.reserve(static_cast<std::size_t>(n_samples) + 1024);

  // per-sequence bookkeeping to attribute force commands to samples and measure latency
  std::vector<double> sent_time(65536, std::numeric_limits<double>::quiet_NaN());
  std::vector<std::int64_t> sent_index(65536, -1);

  proto::FrameDecoder decoder;
  std::uint16_t seq = 0;
  bool connected = false, playing = false, stopped = false;
  // the version spoken: the configured one, or 1 after a fall-back
  int speak = opt_.version;
  bool host_heard = false;  // a version 1 frame came from the host
  int unanswered = 0;       // hellos sent since then without an ack
  proto::HelloV2 hello_v2;
  hello_v2.name = opt_.caps.name;
  hello_v2.n_channels = static_cast<std::uint8_t>(opt_.channels);
  hello_v2.channel = opt_.channel_caps;
  int wrong_channels = 0;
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
        if (f.version == proto::kVersion) {
          ++stats_.frames_v1_received;
          host_heard = true;
        } else {
          ++stats_.frames_v2_received;
        }
        switch (f.type) {
          case proto::MsgType::kHelloAck: {
            // an ack of the version this device speaks (and, in v2, of all its channels)
            bool ok = false;
            if (f.version == proto::kVersion) {
              proto::HelloAck a;
              ok = speak == 1 && proto::parse_hello_ack(f.payload, a);
            } else {
              proto::HelloAckV2 a;
              ok = speak == 2 && proto::parse_hello_ack_v2(f.payload, a) &&
                   a.n_channels == opt_.channels;
            }
            if (ok && !stopped && !connected) {
              connected = true;
              playing = true;
              unanswered = 0;
              ++stats_.handshakes;
              stats_.connected_once = true;
              stats_.version = f.version;
            }
            break;
          }
          case proto::MsgType::kForce: {
            ForceLogEntry e;
            if (f.version == proto::kVersion) {
              proto::Force fc;
              if (!proto::parse_force(f.payload, fc)) break;
              e.answered_sequence = fc.answered_sequence;
              e.channel[0] = {fc.force, fc.torque, fc.flags};
            } else {
              proto::ForceV2 fc;
              if (!proto::parse_force_v2(f.payload, fc)) break;
              e.answered_sequence = fc.answered_sequence;
              e.n_channels = fc.n_channels;
              e.channel = fc.channel;
            }
            e.version = f.version;
            e.t = t_rx - t0;
            e.sample_index = sent_index[e.answered_sequence];
            e.force = e.channel[0].force;
            e.torque = e.channel[0].torque;
            e.flags = e.channel[0].flags;
            e.latency = t_rx - sent_time[e.answered_sequence];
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
          case EmulatorFault::Kind::kWrongChannels:
            wrong_channels += f.count;
            break;
        }
      }
      // (`handshake`: a hello that asks for an ack; the spam's hellos do not count)
      const auto say_hello = [&](bool handshake) {
        // a version 2 device that a version 1 host keeps ignoring falls back to version 1
        if (speak == 2 && opt_.fallback_after > 0 && unanswered >= opt_.fallback_after) {
          speak = 1;
          stats_.fell_back = true;
        }
        send(frame, speak == 2 ? proto::encode_hello_v2(hello_v2, seq++, frame)
                               : proto::encode_hello(opt_.caps, seq++, frame));
        ++stats_.hellos_sent;
        if (handshake && host_heard) ++unanswered;
      };
      if (!stopped && spam_ms > 0) {
        // motion is gone, hellos keep coming
        if (now - last_spam >= 1e-3 * spam_ms - 1e-6) {
          say_hello(false);
          last_spam = now;
        }
      } else if (!stopped && !connected) {
        // handshake: hello until acknowledged
        if (now - last_hello >= opt_.hello_interval) {
          say_hello(true);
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
        // every channel (version 2): channel 0 the trajectory, the others theirs or still
        proto::MotionV2 mv;
        mv.device_time_us = m.device_time_us;
        mv.n_channels = static_cast<std::uint8_t>(speak == 2 ? opt_.channels : 1);
        mv.channel[0] = {m.insertion, m.rotation};
        for (int c = 1; c < mv.n_channels; ++c) {
          const proto::ChannelCaps& k = opt_.channel_caps[static_cast<std::size_t>(c)];
          DeviceInput ci{0.0, 0.0};
          if (static_cast<std::size_t>(c) <= opt_.channel_trajectories.size())
            ci = opt_.channel_trajectories[static_cast<std::size_t>(c - 1)].at(tt);
          mv.channel[static_cast<std::size_t>(c)] = {
              std::clamp(ci.insertion, k.insertion_min, k.insertion_max),
              std::clamp(ci.rotation, k.rotation_min, k.rotation_max)};
        }
        if (out_of_range > 0) {
          // (the last channel, so that a version 2 host must check every channel)
          m.insertion = opt_.caps.insertion_max + 1.0;
          const int c = mv.n_channels - 1;
          mv.channel[static_cast<std::size_t>(c)].insertion =
              (speak == 2 ? opt_.channel_caps[static_cast<std::size_t>(c)].insertion_max
                          : opt_.caps.insertion_max) +
              1.0;
        }
        // (a stuck counter sends the previous frame's number again)
        const std::uint16_t s =
            repeat_sequence && j > 0 ? static_cast<std::uint16_t>(seq - 1) : seq++;
        std::size_t n =
            speak == 2 ? proto::encode_motion_v2(mv, s, frame) : proto::encode_motion(m, s, frame);
        bool damaged = true;
        if (wrong_channels > 0) {
          // another channel count than declared (1 -> 2 -> 3 -> 1), always a version 2 frame
          --wrong_channels;
          proto::MotionV2 w = mv;
          w.n_channels = static_cast<std::uint8_t>(speak == 2 ? opt_.channels % 3 + 1 : 1);
          n = proto::encode_motion_v2(w, s, frame);
        } else if (drop > 0) {
          --drop;
          n = 0;
        } else if (bad_crc > 0) {
          --bad_crc;
          frame[n - 1] ^= 0x5A;
        } else if (bad_version > 0) {
          --bad_version;
          frame[2] = proto::kVersion2 + 1;  // a version no host speaks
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
          samples_all_.push_back(mv);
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
  // the columns of channels 1 and 2 only when some command had them (version 1: as before)
  int channels = 1;
  for (const auto& e : log) channels = std::max<int>(channels, e.n_channels);
  channels = std::min(channels, proto::kMaxChannels);
  std::string head = "t,answered_sequence,sample_index,force,torque,flags,latency";
  for (int c = 1; c < channels; ++c) {
    const std::string k = std::to_string(c);
    head += ",force_" + k + ",torque_" + k + ",flags_" + k;
  }
  f.write(head + "\n");
  char line[512];
  for (const auto& e : log) {
    int n = std::snprintf(line, sizeof line, "%.9f,%u,%lld,%.17g,%.17g,%u,%.9f", e.t,
                          e.answered_sequence, static_cast<long long>(e.sample_index), e.force,
                          e.torque, e.flags, e.latency);
    for (int c = 1; c < channels && n > 0 && n < 400; ++c) {
      const proto::ChannelForce& k = e.channel[static_cast<std::size_t>(c)];
      n += std::snprintf(line + n, sizeof line - static_cast<std::size_t>(n), ",%.17g,%.17g,%u",
                         k.force, k.torque, k.flags);
    }
    if (n > 0 && n < 510) line[n++] = '\n';
    f.write(std::string_view(line, static_cast<std::size_t>(std::clamp(n, 0, 511))));
  }
  f.commit();
}

}  // namespace af
