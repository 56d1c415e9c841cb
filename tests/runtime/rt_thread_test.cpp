// Real-time helpers of the haptic thread (rt_thread.hpp): the wait policies never return before
// the deadline, the adaptive margin stays within its bounds, and CpuFence keeps this process's
// threads off one CPU and gives them their CPUs back.
#include "angioforce/runtime/rt_thread.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <thread>

using namespace af;

namespace {

std::vector<int> my_cpus() { return allowed_cpus(); }

bool on_cpu_set(int cpu) {
  const std::vector<int> c = my_cpus();
  return std::find(c.begin(), c.end(), cpu) != c.end();
}

}  // namespace

TEST(WaitPolicy, NamesRoundTripAndUnknownNamesAreRefused) {
  for (WaitPolicy p :
       {WaitPolicy::kSleep, WaitPolicy::kSleepSpin, WaitPolicy::kSpin, WaitPolicy::kAdaptive})
    EXPECT_EQ(parse_wait_policy(wait_policy_name(p)), p);
  EXPECT_EQ(parse_wait_policy("sleep-spin"), WaitPolicy::kSleepSpin);
  EXPECT_FALSE(parse_wait_policy("busy"));
  EXPECT_FALSE(parse_wait_policy(""));
  EXPECT_FALSE(parse_wait_policy("Spin"));
}

TEST(DeadlineWaiter, NoPolicyReturnsBeforeTheDeadline) {
  // 100 deadlines 500 us apart per policy: after each return the clock is at the deadline or
  // past it (expected: 0 early returns of 100; a wait that returned early would count)
  const std::int64_t period = 500000;  // [ns]
  for (WaitPolicy p :
       {WaitPolicy::kSleep, WaitPolicy::kSleepSpin, WaitPolicy::kSpin, WaitPolicy::kAdaptive}) {
    SCOPED_TRACE(wait_policy_name(p));
    DeadlineWaiter w(p, 100000, period);
    std::atomic<bool> stop{false};
    std::int64_t d = mono_ns();
    int early = 0, slept = 0;
    for (int i = 0; i < 100; ++i) {
      d += period;
      const std::int64_t late = w.wait_until(d, stop);
      if (mono_ns() < d) ++early;
      if (late >= 0) ++slept;
      if (mono_ns() > d + period) d = mono_ns();  // a stalled machine: re-anchor, as the loop
    }
    EXPECT_EQ(early, 0);
    if (p == WaitPolicy::kSpin) {  // spin never sleeps
      EXPECT_EQ(slept, 0);
    }
    if (p == WaitPolicy::kSleep) {
      EXPECT_GT(slept, 50);
    }
  }
}

TEST(DeadlineWaiter, TheMarginIsClampedAndAdaptiveStaysWithinItsBounds) {
  const std::int64_t period = 400000;  // [ns]
  EXPECT_EQ(DeadlineWaiter(WaitPolicy::kSleepSpin, 10'000'000, period).margin_ns(), period / 4);
  EXPECT_EQ(DeadlineWaiter(WaitPolicy::kAdaptive, 10'000'000, period).margin_ns(), period / 2);
  EXPECT_EQ(DeadlineWaiter(WaitPolicy::kSleepSpin, -5, period).margin_ns(), 0);
  DeadlineWaiter w(WaitPolicy::kAdaptive, 30000, period);
  EXPECT_EQ(w.margin_ns(), 30000);
  std::atomic<bool> stop{false};
  std::int64_t d = mono_ns();
  for (int i = 0; i < 1500; ++i) {  // past one full window (1024 wake-ups)
    d += period;
    w.wait_until(d, stop);
    ASSERT_GE(w.margin_ns(), 30000);
    ASSERT_LE(w.margin_ns(), period / 2);
    if (mono_ns() > d + period) d = mono_ns();
  }
}

