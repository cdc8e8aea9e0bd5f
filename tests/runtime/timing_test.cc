#include "runtime/timing.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <utility>

#include "runtime/log_writer.h"
#include "testing/test_paths.h"
#include "testing/threads.h"

namespace vsds::runtime {
namespace {

// Histogram bins are 1 % wide: a percentile is within 1 % (plus one bin) of the exact order
// statistic.
constexpr double kHistogramRelTol = 0.011;

TEST(DurationHistogram, PercentilesMatchSortedSamples) {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> d(std::log(500.0), 0.6);
  std::vector<double> xs(20000);
  DurationHistogram h;
  for (double& x : xs) {
    x = d(rng);
    h.Add(x);
  }
  std::sort(xs.begin(), xs.end());
  for (double p : {0.5, 0.9, 0.99}) {
    const double exact = xs[size_t(std::ceil(p * double(xs.size()))) - 1];
    EXPECT_NEAR(h.Percentile(p), exact, kHistogramRelTol * exact) << "p=" << p;
  }
  EXPECT_DOUBLE_EQ(h.max_ns(), xs.back());
  EXPECT_DOUBLE_EQ(h.Percentile(1.0), xs.back());
  EXPECT_EQ(h.count(), xs.size());
}

TEST(DurationHistogram, EmptyIsZero) {
  DurationHistogram h;
  EXPECT_EQ(h.Percentile(0.5), 0);
  EXPECT_EQ(h.max_ns(), 0);
}

void BusyWaitNs(int64_t ns) {
  const int64_t until = MonotonicNowNs() + ns;
  while (MonotonicNowNs() < until) {
  }
}

// The accounting logic, with injected late periods (the machine has no RT kernel, so the other
// periods may overrun too: the checks are lower bounds on what was injected).
TEST(PeriodicTimer, CountsInjectedOverrunsAndSkipsMissedDeadlines) {
  PeriodicTimer timer(1000);  // 1 ms
  TimingStats stats;
  timer.Start();
  int injected = 0;
  for (int k = 0; k < 40; ++k) {
    timer.WaitNextPeriod();
    if (k >= 20 && k < 24) {  // a burst of 4 periods of 2.5 ms work
      BusyWaitNs(2500000);
      ++injected;
    }
    timer.EndPeriod(&stats);
  }
  EXPECT_EQ(stats.periods, 40u);
  EXPECT_GE(stats.overruns, uint64_t(injected));
  EXPECT_GE(stats.longest_overrun_run, 4u);
  EXPECT_GE(stats.worst_overrun_ns, 1.4e6);  // 2.5 ms work - 1 ms period, minus slack
  // Each 2.5 ms period passes the next deadline and the one after: at least 2 skipped each.
  EXPECT_GE(stats.missed_periods, uint64_t(2 * injected));
}

TEST(PeriodicTimer, AbsoluteDeadlinesKeepTheAverageRate) {
  PeriodicTimer timer(2000);  // 0.5 ms
  TimingStats stats;
  timer.Start();
  const int64_t t0 = MonotonicNowNs();
  for (int k = 0; k < 200; ++k) {
    timer.WaitNextPeriod();
    timer.EndPeriod(&stats);
  }
  const double elapsed_s = double(MonotonicNowNs() - t0) * 1e-9;
  // 200 periods of 0.5 ms = 0.1 s; absolute deadlines do not accumulate wake-up latency, so the
  // elapsed time stays near 0.1 s plus at most the skipped periods.
  EXPECT_GE(elapsed_s, 0.0995);
  EXPECT_LE(elapsed_s, 0.1 + 0.0005 * double(stats.missed_periods) + 0.02);
}

TEST(Realtime, SetUpNeverFailsAndExplainsWhatWasRefused) {
  RealtimeOptions o;
  o.lock_memory = false;  // do not lock the test process's memory
  o.fifo_priority = 0;
  o.cpu = 0;
  RealtimeSetupReport r;
  std::thread t([&] { r = SetUpRealtime(o); });  // pin a scratch thread, not the test runner
  t.join();
  EXPECT_TRUE(r.cpu_pinned || !r.warnings.empty());
  RealtimeOptions bad;
  bad.fifo_priority = 200;
  std::string e;
  EXPECT_FALSE(bad.IsValid(&e));
  RealtimeOptions bad_cpu;
  bad_cpu.cpu = -3;
  EXPECT_FALSE(bad_cpu.IsValid(&e));
  EXPECT_NE(e.find("cpu"), std::string::npos);
}

// By default a real-time loop is pinned to the last CPU it may use, so that the log writer, the
// monitor and a monitor's client (a browser) keep off it; with a single CPU it floats, and an
// explicit CPU or kNoCpu is kept. A floating loop let a connected page raise the overruns (issue
// 16: 146 against 261 over nine rounds).
TEST(Realtime, TheLoopIsPinnedToTheLastAllowedCpuByDefault) {
  EXPECT_EQ(RealtimeOptions{}.cpu, RealtimeOptions::kAutoCpu);
  EXPECT_EQ(ResolveLoopCpu(RealtimeOptions::kNoCpu), -1);
  EXPECT_EQ(ResolveLoopCpu(0), 0);
  EXPECT_EQ(ResolveLoopCpu(5), 5);
  cpu_set_t mask;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(mask), &mask), 0);
  int last = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &mask)) last = c;
  }
  EXPECT_EQ(ResolveLoopCpu(RealtimeOptions::kAutoCpu), CPU_COUNT(&mask) >= 2 ? last : -1);
  // The default set-up on a fresh thread, confined to `only_cpu` first when it is >= 0.
  const auto default_setup_on_a_thread = [](int only_cpu) {
    RealtimeSetupReport report;
    int resolved = -2;
    std::thread t([&] {
      if (only_cpu >= 0) {
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(only_cpu, &one);
        pthread_setaffinity_np(pthread_self(), sizeof(one), &one);
      }
      resolved = ResolveLoopCpu(RealtimeOptions::kAutoCpu);
      RealtimeOptions o;
      o.lock_memory = false;
      o.fifo_priority = 0;
      report = SetUpRealtime(o);
    });
    t.join();
    return std::make_pair(resolved, report);
  };
  // A thread confined to one CPU has no other CPU to give its housekeeping: the loop floats.
  const auto [single, confined] = default_setup_on_a_thread(last);
  EXPECT_EQ(single, -1);
  EXPECT_FALSE(confined.cpu_pinned);
  EXPECT_EQ(confined.cpu, -1);
  if (CPU_COUNT(&mask) >= 2) {
    const auto [resolved, free] = default_setup_on_a_thread(-1);
    EXPECT_EQ(resolved, last);
    EXPECT_TRUE(free.cpu_pinned);
    EXPECT_EQ(free.cpu, last);
  }
}

