#pragma once
// Allocation counting for tests of the real-time path: link tests/common/alloc_counter.cpp into
// the test executable; while g_counting is set, every global operator new is counted.
#include <atomic>

extern std::atomic<bool> g_counting;
extern std::atomic<long> g_allocations;

/// Heap allocations made while `f` runs.
template <class F>
long allocations_during(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}
