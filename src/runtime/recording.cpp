// The .afrec format: writer, reader and replay.
#include "angioforce/runtime/recording.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <stdexcept>

#include "angioforce/output/output_file.hpp"
#include "angioforce/input_limits.hpp"
#include "angioforce/runtime/safety.hpp"
#include "scene.hpp"

namespace af {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the .afrec encoder writes host-order numbers; add byte swaps for big-endian");

constexpr unsigned char kMagic[8] = {'A', 'F', 'R', 'E', 'C', 0, 1, 0};

struct Out {
  unsigned char* p;
  template <class T>
  void put(const T& v) noexcept {
    std::memcpy(p, &v, sizeof v);
    p += sizeof v;
  }
};
struct In {
  const unsigned char* p;
  template <class T>
  void get(T& v) noexcept {
    std::memcpy(&v, p, sizeof v);
    p += sizeof v;
  }
};

std::uint32_t crc_of(std::uint8_t type, const unsigned char* payload, std::size_t n) noexcept {
  uLong c = crc32(0L, Z_NULL, 0);
  c = crc32(c, &type, 1);
  if (n > 0) c = crc32(c, payload, static_cast<uInt>(n));  // (a NULL buffer means "reset")
  return static_cast<std::uint32_t>(c);
}

}  // namespace

std::size_t tick_payload_size() noexcept {
  return 8 * 2 + 8 + 4 * 2 + 8 * 2 + 8 * 6 + 8 * 8 + 4 + 8 + 4 + 8 * 4;
}

void encode_tick(const TickRecord& r, unsigned char* out) noexcept {
  Out o{out};
  o.put(r.tick);
  o.put(r.generation);
  o.put(r.wall_time);
  o.put(r.flags);
  o.put(r.device_sequence);
  o.put(r.insertion);
  o.put(r.rotation);
  const StepReport& s = r.report;
  o.put(s.t);
  o.put(s.insertion);
  o.put(s.rotation);
  o.put(s.p_tip.x());
  o.put(s.p_tip.y());
  o.put(s.p_tip.z());
  for (double v : {s.f_collision, s.f_friction, s.f_blood, s.f_viscous, s.f_sum, s.f_fused,
                   s.f_proximal, s.torque_proximal})
    o.put(v);
  o.put(static_cast<std::int32_t>(s.contacts));
  o.put(s.max_deformation);
  o.put(s.events);
  o.put(r.force_command);
  o.put(r.torque_command);
  o.put(r.max_force);
  o.put(r.max_torque);
}

bool decode_tick(const unsigned char* p, std::size_t n, TickRecord& r) noexcept {
  if (n != tick_payload_size()) return false;
  In i{p};
  i.get(r.tick);
  i.get(r.generation);
  i.get(r.wall_time);
  i.get(r.flags);
  i.get(r.device_sequence);
  i.get(r.insertion);
  i.get(r.rotation);
  StepReport& s = r.report;
  i.get(s.t);
  i.get(s.insertion);
  i.get(s.rotation);
  double x, y, z;
  i.get(x);
  i.get(y);
  i.get(z);
  s.p_tip = Vec3(x, y, z);
  for (double* v : {&s.f_collision, &s.f_friction, &s.f_blood, &s.f_viscous, &s.f_sum, &s.f_fused,
                    &s.f_proximal, &s.torque_proximal})
    i.get(*v);
  std::int32_t c;
  i.get(c);
  s.contacts = c;
  i.get(s.max_deformation);
  i.get(s.events);
  i.get(r.force_command);
  i.get(r.torque_command);
  i.get(r.max_force);
  i.get(r.max_torque);
  return true;
}

RecordWriter::RecordWriter(const std::string& path) : path_(path) {
  fd_ = open_output_stream(path);  // never replaces a link, device or FIFO (docs/output-files.md)
  pending_.reserve(1 << 16);
  pending_.insert(pending_.end(), std::begin(kMagic), std::end(kMagic));
  flush();
}

RecordWriter::~RecordWriter() {
  try {
    flush();
  } catch (...) {
  }
  if (fd_ >= 0) ::close(fd_);
}

void RecordWriter::add(RecordType type, const void* payload, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(payload);
  const auto len = static_cast<std::uint32_t>(n);
  const auto t = static_cast<std::uint8_t>(type);
  const std::uint32_t crc = crc_of(t, p, n);
  const std::size_t at = pending_.size();
  pending_.resize(at + 4 + 1 + n + 4);
  unsigned char* o = pending_.data() + at;
  std::memcpy(o, &len, 4);
  o[4] = t;
  if (n) std::memcpy(o + 5, p, n);
  std::memcpy(o + 5 + n, &crc, 4);
}

void RecordWriter::add_tick(const TickRecord& r) {
  unsigned char buf[512];
  encode_tick(r, buf);
  add(RecordType::kTick, buf, tick_payload_size());
}

