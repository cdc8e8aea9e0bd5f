// The campaign benchmark (issue 15): a 20-airspeed sweep of case 1, the simulated rig and the
// ideal springs beside it, 60 s runs, on one worker per core, with the onset bisection. Target:
// under 60 s wall time on the 2-core machine. Wall time is the figure (UseRealTime); the sweep's
// own CPU time is in the work threads, so the process's (getrusage) is the counter cpu_s, the
// steadier figure on a loaded machine: wall time on an idle machine is about cpu_s / workers.
// The target is for one tap per airspeed (taps 1); taps 8 (vsds sweep's default) adds
// the tap ensemble below flutter, its cost beside it (the counter runs counts every run).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <string>

#include "campaign/parallel.h"
#include "campaign/sweep.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace {

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void BM_Sweep20Airspeeds(benchmark::State& state) {
  vsds::campaign::SweepOptions o;
  o.config_path = vsds::testing::SourceDir() + "/reports/demo/controller.json";
  o.scenario_path = vsds::testing::SourceDir() + "/data/scenarios/case1.json";
  o.airspeeds = vsds::campaign::ParseAirspeeds("11:0.3:16.7", "airspeeds");  // 20 airspeeds
  o.duration_s = 60.0;
  o.bisect = state.range(0) != 0;
  o.taps = static_cast<int>(state.range(1));
  o.out_dir = vsds::testing::MakeTempDir("sweep_bench");
  size_t runs = 0;
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) {
    const vsds::campaign::SweepResult r = vsds::campaign::RunSweep(o, nullptr);
    runs = r.points.size();
    for (const vsds::campaign::SweepPoint& p : r.points) {
      if (p.rig != "ideal" && !p.taps.empty()) runs += p.taps.size() - 1;  // the ensemble's taps
    }
    benchmark::DoNotOptimize(r.points.back().figures.alpha_amplitude_rad);
  }
  state.counters["runs"] = static_cast<double>(runs);
  state.counters["cpu_s"] = (ProcessCpuSeconds() - cpu0) / static_cast<double>(state.iterations());
  state.counters["workers"] = vsds::campaign::WorkerCount(o.jobs);
}
BENCHMARK(BM_Sweep20Airspeeds)
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({1, 8})
    ->ArgNames({"bisect", "taps"})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
