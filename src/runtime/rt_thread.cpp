// Real-time set-up of the haptic thread and its deadline wait (docs/runtime.md "Real time").
#include "angioforce/runtime/rt_thread.hpp"

#include <alloca.h>
#include <dirent.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace af {
namespace {

std::vector<int> cpus_of(const cpu_set_t& s) {
  std::vector<int> out;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &s)) out.push_back(c);
  return out;
}

cpu_set_t set_of(const std::vector<int>& cpus) {
  cpu_set_t s;
  CPU_ZERO(&s);
  for (int c : cpus) CPU_SET(c, &s);
  return s;
}

// the thread ids of this process (/proc/self/task)
std::vector<pid_t> process_threads() {
  std::vector<pid_t> out;
  DIR* d = opendir("/proc/self/task");
  if (!d) return out;
  while (const dirent* e = readdir(d)) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    out.push_back(static_cast<pid_t>(std::atol(e->d_name)));
  }
  closedir(d);
  return out;
}

void sleep_until(std::int64_t t) noexcept {
  const timespec ts = to_timespec(t);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

const char* wait_policy_name(WaitPolicy p) noexcept {
  switch (p) {
    case WaitPolicy::kSleep:
      return "sleep";
    case WaitPolicy::kSleepSpin:
      return "sleep-spin";
    case WaitPolicy::kSpin:
      return "spin";
    case WaitPolicy::kAdaptive:
      return "adaptive";
  }
  return "?";
}

std::optional<WaitPolicy> parse_wait_policy(std::string_view name) noexcept {
  for (WaitPolicy p :
       {WaitPolicy::kSleep, WaitPolicy::kSleepSpin, WaitPolicy::kSpin, WaitPolicy::kAdaptive})
    if (name == wait_policy_name(p)) return p;
  return std::nullopt;
}

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}

std::int64_t mono_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::vector<int> allowed_cpus() {
  cpu_set_t s;
  CPU_ZERO(&s);
  if (sched_getaffinity(0, sizeof s, &s) != 0) return {};
  return cpus_of(s);
}

std::string format_cpu_list(const std::vector<int>& cpus) {
  std::string out;
  for (std::size_t i = 0; i < cpus.size();) {
    std::size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(cpus[i]);
    if (j > i) out += '-' + std::to_string(cpus[j]);
    i = j + 1;
  }
  return out;
}

std::string memory_lock_problem(long long memlock_limit_bytes, bool cap_ipc_lock) {
  if (memlock_limit_bytes < 0 || cap_ipc_lock) return {};
  return "memory not locked: the memlock limit (" + std::to_string(memlock_limit_bytes / 1024) +
         " kB) would make later allocations fail once reached (raise it, ulimit -l unlimited, "
         "or grant CAP_IPC_LOCK)";
}

std::string lock_process_memory() {
  rlimit rl{};
  long long limit = -1;
  if (getrlimit(RLIMIT_MEMLOCK, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
    limit = static_cast<long long>(rl.rlim_cur);
  // CAP_IPC_LOCK (bit 14) in the effective set lifts the limit
  bool cap = false;
  {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
      if (line.rfind("CapEff:", 0) == 0)
        cap = (std::strtoull(line.c_str() + 7, nullptr, 16) >> 14) & 1u;
  }
  if (std::string p = memory_lock_problem(limit, cap); !p.empty()) return p;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};
  return std::string("mlockall refused: ") + std::strerror(errno);
}

void unlock_process_memory() noexcept { munlockall(); }

bool process_memory_locked() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmLck:", 0) == 0) return std::atol(line.c_str() + 6) > 0;
  return false;
}

void prefault_stack(std::size_t bytes) noexcept {
  // a volatile buffer the compiler cannot drop; one write per page is enough
  constexpr std::size_t kPage = 4096;
  constexpr std::size_t kMax = 1u << 20;
  bytes = std::min(bytes, kMax);
  volatile unsigned char* p = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += kPage) p[i] = 0;
}

std::string pin_current_thread(int cpu) {
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof s, &s);
  if (rc == 0) return {};
  return "pinning the haptic thread to CPU " + std::to_string(cpu) +
         " refused: " + std::strerror(rc);
}

std::string set_timer_slack(long ns) {
  if (prctl(PR_SET_TIMERSLACK, static_cast<unsigned long>(std::max(1L, ns)), 0, 0, 0) == 0)
    return {};
  return std::string("PR_SET_TIMERSLACK refused: ") + std::strerror(errno);
}

std::string set_fifo_priority(int priority) {
  sched_param sp{};
  sp.sched_priority =
      std::clamp(priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc == 0) return {};
  return std::strerror(rc);
}

