#pragma once
// The one helper that splits the load-time work of src/mesh (the distance field's fill, the
// centerline's voxel grid and ridge pull) over a few threads. Not for the haptic path.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace af::mesh_detail {

/// Runs body(first, last) over sub-ranges that cover [lo, hi) exactly once, on up to `threads`
/// threads (the calling thread is one of them; `threads` <= 1 runs everything on it).
/// grain == 0: one contiguous range per thread, of equal length (each at least 16 items).
/// grain > 0: ranges of `grain` items, taken in ascending order by whichever thread is free,
/// for work whose cost varies along the range. Each range runs on one thread from first to
/// last. The body must not throw.
template <class Body>
void parallel_ranges(std::size_t lo, std::size_t hi, int threads, const Body& body,
                     std::size_t grain = 0) {
  const std::size_t count = hi > lo ? hi - lo : 0;
  if (count == 0) return;
  const std::size_t chunk = grain > 0 ? grain
                                      : (count + std::max(1, threads) - 1) /
                                            static_cast<std::size_t>(std::max(1, threads));
  const std::size_t n_chunks = (count + chunk - 1) / chunk;
  std::size_t parts =
      std::clamp<std::size_t>(static_cast<std::size_t>(std::max(1, threads)), 1, n_chunks);
  if (grain == 0) parts = std::min(parts, std::max<std::size_t>(1, count / 16));
  if (parts <= 1) {
    body(lo, hi);
    return;
  }
  if (grain == 0) {
    const std::size_t even = (count + parts - 1) / parts;
    std::vector<std::thread> pool;
    for (std::size_t k = 1; k < parts; ++k) {
      const std::size_t a = lo + k * even, b = std::min(hi, a + even);
      if (a < b) pool.emplace_back([&body, a, b] { body(a, b); });
    }
    body(lo, std::min(hi, lo + even));
    for (auto& t : pool) t.join();
    return;
  }
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t c = next.fetch_add(1); c < n_chunks; c = next.fetch_add(1)) {
      const std::size_t a = lo + c * chunk;
      body(a, std::min(hi, a + chunk));
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t k = 1; k < parts; ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace af::mesh_detail