// A run's real-time set-up ends with the run: the loop thread's policy, priority and affinity are
// what they were before, and memory locked for the run is unlocked. Before RealtimeScope a second
// run in the same process (a notebook, the benchmarks) started from a SCHED_FIFO thread pinned to
// the loop's CPU, and its log writer and monitor threads were created real-time.
TEST(Realtime, TheScopeRestoresTheThreadAndTheProcessAfterTheRun) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two CPUs";
  RealtimeOptions o;
  o.fifo_priority = 10;
  o.cpu = 1;
  o.lock_memory = true;
  bool inside_fifo = false, inside_pinned = false, permitted = false;
  int policy_after = -1;
  cpu_set_t before, after;
  std::thread t([&] {
    pthread_getaffinity_np(pthread_self(), sizeof(before), &before);
    {
      RealtimeScope scope(o);
      permitted = scope.report().fifo_scheduling && scope.report().cpu_pinned;
      int policy = -1;
      sched_param p{};
      pthread_getschedparam(pthread_self(), &policy, &p);
      inside_fifo = policy == SCHED_FIFO && p.sched_priority == 10;
      cpu_set_t now;
      pthread_getaffinity_np(pthread_self(), sizeof(now), &now);
      inside_pinned = CPU_COUNT(&now) == 1 && CPU_ISSET(1, &now);
    }
    sched_param p{};
    pthread_getschedparam(pthread_self(), &policy_after, &p);
    pthread_getaffinity_np(pthread_self(), sizeof(after), &after);
  });
  t.join();
  if (!permitted) GTEST_SKIP() << "SCHED_FIFO or pinning not permitted here";
  EXPECT_TRUE(inside_fifo);
  EXPECT_TRUE(inside_pinned);
  EXPECT_EQ(policy_after, SCHED_OTHER);
  EXPECT_TRUE(CPU_EQUAL(&before, &after));
  // The test process locked nothing itself, so nothing stays locked (VmLck).
  std::ifstream status("/proc/self/status");
  std::string line;
  long locked_kb = -1;
  while (std::getline(status, line)) {
    if (line.rfind("VmLck:", 0) == 0) locked_kb = std::stol(line.substr(6));
  }
  EXPECT_EQ(locked_kb, 0);
}

