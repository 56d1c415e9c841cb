#pragma once
/// Lock-free building blocks shared by the haptic thread and its watchers. Hand-written
/// because they are small and must be allocation-free after construction and wait-free for the
/// haptic side (Boost.Lockfree's spsc_queue would do for the rings; the seqlock has no Debian
/// library equivalent).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>

namespace af {

/// Types whose bytes may be copied with memcpy: trivially copyable ones, and aggregates of
/// Eigen fixed-size vectors (whose user-written copy constructor copies the plain array).
template <class T>
constexpr bool kBytewiseCopyable =
    std::is_trivially_destructible_v<T>&& std::is_copy_assignable_v<T>;

/// Bounded single-producer single-consumer ring of trivially copyable T. Capacity is a power of
/// two. push/pop are wait-free.
template <class T>
class SpscRing {
  static_assert(kBytewiseCopyable<T>);

 public:
  explicit SpscRing(std::size_t capacity_pow2)
      : mask_(capacity_pow2 - 1), buf_(std::make_unique<T[]>(capacity_pow2)) {}
  /// Producer only; false when full.
  bool push(const T& v) noexcept {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) > mask_) return false;
    buf_[h & mask_] = v;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  /// Consumer only; false when empty.
  bool pop(T& v) noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    v = buf_[t & mask_];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }
  std::size_t capacity() const noexcept { return mask_ + 1; }

 private:
  const std::size_t mask_;
  std::unique_ptr<T[]> buf_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

/// Bounded multi-producer single-consumer queue (D. Vyukov's bounded MPMC queue, used with one
/// consumer). Lock-free for producers, wait-free pop for the consumer.
template <class T>
class MpscQueue {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  explicit MpscQueue(std::size_t capacity_pow2)
      : mask_(capacity_pow2 - 1), cells_(std::make_unique<Cell[]>(capacity_pow2)) {
    for (std::size_t i = 0; i < capacity_pow2; ++i)
      cells_[i].seq.store(i, std::memory_order_relaxed);
  }
  /// Any thread; false when full.
  bool push(const T& v) noexcept {
    std::size_t pos = enqueue_.load(std::memory_order_relaxed);
    for (;;) {
      Cell& c = cells_[pos & mask_];
      const std::size_t seq = c.seq.load(std::memory_order_acquire);
      const auto diff = static_cast<std::ptrdiff_t>(seq) - static_cast<std::ptrdiff_t>(pos);
      if (diff == 0) {
        if (enqueue_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
          c.value = v;
          c.seq.store(pos + 1, std::memory_order_release);
          return true;
        }
      } else if (diff < 0) {
        return false;
      } else {
        pos = enqueue_.load(std::memory_order_relaxed);
      }
    }
  }
  /// The one consumer; false when empty.
  bool pop(T& v) noexcept {
    const std::size_t pos = dequeue_;
    Cell& c = cells_[pos & mask_];
    if (c.seq.load(std::memory_order_acquire) != pos + 1) return false;
    v = c.value;
    c.seq.store(pos + mask_ + 1, std::memory_order_release);
    dequeue_ = pos + 1;
    return true;
  }

 private:
  struct Cell {
    std::atomic<std::size_t> seq{0};
    T value{};
  };
  const std::size_t mask_;
  std::unique_ptr<Cell[]> cells_;
  alignas(64) std::atomic<std::size_t> enqueue_{0};
  alignas(64) std::size_t dequeue_ = 0;
};

/// Single-writer, many-reader sequence lock over a trivially copyable T. The value is stored as
/// relaxed atomic words, so concurrent reads are race-free in the C++ memory model; a reader
/// retries while the writer is mid-copy. The writer never waits.
template <class T>
class SeqlockBox {
  static_assert(kBytewiseCopyable<T>);
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;

 public:
  SeqlockBox() : words_(std::make_unique<std::atomic<std::uint64_t>[]>(kWords)) {
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(0, std::memory_order_relaxed);
  }
  /// The one writer.
  void store(const T& v) noexcept {
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    const auto* src = reinterpret_cast<const unsigned char*>(&v);
    for (std::size_t i = 0; i < kWords; ++i) {
      std::uint64_t w = 0;
      std::memcpy(&w, src + 8 * i, i + 1 < kWords ? 8 : sizeof(T) - 8 * i);
      words_[i].store(w, std::memory_order_relaxed);
    }
    seq_.store(s + 2, std::memory_order_release);
  }
  /// Any thread; false when nothing was stored yet.
  bool load(T& out) const noexcept {
    auto* dst = reinterpret_cast<unsigned char*>(&out);
    for (;;) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 == 0) return false;
      if (s1 & 1) continue;
      for (std::size_t i = 0; i < kWords; ++i) {
        const std::uint64_t w = words_[i].load(std::memory_order_relaxed);
        std::memcpy(dst + 8 * i, &w, i + 1 < kWords ? 8 : sizeof(T) - 8 * i);
      }
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s1) return true;
    }
  }

 private:
  std::unique_ptr<std::atomic<std::uint64_t>[]> words_;
  alignas(64) std::atomic<std::uint64_t> seq_{0};
};

}  // namespace af
