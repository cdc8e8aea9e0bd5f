#include "runtime/timing.h"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace vsds::runtime {

int64_t MonotonicNowNs() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

namespace {
constexpr double kBinRatio = 1.01;        // 1 % bins
constexpr double kMaxHistogramNs = 1e11;  // 100 s; anything longer lands in the last bin
const double kLogRatio = std::log(kBinRatio);
const int kBins = int(std::ceil(std::log(kMaxHistogramNs) / std::log(kBinRatio))) + 2;
}  // namespace

DurationHistogram::DurationHistogram() : bins_(kBins, 0) {}

void DurationHistogram::Add(double ns) noexcept {
  if (!(ns >= 0)) ns = 0;
  int b = ns < 1 ? 0 : 1 + int(std::log(ns) / kLogRatio);
  if (b >= kBins) b = kBins - 1;
  ++bins_[b];
  ++count_;
  sum_ns_ += ns;
  if (ns > max_ns_) max_ns_ = ns;
}

double DurationHistogram::Percentile(double p) const noexcept {
  if (count_ == 0) return 0;
  const double target = p * double(count_);
  uint64_t cum = 0;
  for (int b = 0; b < kBins; ++b) {
    cum += bins_[b];
    if (double(cum) >= target && bins_[b] > 0) {
      const double upper = b == 0 ? 1.0 : std::exp(double(b) * kLogRatio);
      return upper < max_ns_ ? upper : max_ns_;
    }
  }
  return max_ns_;
}

bool RealtimeOptions::IsValid(std::string* error) const {
  if (fifo_priority < 0 || fifo_priority > 99) {
    *error = "fifo_priority must be in [0, 99]";
    return false;
  }
  if (cpu < kAutoCpu) {
    *error = "cpu must be -2 (automatic), -1 (no pinning) or a CPU index";
    return false;
  }
  return true;
}

int ResolveLoopCpu(int cpu) noexcept {
  if (cpu != RealtimeOptions::kAutoCpu) return cpu;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0 || CPU_COUNT(&set) < 2)
    return RealtimeOptions::kNoCpu;
  for (int c = CPU_SETSIZE - 1; c >= 0; --c) {
    if (CPU_ISSET(c, &set)) return c;
  }
  return RealtimeOptions::kNoCpu;
}

RealtimeSetupReport SetUpRealtime(const RealtimeOptions& options) {
  RealtimeSetupReport report;
  if (options.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.memory_locked = true;
    } else {
      report.warnings.push_back(std::string("mlockall failed (") + std::strerror(errno) +
                                "): page faults may add latency; raise RLIMIT_MEMLOCK");
    }
  }
  if (options.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = options.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      report.fifo_scheduling = true;
    } else {
      report.warnings.push_back(std::string("SCHED_FIFO priority ") +
                                std::to_string(options.fifo_priority) + " not permitted (" +
                                std::strerror(rc) + "): running under the default scheduler");
    }
  }
  const int cpu = ResolveLoopCpu(options.cpu);
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (rc == 0) {
      report.cpu_pinned = true;
      report.cpu = cpu;
    } else {
      report.warnings.push_back("cannot pin to CPU " + std::to_string(cpu) + " (" +
                                std::strerror(rc) + "): not pinned");
    }
  }
  return report;
}

namespace {

// The process's locked memory in kB (VmLck of /proc/self/status); -1 when it cannot be read.
long LockedMemoryKb() {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return -1;
  char line[256];
  long kb = -1;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (std::sscanf(line, "VmLck: %ld kB", &kb) == 1) break;
  }
  std::fclose(f);
  return kb;
}

}  // namespace

RealtimeScope::RealtimeScope(const RealtimeOptions& options) {
  have_policy_ = pthread_getschedparam(pthread_self(), &policy_, &param_) == 0;
  have_affinity_ = pthread_getaffinity_np(pthread_self(), sizeof(affinity_), &affinity_) == 0;
  // Unlock at the end only what this run locked: a process that locked its memory itself keeps it.
  const bool was_unlocked = LockedMemoryKb() == 0;
  report_ = SetUpRealtime(options);
  unlock_memory_ = report_.memory_locked && was_unlocked;
}