void RecordWriter::flush() {
  // whole records per write(): once write() returns, the kernel has them, kill -9 or not
  std::size_t off = 0;
  while (off < pending_.size()) {
    const ssize_t w = ::write(fd_, pending_.data() + off, pending_.size() - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("cannot write recording '" + path_ + "': " + std::strerror(errno));
    }
    off += static_cast<std::size_t>(w);
  }
  pending_.clear();
}

namespace {

// a record whose end lies past the end of the file: the cut-off last record of a killed session
// (its type known and its length one that type has), or damage (anything else)
bool plausible_cut(std::uint8_t type, std::uint32_t len) noexcept {
  switch (static_cast<RecordType>(type)) {
    case RecordType::kTick:
      return len == tick_payload_size();
    case RecordType::kEnd:
      return len == 0;
    case RecordType::kHeader:
    case RecordType::kScene:
    case RecordType::kMetrics:
      return true;
  }
  return false;
}

}  // namespace

Recording read_recording(const std::string& path) {
  // regular files only, at most 4 GiB, so that /dev/zero or a FIFO is an error, not a hang
  const std::string bytes = read_regular_file<std::runtime_error>(path, std::size_t(4) << 30);
  const std::span<const unsigned char> data(reinterpret_cast<const unsigned char*>(bytes.data()),
                                            bytes.size());
  if (data.size() < 8 || std::memcmp(data.data(), kMagic, 8) != 0)
    throw std::runtime_error(path + ": not an angioforce recording (bad magic)");
  Recording rec;
  std::size_t pos = 8;
  std::size_t index = 0;  // of the record at `pos`; the header is record 0
  // a cut-off end (kill -9) is normal and ends the readable part; anything else is damage
  auto stop = [&](const std::string& why, bool damage) {
    rec.truncated = true;
    rec.damaged = damage;
    rec.problem =
        path + ": record " + std::to_string(index) + " at byte " + std::to_string(pos) + ": " + why;
  };
  for (; pos < data.size(); ++index) {
    // frame: length, type, payload, crc
    if (data.size() - pos < 9) {
      stop("incomplete record", false);
      break;
    }
    std::uint32_t len;
    std::memcpy(&len, data.data() + pos, 4);
    const std::uint8_t type = data[pos + 4];
    if (len > (64u << 20)) {
      stop("damaged record (length " + std::to_string(len) + " bytes)", true);
      break;
    }
    if (data.size() - pos < 9 + static_cast<std::size_t>(len)) {
      if (plausible_cut(type, len)) {
        stop("incomplete record", false);
      } else {
        stop("damaged record (type " + std::to_string(type) + ", length " + std::to_string(len) +
                 " bytes, past the end of the file)",
             true);
      }
      break;
    }
    const unsigned char* payload = data.data() + pos + 5;
    std::uint32_t crc;
    std::memcpy(&crc, payload + len, 4);
    if (crc != crc_of(type, payload, len)) {
      stop("damaged record (CRC mismatch)", true);
      break;
    }
    switch (static_cast<RecordType>(type)) {
      case RecordType::kHeader:
        rec.header_json.assign(payload, payload + len);
        break;
      case RecordType::kScene: {
        Recording::Scene s;
        s.json.assign(payload, payload + len);
        // bounded nesting first: replay copies and dumps the scene recursively
        const bool too_deep = json_too_deep_at(s.json) != std::string::npos;
        const auto j =
            too_deep ? nlohmann::json(nullptr) : nlohmann::json::parse(s.json, nullptr, false);
        if (too_deep || j.is_discarded() || !j.is_object() || !j.contains("generation") ||
            !j["generation"].is_number_unsigned()) {
          stop("scene record is not JSON with a generation number", true);
          break;
        }
        s.generation = j["generation"].get<std::uint64_t>();
        s.record = index;
        s.first_tick_index = rec.ticks.size();
        rec.scenes.push_back(std::move(s));
        break;
      }
      case RecordType::kTick: {
        TickRecord t;
        if (!decode_tick(payload, len, t)) {
          stop("tick record of wrong size (" + std::to_string(len) + " bytes)", true);
          break;
        }
        rec.ticks.push_back(t);
        break;
      }
      case RecordType::kMetrics:
        rec.metrics_json = std::string(payload, payload + len);
        break;
      case RecordType::kEnd:
        rec.complete = true;
        break;
      default:
        break;  // a newer record type: skip it
    }
    if (rec.damaged) break;  // set inside the switch
    pos += 9 + len;
    rec.valid_bytes = pos;
  }
  if (rec.header_json.empty())
    throw std::runtime_error(rec.damaged ? rec.problem : path + ": recording has no header record");
  return rec;
}

}  // namespace af