// A housekeeping thread created by a real-time thread pinned to the loop's CPU inherits SCHED_FIFO
// and that one CPU: confining it puts it under the default scheduler on the other CPUs.
TEST(Housekeeping, AThreadCreatedByTheLoopThreadLeavesItsPolicyAndCpu) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two CPUs";
  RealtimeOptions o;
  o.fifo_priority = 10;
  o.cpu = 0;
  o.lock_memory = false;
  bool permitted = false, confined = false, off_loop_cpu = false;
  int child_policy = -1;
  std::thread t([&] {
    RealtimeScope scope(o);
    permitted = scope.report().fifo_scheduling && scope.report().cpu_pinned;
    std::thread child([&] {
      confined = ConfineHousekeepingThread({true, 0});
      sched_param p{};
      pthread_getschedparam(pthread_self(), &child_policy, &p);
      cpu_set_t now;
      pthread_getaffinity_np(pthread_self(), sizeof(now), &now);
      off_loop_cpu = CPU_COUNT(&now) > 0 && !CPU_ISSET(0, &now);
    });
    child.join();
  });
  t.join();
  if (!permitted) GTEST_SKIP() << "SCHED_FIFO or pinning not permitted here";
  EXPECT_TRUE(confined);
  EXPECT_EQ(child_policy, SCHED_OTHER);
  EXPECT_TRUE(off_loop_cpu);
}

// The log writer of a real-time run with its loop on CPU 0 keeps off CPU 0 and runs at nice 10;
// in a lock-step run (not enabled) it is left where it was created.
TEST(Housekeeping, TheLogWriterLeavesTheLoopsCpuAndYieldsToIt) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two CPUs";
  const pid_t self = vsds::testing::CurrentTid();
  // Relative to the test's own nice (ctest may itself run under `nice`).
  const int base = getpriority(PRIO_PROCESS, id_t(self));
  const int lowered = std::min(19, base + 10);
  if (lowered == base) GTEST_SKIP() << "the test already runs at nice 19";
  for (const bool enabled : {true, false}) {
    LogWriterOptions o;
    o.housekeeping = {enabled, 0};
    LogWriter log(o);
    log.Open(vsds::testing::MakeTempDir("housekeeping") + "/run.csv", {});
    // The writer confines itself first thing; give its thread a moment to start.
    std::vector<vsds::testing::ThreadPlace> writer;
    // Up to 20 s: on a loaded machine the new thread may wait long for its first slice.
    for (int attempt = 0; attempt < 4000 && writer.empty(); ++attempt) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      for (const auto& t : vsds::testing::ProcessThreads()) {
        if (t.tid != self && (!enabled || t.nice == lowered)) writer.push_back(t);
      }
    }
    ASSERT_EQ(writer.size(), 1u) << "enabled " << enabled;
    EXPECT_EQ(writer[0].Allows(0), !enabled);
    EXPECT_EQ(writer[0].nice, enabled ? lowered : base);
    log.Close({});
  }
}

}  // namespace
}  // namespace vsds::runtime