RealtimeScope::~RealtimeScope() {
  if (report_.fifo_scheduling && have_policy_)
    pthread_setschedparam(pthread_self(), policy_, &param_);
  if (report_.cpu_pinned && have_affinity_) {
    pthread_setaffinity_np(pthread_self(), sizeof(affinity_), &affinity_);
  }
  if (unlock_memory_) munlockall();
}

bool ConfineHousekeepingThread(const HousekeepingOptions& options) noexcept {
  if (!options.enabled) return true;
  // Created by a real-time thread, it inherited SCHED_FIFO: the nice value below would not apply.
  int policy = SCHED_OTHER;
  sched_param param{};
  bool ok = pthread_getschedparam(pthread_self(), &policy, &param) == 0;
  if (ok && policy != SCHED_OTHER) {
    param.sched_priority = 0;
    ok = pthread_setschedparam(pthread_self(), SCHED_OTHER, &param) == 0;
  }
  // Linux: setpriority on a thread id sets that thread's nice value only. Relative to the nice it
  // was started with (a run started under `nice` stays below its loop), at most 19.
  const id_t tid = id_t(syscall(SYS_gettid));
  errno = 0;
  const int base = getpriority(PRIO_PROCESS, tid);
  ok = errno == 0 && setpriority(PRIO_PROCESS, tid, std::min(19, base + options.nice)) == 0 && ok;
  if (options.loop_cpu >= 0 && options.loop_cpu < CPU_SETSIZE) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return false;
    CPU_CLR(options.loop_cpu, &set);
    if (CPU_COUNT(&set) == 0) {
      // Created by the pinned loop thread: every online CPU but the loop's.
      const long online = sysconf(_SC_NPROCESSORS_ONLN);
      for (long c = 0; c < online && c < CPU_SETSIZE; ++c) {
        if (c != options.loop_cpu) CPU_SET(int(c), &set);
      }
    }
    ok =
        CPU_COUNT(&set) > 0 && pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0 && ok;
  }
  return ok;
}

PeriodicTimer::PeriodicTimer(double rate_hz) : period_ns_(int64_t(std::llround(1e9 / rate_hz))) {}

void PeriodicTimer::Start() noexcept {
  deadline_ns_ = MonotonicNowNs() + period_ns_;
  consecutive_ = 0;
}

int64_t PeriodicTimer::WaitNextPeriod() noexcept {
  timespec ts;
  ts.tv_sec = time_t(deadline_ns_ / 1000000000LL);
  ts.tv_nsec = long(deadline_ns_ % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    // A signal (SIGINT for a ramped stop) interrupts the sleep: sleep again to the same deadline.
  }
  const int64_t late = MonotonicNowNs() - deadline_ns_;
  return late > 0 ? late : 0;
}

bool PeriodicTimer::EndPeriod(TimingStats* stats) noexcept {
  const int64_t now = MonotonicNowNs();
  const int64_t next = deadline_ns_ + period_ns_;
  ++stats->periods;
  bool overrun = false;
  if (now > next) {
    overrun = true;
    ++stats->overruns;
    ++consecutive_;
    if (consecutive_ > stats->longest_overrun_run) stats->longest_overrun_run = consecutive_;
    const double lateness = double(now - next);
    if (lateness > stats->worst_overrun_ns) stats->worst_overrun_ns = lateness;
    // Skip the deadlines already in the past: the next period starts at the first future one.
    const int64_t skipped = (now - next) / period_ns_ + 1;
    stats->missed_periods += uint64_t(skipped);
    deadline_ns_ = next + skipped * period_ns_;
  } else {
    consecutive_ = 0;
    deadline_ns_ = next;
  }
  return overrun;
}

}  // namespace vsds::runtime