TEST(DeadlineWaiter, AChunkedSleepNeverReturnsEarlyAndSleepsInPieces) {
  // 1 ms periods, 100 us margin: one sleep of ~900 us per period, or with 150 us chunks about
  // six (fewer when a piece wakes late); expected: more than twice the sleeps, none early
  const std::int64_t period = 1000000;  // [ns]
  std::uint64_t sleeps[2] = {0, 0};
  for (int chunked = 0; chunked < 2; ++chunked) {
    DeadlineWaiter w(WaitPolicy::kSleepSpin, 100000, period, chunked ? 150000 : 0);
    std::atomic<bool> stop{false};
    std::int64_t d = mono_ns();
    int early = 0;
    for (int i = 0; i < 50; ++i) {
      d += period;
      w.wait_until(d, stop);
      if (mono_ns() < d) ++early;
      if (mono_ns() > d + period) d = mono_ns();
    }
    EXPECT_EQ(early, 0);
    sleeps[chunked] = w.sleeps();
  }
  EXPECT_LE(sleeps[0], 50u);
  EXPECT_GT(sleeps[1], 2 * sleeps[0]);
}

TEST(DeadlineWaiter, SpinStopsWhenAskedInsteadOfWaitingForAFarDeadline) {
  DeadlineWaiter w(WaitPolicy::kSpin, 0, 1000000);
  std::atomic<bool> stop{true};
  const std::int64_t t0 = mono_ns();
  w.wait_until(t0 + 10'000'000'000LL, stop);  // 10 s away
  EXPECT_LT(mono_ns() - t0, 1'000'000'000LL);
}

TEST(CpuFence, KeepsThisProcessesThreadsOffTheCpuAndRestoresThem) {
  const std::vector<int> before = my_cpus();
  if (before.size() < 2) GTEST_SKIP() << "needs two CPUs, has " << format_cpu_list(before);
  const int cpu = before.back();
  {
    CpuFence fence(cpu);
    ASSERT_TRUE(fence.active()) << fence.problem();
    EXPECT_GE(fence.threads_moved(), 1);
    EXPECT_FALSE(on_cpu_set(cpu));
    // a thread started now inherits the fence
    bool child_on = true;
    std::thread([&] { child_on = on_cpu_set(cpu); }).join();
    EXPECT_FALSE(child_on);
    // and may still pin itself there (as the haptic thread does)
    std::string pin = "not run";
    std::vector<int> pinned;
    std::thread([&] {
      pin = pin_current_thread(cpu);
      pinned = my_cpus();
    }).join();
    EXPECT_EQ(pin, "");
    EXPECT_EQ(pinned, std::vector<int>{cpu});
  }
  EXPECT_EQ(my_cpus(), before);
}

TEST(CpuFence, ACpuThisProcessMayNotUseIsRefusedAndNothingChanges) {
  const std::vector<int> before = my_cpus();
  CpuFence fence(CPU_SETSIZE - 1);
  EXPECT_FALSE(fence.active());
  EXPECT_NE(fence.problem().find("not one this process may use"), std::string::npos)
      << fence.problem();
  EXPECT_EQ(my_cpus(), before);
  CpuFence none(-1);
  EXPECT_FALSE(none.active());
  EXPECT_EQ(none.problem(), "");
}

TEST(RtThread, MemoryIsLockedOnlyWhereLaterAllocationsCannotFailForIt) {
  EXPECT_EQ(memory_lock_problem(-1, false), "");              // unlimited
  EXPECT_EQ(memory_lock_problem(8 << 20, true), "");          // CAP_IPC_LOCK lifts the limit
  const std::string p = memory_lock_problem(8 << 20, false);  // Debian's default 8 MiB
  EXPECT_NE(p.find("memlock limit (8192 kB)"), std::string::npos) << p;
  EXPECT_EQ(p.find('\n'), std::string::npos);
}

TEST(RtThread, CpuListsAreFormattedAsRanges) {
  EXPECT_EQ(format_cpu_list({0, 1, 3}), "0-1,3");
  EXPECT_EQ(format_cpu_list({2}), "2");
  EXPECT_EQ(format_cpu_list({}), "");
  EXPECT_EQ(format_cpu_list({0, 1, 2, 5, 6}), "0-2,5-6");
  prefault_stack(256 * 1024);  // touches 64 pages of this thread's stack; must not fault
  EXPECT_EQ(set_timer_slack(1), "");
}
