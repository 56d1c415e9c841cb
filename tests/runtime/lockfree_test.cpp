#include "angioforce/lockfree.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <thread>
#include <vector>

using namespace af;

TEST(SpscRing, DeliversEveryItemInOrderAcrossThreads) {
  SpscRing<std::uint64_t> ring(64);
  constexpr std::uint64_t kN = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN; ++i)
      while (!ring.push(i)) std::this_thread::yield();
  });
  std::uint64_t expect = 0, v;
  while (expect < kN) {
    if (ring.pop(v)) {
      ASSERT_EQ(v, expect++);
    } else {
      std::this_thread::yield();  // an empty ring: let the producer run on a loaded machine
    }
  }
  producer.join();
  EXPECT_FALSE(ring.pop(v));
}

TEST(SpscRing, RefusesWhenFull) {
  SpscRing<int> ring(4);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.push(i));
  EXPECT_FALSE(ring.push(99));
}

TEST(MpscQueue, FourProducersLoseNothing) {
  MpscQueue<std::uint64_t> q(256);
  constexpr int kPer = 50000;
  std::vector<std::thread> ps;
  for (int p = 0; p < 4; ++p)
    ps.emplace_back([&, p] {
      for (int i = 0; i < kPer; ++i)
        while (!q.push((static_cast<std::uint64_t>(p) << 32) | static_cast<std::uint64_t>(i)))
          std::this_thread::yield();
    });
  std::array<int, 4> next{};
  int got = 0;
  std::uint64_t v;
  while (got < 4 * kPer) {
    if (!q.pop(v)) continue;
    const int p = static_cast<int>(v >> 32), i = static_cast<int>(v & 0xFFFFFFFF);
    ASSERT_EQ(i, next[p]) << "producer " << p << " out of order";  // per-producer FIFO
    ++next[p];
    ++got;
  }
  for (auto& t : ps) t.join();
}

TEST(SeqlockBox, ReadersNeverSeeATornValue) {
  struct Big {
    std::array<std::uint64_t, 512> v;
  };
  SeqlockBox<Big> box;
  Big b{};
  EXPECT_FALSE(box.load(b));
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    Big w{};
    for (std::uint64_t k = 1; !stop.load(); ++k) {
      w.v.fill(k);
      box.store(w);
    }
  });
  std::vector<std::thread> readers;
  std::atomic<int> torn{0}, reads{0};
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      Big x;
      for (int i = 0; i < 20000; ++i) {
        if (!box.load(x)) continue;
        ++reads;
        for (auto e : x.v)
          if (e != x.v[0]) {
            ++torn;
            break;
          }
      }
    });
  for (auto& t : readers) t.join();
  stop = true;
  writer.join();
  EXPECT_EQ(torn.load(), 0);
  EXPECT_GT(reads.load(), 0);
}