std::optional<long> rt_runtime_us() {
  std::ifstream f("/proc/sys/kernel/sched_rt_runtime_us");
  long v = 0;
  if (f >> v) return v;
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------

struct CpuFence::Saved {
  pid_t tid;
  cpu_set_t mask;
};

CpuFence::CpuFence(int cpu) {
  if (cpu < 0) return;
  original_ = allowed_cpus();
  std::vector<int> others;
  for (int c : original_)
    if (c != cpu) others.push_back(c);
  if (others.size() == original_.size()) {
    problem_ = "CPU " + std::to_string(cpu) + " is not one this process may use (" +
               format_cpu_list(original_) + ")";
    return;
  }
  if (others.empty()) {
    problem_ = "CPU " + std::to_string(cpu) +
               " is the only one this process may use: the other threads cannot be kept off it";
    return;
  }
  saved_ = new std::vector<Saved>();
  const cpu_set_t fenced = set_of(others);
  for (pid_t tid : process_threads()) {
    Saved s{tid, {}};
    CPU_ZERO(&s.mask);
    if (sched_getaffinity(tid, sizeof s.mask, &s.mask) != 0) continue;
    if (!CPU_ISSET(cpu, &s.mask)) continue;  // already off it
    cpu_set_t m = s.mask;
    CPU_CLR(cpu, &m);
    if (CPU_COUNT(&m) == 0) m = fenced;
    if (sched_setaffinity(tid, sizeof m, &m) == 0) {
      saved_->push_back(s);
      ++moved_;
    }
  }
  active_ = true;
}

CpuFence::~CpuFence() {
  if (!saved_) return;
  const cpu_set_t original = set_of(original_);
  for (pid_t tid : process_threads()) {
    const auto it = std::find_if(saved_->begin(), saved_->end(),
                                 [tid](const Saved& s) { return s.tid == tid; });
    const cpu_set_t& m = it != saved_->end() ? it->mask : original;
    sched_setaffinity(tid, sizeof m, &m);
  }
  delete saved_;
}

// ---------------------------------------------------------------------------------------------

DeadlineWaiter::DeadlineWaiter(WaitPolicy policy, std::int64_t margin_ns, std::int64_t period_ns,
                               std::int64_t chunk_ns) noexcept
    : policy_(policy), chunk_(std::max<std::int64_t>(0, chunk_ns)) {
  // a fixed margin spins at most a quarter of the period, the adaptive one up to half
  margin_max_ =
      std::max<std::int64_t>(0, policy == WaitPolicy::kAdaptive ? period_ns / 2 : period_ns / 4);
  margin_min_ = std::clamp<std::int64_t>(margin_ns, 0, margin_max_);
  margin_ = margin_min_;
}

void DeadlineWaiter::adapt(std::int64_t late) noexcept {
  const auto l = static_cast<std::int32_t>(std::min<std::int64_t>(late, INT32_MAX));
  window_[static_cast<std::size_t>(next_)] = l;
  next_ = (next_ + 1) % kWindow;
  n_ = std::min(n_ + 1, kWindow);
  // a late wake-up widens the margin at once; every full window it follows the window's max
  if (late + kAdaptiveGuard > margin_) margin_ = std::min(margin_max_, late + kAdaptiveGuard);
  if (next_ == 0 && n_ == kWindow) {
    std::int32_t mx = 0;
    for (std::int32_t v : window_) mx = std::max(mx, v);
    margin_ = std::clamp<std::int64_t>(mx + kAdaptiveGuard, margin_min_, margin_max_);
  }
}

std::int64_t DeadlineWaiter::wait_until(std::int64_t deadline_ns,
                                        const std::atomic<bool>& stop) noexcept {
  std::int64_t late = -1;
  if (policy_ != WaitPolicy::kSpin) {
    const std::int64_t margin = policy_ == WaitPolicy::kSleep ? 0 : margin_;
    const std::int64_t target = deadline_ns - margin;
    std::int64_t now = mono_ns();
    if (now < target) {
      // in chunks: the CPU is never idle for longer than chunk_
      if (chunk_ > 0) {
        for (; target - now > chunk_ && !stop.load(std::memory_order_relaxed); now = mono_ns()) {
          sleep_until(now + chunk_);
          ++sleeps_;
        }
      }
      sleep_until(target);
      ++sleeps_;
      late = std::max<std::int64_t>(0, mono_ns() - target);
      if (policy_ == WaitPolicy::kAdaptive) adapt(late);
    }
  }
  // spin the rest on the clock (no pause instruction: in a VM, pause loops can make the host
  // deschedule the virtual CPU)
  while (mono_ns() < deadline_ns && !stop.load(std::memory_order_relaxed)) {
  }
  return late;
}

}  // namespace af
