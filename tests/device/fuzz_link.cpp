// libFuzzer target for the host side of the device protocol (docs/protocol.md): any bytes from
// a device, of either version, in any chunking and at any times, through DeviceLink. It must
// neither crash nor allocate without bound, and what it accepts must be what the protocol
// allows: a negotiated version 1 or 2, 1..3 channels whose declared limits are in their
// ranges, and samples with the negotiated channel count, finite and within every channel's
// declared range.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "angioforce/device/link.hpp"

namespace {

// what the fuzzer says, in chunks; what the link writes is decoded and checked
class FuzzTransport final : public af::Transport {
 public:
  FuzzTransport(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    if (pos_ >= n_ || chunk_ == 0) return 0;
    std::size_t k = chunk_ < cap ? chunk_ : cap;
    if (k > n_ - pos_) k = n_ - pos_;
    for (std::size_t i = 0; i < k; ++i) buf[i] = d_[pos_ + i];
    pos_ += k;
    chunk_ = 0;  // one chunk per poll
    return static_cast<std::ptrdiff_t>(k);
  }
  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    // every frame the host sends must be a valid frame of version 1 or 2
    bool one = false;
    out_.push(buf, n, [&](const af::proto::Frame&) { one = true; });
    if (!one || out_.stats().frames_dropped() != 0) std::abort();
    return true;
  }
  int poll_fd() const noexcept override { return -1; }
  std::string description() const override { return "fuzz"; }
  void next_chunk(std::size_t c) noexcept { chunk_ = c; }
  bool done() const noexcept { return pos_ >= n_; }

 private:
  const std::uint8_t* d_;
  std::size_t n_, pos_ = 0, chunk_ = 0;
  af::proto::FrameDecoder out_;
};

void check_caps(const af::DeviceLink& link) {
  using namespace af::proto;
  if (!link.has_caps()) return;
  const HelloV2& c = link.caps();
  if (link.version() != kVersion && link.version() != kVersion2) std::abort();
  if (c.n_channels < 1 || c.n_channels > kMaxChannels) std::abort();
  if (link.version() == kVersion && c.n_channels != 1) std::abort();
  for (int i = 0; i < c.n_channels; ++i) {
    const ChannelCaps& k = c.channel[static_cast<std::size_t>(i)];
    if (!(k.insertion_min <= k.insertion_max) || !(k.rotation_min <= k.rotation_max)) std::abort();
    if (!std::isfinite(k.max_force) || !std::isfinite(k.max_torque)) std::abort();
    if (link.version() == kVersion2 && !(k.max_force > 0 && k.max_force <= kMaxDeclaredForce &&
                                         k.max_torque > 0 && k.max_torque <= kMaxDeclaredTorque))
      std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  // the first byte picks the chunk size and the time step between polls
  const std::size_t chunk = 1 + data[0] % 97;
  const double dt = 1e-4 * (1 + data[0] / 16);  // [s] 0.1 .. 1.6 ms
  auto t = std::make_unique<FuzzTransport>(data + 1, size - 1);
  FuzzTransport* raw = t.get();
  af::DeviceLink link(std::move(t));
  double now = 0.0;
  for (int polls = 0; polls < 100000 && !raw->done(); ++polls) {
    raw->next_chunk(chunk);
    now += dt;
    link.poll(now, [&](const af::proto::MotionV2& m, std::uint16_t seq) {
      if (m.n_channels != link.channels()) std::abort();
      for (int i = 0; i < m.n_channels; ++i) {
        const auto& k = m.channel[static_cast<std::size_t>(i)];
        const auto& r = link.caps().channel[static_cast<std::size_t>(i)];
        if (!std::isfinite(k.insertion) || !std::isfinite(k.rotation)) std::abort();
        if (k.insertion < r.insertion_min || k.insertion > r.insertion_max) std::abort();
        if (k.rotation < r.rotation_min || k.rotation > r.rotation_max) std::abort();
      }
      af::proto::ForceV2 f;
      f.answered_sequence = seq;
      f.n_channels = m.n_channels;
      link.send_force(f);
    });
    check_caps(link);
  }
  return 0;
}
