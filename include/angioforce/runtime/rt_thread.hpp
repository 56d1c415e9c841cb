#pragma once
/// Real-time set-up of the haptic thread and its wait for the next deadline (docs/runtime.md
/// "Real time"): memory locking, a prefaulted stack, CPU pinning with the process's other
/// threads kept off that CPU, SCHED_FIFO, timer slack, and the wait policies.
///
///   af::DeadlineWaiter w(af::WaitPolicy::kSleepSpin, 100'000, 1'000'000);  // [ns]
///   for (std::int64_t d = af::mono_ns();; ) { d += period; w.wait_until(d, stop); tick(); }
///
/// Everything here that runs on the haptic thread after start-up (DeadlineWaiter::wait_until,
/// mono_ns) is noexcept and allocation-, lock- and I/O-free.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <time.h>

namespace af {

/// How the haptic thread waits for its next deadline.
enum class WaitPolicy : std::uint8_t {
  kSleep = 0,      ///< clock_nanosleep to the deadline: the timer's wake-up latency is jitter
  kSleepSpin = 1,  ///< sleep to `margin` before the deadline, then spin on the clock
  kSpin = 2,       ///< spin on the clock the whole period: only for a core nothing else uses
  /// sleep-spin whose margin follows the measured wake-up lateness: the largest of the last
  /// 1024 wake-ups (DeadlineWaiter::kWindow) plus 20 us, between the fixed margin and half a period
  kAdaptive = 3,
};

/// "sleep", "sleep-spin", "spin", "adaptive".
const char* wait_policy_name(WaitPolicy p) noexcept;
/// The policy named `name` (as wait_policy_name), or nullopt.
std::optional<WaitPolicy> parse_wait_policy(std::string_view name) noexcept;

/// [ns] CLOCK_MONOTONIC.
std::int64_t mono_ns() noexcept;
/// A duration or a CLOCK_MONOTONIC time [ns] as a timespec (for clock_nanosleep, ppoll).
timespec to_timespec(std::int64_t ns) noexcept;

/// The CPUs this process may run on (sched_getaffinity of the calling thread), ascending.
std::vector<int> allowed_cpus();
/// "0-1,3" for {0, 1, 3}.
std::string format_cpu_list(const std::vector<int>& cpus);

/// Why locking all memory would be unsafe, or empty: with a finite memlock limit and without
/// CAP_IPC_LOCK, mlockall(MCL_FUTURE) may succeed and make later allocations (thread stacks,
/// heap growth) fail once the limit is reached. `memlock_limit_bytes` < 0: unlimited.
std::string memory_lock_problem(long long memlock_limit_bytes, bool cap_ipc_lock);
/// mlockall(MCL_CURRENT | MCL_FUTURE) unless memory_lock_problem() for this process says no.
/// Empty on success, else the reason (one line).
std::string lock_process_memory();
/// munlockall().
void unlock_process_memory() noexcept;
/// Whether some of this process's memory is already locked (VmLck in /proc/self/status > 0).
bool process_memory_locked();

/// Touches `bytes` of the calling thread's stack below the caller's frame, so that the pages
/// exist before the first tick (no page fault on the haptic path).
void prefault_stack(std::size_t bytes) noexcept;

/// Pins the calling thread to `cpu`. Empty on success, else the reason.
std::string pin_current_thread(int cpu);
/// PR_SET_TIMERSLACK for the calling thread [ns] (>= 1). Empty on success, else the reason.
std::string set_timer_slack(long ns);
/// SCHED_FIFO at `priority` (clamped to the system's range) for the calling thread. Empty on
/// success, else the reason.
std::string set_fifo_priority(int priority);
/// Reads kernel.sched_rt_runtime_us (-1: RT throttling off); nullopt when unreadable.
std::optional<long> rt_runtime_us();

/// Keeps the threads of this process off one CPU while it lives: every thread present at
/// construction gets its affinity minus `cpu` (threads they create later inherit it); the
/// destructor gives every thread still there its affinity from before (threads created in
/// between get the constructing thread's). The haptic thread pins itself afterwards.
class CpuFence {
 public:
  /// Does nothing when `cpu` < 0. `problem()` says why the fence is not up (e.g. `cpu` is the
  /// only CPU allowed); the threads are then left as they were.
  explicit CpuFence(int cpu);
  ~CpuFence();
  CpuFence(const CpuFence&) = delete;
  CpuFence& operator=(const CpuFence&) = delete;
  const std::string& problem() const noexcept { return problem_; }
  bool active() const noexcept { return active_; }
  /// Threads moved off the CPU.
  int threads_moved() const noexcept { return moved_; }

 private:
  struct Saved;
  std::vector<Saved>* saved_ = nullptr;
  std::vector<int> original_;  // the constructing thread's CPUs
  std::string problem_;
  bool active_ = false;
  int moved_ = 0;
};

/// Waits for absolute CLOCK_MONOTONIC deadlines with one WaitPolicy. Fixed memory; wait_until
/// is noexcept and allocation-free.
class DeadlineWaiter {
 public:
  static constexpr int kWindow = 1024;                   ///< wake-ups the adaptive margin sees
  static constexpr std::int64_t kAdaptiveGuard = 20000;  ///< [ns] added to the largest lateness
  /// `margin_ns`: spin this long before each deadline (kSleepSpin; kAdaptive's smallest
  /// margin); clamped to [0, period_ns / 4] (kSleepSpin) or [0, period_ns / 2] (kAdaptive).
  /// `chunk_ns` > 0: a sleep longer than that is made of sleeps of at most `chunk_ns`, so
  /// that the CPU is never idle longer (in a virtual machine a virtual CPU idle for longer
  /// than the host's halt-polling window is descheduled and wakes late); 0: one sleep.
  DeadlineWaiter(WaitPolicy policy, std::int64_t margin_ns, std::int64_t period_ns,
                 std::int64_t chunk_ns = 0) noexcept;
  /// Returns when CLOCK_MONOTONIC >= deadline_ns or `stop` is set. The return value is how
  /// late the sleep woke after its target [ns] (the timer's wake-up latency; 0 when it woke
  /// early or on time), or -1 when it did not sleep (kSpin, target already past).
  std::int64_t wait_until(std::int64_t deadline_ns, const std::atomic<bool>& stop) noexcept;
  /// [ns] the margin in use now.
  std::int64_t margin_ns() const noexcept { return margin_; }
  /// Sleeps so far (chunks included; 0 with kSpin).
  std::uint64_t sleeps() const noexcept { return sleeps_; }
  WaitPolicy policy() const noexcept { return policy_; }

 private:
  void adapt(std::int64_t late) noexcept;
  WaitPolicy policy_;
  std::int64_t margin_, margin_min_, margin_max_, chunk_;
  std::uint64_t sleeps_ = 0;
  std::array<std::int32_t, kWindow> window_{};  // [ns] last wake-up latenesses
  int n_ = 0, next_ = 0;
};

}  // namespace af
