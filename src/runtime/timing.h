#pragma once
// Periodic timing of the real-time loop: absolute-deadline sleeps (clock_nanosleep TIMER_ABSTIME on
// CLOCK_MONOTONIC, so a late period does not push every later deadline back), process set-up for
// real-time (mlockall, SCHED_FIFO, CPU affinity: each when permitted, otherwise a warning and go
// on), and the accounting: overruns (total, worst, longest consecutive run), wake-up latency and
// step-time histograms with p50/p99/max. All per-period methods are real-time safe.
#include <sched.h>

#include <cstdint>
#include <string>
#include <vector>

namespace vsds::runtime {

// Monotonic clock in nanoseconds.
int64_t MonotonicNowNs() noexcept;

// Histogram of durations in geometric bins 1 % wide from 1 ns to 100 s: percentiles are good to 1 %
// without storing samples, and Add() is O(1) with no allocation (bins allocated in the
// constructor).
class DurationHistogram {
 public:
  DurationHistogram();
  void Add(double ns) noexcept;
  uint64_t count() const noexcept { return count_; }
  double max_ns() const noexcept { return max_ns_; }
  double mean_ns() const noexcept { return count_ ? sum_ns_ / double(count_) : 0; }
  // The p-quantile (0 < p <= 1): upper edge of the bin holding it, clamped to the maximum seen.
  double Percentile(double p) const noexcept;

 private:
  std::vector<uint32_t> bins_;
  uint64_t count_ = 0;
  double max_ns_ = 0;
  double sum_ns_ = 0;
};

struct RealtimeOptions {
  bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE): no page faults in the loop
  int fifo_priority = 80;   // SCHED_FIFO priority of the loop thread; 0 = leave the scheduler alone
  // Pin the loop thread to this CPU; kNoCpu = no pinning; kAutoCpu (the default) = the last CPU
  // the process may use, when it may use two or more (ResolveLoopCpu).
  int cpu = kAutoCpu;
  static constexpr int kNoCpu = -1;
  static constexpr int kAutoCpu = -2;
  bool IsValid(std::string* error) const;
};

// The CPU the loop is pinned to for RealtimeOptions::cpu: that CPU when one is given, -1 for
// kNoCpu, and for kAutoCpu the highest CPU in the calling thread's affinity mask when the mask
// holds at least two (the others are left to the log writer, the monitor and the rest of the
// machine), else -1. A floating loop shares every CPU with the threads that serve it and with the
// monitor's client; pinned, those keep off its CPU (ConfineHousekeepingThread). NOT real-time safe.
int ResolveLoopCpu(int cpu) noexcept;

struct RealtimeSetupReport {
  bool memory_locked = false;
  bool fifo_scheduling = false;
  bool cpu_pinned = false;
  int cpu = -1;                       // the loop's CPU when pinned
  std::vector<std::string> warnings;  // what was not permitted and why (the caller prints them)
};

// NOT real-time safe. Call from the loop thread before the loop. Never fails: anything not
// permitted (no CAP_SYS_NICE, RLIMIT_MEMLOCK, no such CPU) becomes a warning. RealtimeScope undoes
// it; prefer that.
RealtimeSetupReport SetUpRealtime(const RealtimeOptions& options);

// The loop thread's real-time set-up for one run (SetUpRealtime), undone when the scope ends: the
// thread's scheduling policy, priority and CPU affinity return to what they were, and memory
// locked here is unlocked (memory the process had locked before stays locked). Without it a
// process that runs more than once (a notebook through the Python module, the benchmarks) keeps a
// SCHED_FIFO thread pinned to the loop's CPU after the run, and every thread it creates later
// inherits that policy: the next run's log writer and monitor threads then compete with their
// loop as real-time threads. NOT real-time safe; construct and destroy on the loop thread.
class RealtimeScope {
 public:
  explicit RealtimeScope(const RealtimeOptions& options);
  ~RealtimeScope();
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;
  const RealtimeSetupReport& report() const noexcept { return report_; }

 private:
  RealtimeSetupReport report_;
  int policy_ = 0;
  sched_param param_{};
  cpu_set_t affinity_{};
  bool have_policy_ = false, have_affinity_ = false, unlock_memory_ = false;
};

// The threads that serve a real-time run but are not its loop (the log writer, the monitor's
// server, workers and publisher): what they may take from the loop.
struct HousekeepingOptions {
  bool enabled = false;  // a real-time run: confine these threads; lock-step: leave them alone
  int loop_cpu = -1;     // the loop's CPU (RealtimeOptions::cpu); -1 = the loop is not pinned
  int nice = 10;  // how much nicer than the process they run (at most 19; the loop is SCHED_FIFO)
};

// NOT real-time safe. Call at the start of such a thread. When enabled, it puts the calling thread
// under the default scheduler (a thread created by a real-time thread inherits SCHED_FIFO), lowers
// it to options.nice and, when the loop is pinned, keeps it on the other online CPUs, so that
// neither its work nor the kernel's on its behalf (the loopback TCP stack, file writes) runs on the
// CPU where the loop wakes. Threads it creates afterwards inherit both. Best effort: false when
// something was not permitted or there is no other CPU.
bool ConfineHousekeepingThread(const HousekeepingOptions& options) noexcept;

// Per-run timing figures.
struct TimingStats {
  uint64_t periods = 0;
  uint64_t overruns = 0;              // periods whose work ended after the next deadline
  uint64_t longest_overrun_run = 0;   // longest run of consecutive overruns
  uint64_t missed_periods = 0;        // deadlines skipped entirely after late periods
  double worst_overrun_ns = 0;        // largest lateness past the next deadline
  DurationHistogram step_ns;          // work per period (read -> write)
  DurationHistogram control_ns;       // control computation only (observer, laws, controllers)
  DurationHistogram wake_latency_ns;  // real-time mode: wake-up time minus deadline
};

// Absolute-deadline periodic timer. Usage per period: WaitNextPeriod(); work; EndPeriod().
class PeriodicTimer {
 public:
  explicit PeriodicTimer(double rate_hz);
  // Anchors the first deadline one period from now.
  void Start() noexcept;
  // Sleeps until the current deadline; returns the wake-up latency in ns (>= 0).
  int64_t WaitNextPeriod() noexcept;
  // Closes the period whose deadline was the last waited one. Returns true on an overrun (work
  // ended after the following deadline); then the deadlines that already passed are skipped
  // (counted as missed) instead of being run back-to-back to catch up.
  bool EndPeriod(TimingStats* stats) noexcept;
  int64_t period_ns() const noexcept { return period_ns_; }

 private:
  int64_t period_ns_;
  int64_t deadline_ns_ = 0;  // the deadline of the period being executed
  uint64_t consecutive_ = 0;
};

}  // namespace vsds::runtime
