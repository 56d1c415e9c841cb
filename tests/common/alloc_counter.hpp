#pragma once
// Allocation counting for tests of the real-time path: link tests/common/alloc_counter.cpp into
// the test executable; while g_counting is set, every global operator new is counted.
#include <atomic>

extern std::atomic<bool> g_counting;
extern std::atomic<long> g_allocations;
