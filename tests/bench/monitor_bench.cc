// Monitor benchmarks (issue 16): does a connected monitor page cost the real-time loop anything?
//   BM_Realtime10kHz/client:0: an 8 s run of case 1 at 10 kHz under the absolute-deadline timer (no
//   RT
//     kernel here), logged, no monitor.
//   BM_Realtime10kHz/client:1: the same run with `vsds run --monitor`'s server and one SSE client
//   reading
//     the stream the whole time (what the page's EventSource does; the browser's drawing is not
//     in the process and only competes for the CPUs).
// Counters: step time p50/p99/max, overruns and wake-up latency of the loop; records dropped by the
// log ring; samples the monitor's queue dropped and stream bytes read by the client.
// The criterion (issue 16): step p99 and overruns with a client within 10 % of those without.
#include <benchmark/benchmark.h>

#include <atomic>
#include <thread>

#include "bundle/run.h"
#include "common/json_io.h"
#include "config/controller_config.h"
#include "monitor/monitor.h"
#include "synthesis/design.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

// Last: httplib.h includes <resolv.h>, whose `_res` macro breaks Eigen's headers included after it.
#include <httplib.h>

namespace vsds::monitor {
namespace {

struct Files {
  std::string config, scenario, rig;
  Files() {
    const std::string src = vsds::testing::SourceDir(), dir = vsds::testing::MakeTempDir("mbench");
    config::ControllerConfig cfg =
        synthesis::Synthesize(synthesis::LoadDesign(src + "/data/designs/default.json")).config;
    config = dir + "/controller.json";
    config::SaveControllerConfig(config, cfg);
    scenario = src + "/data/scenarios/case1.json";
    // A tunnel that spins down fast: the restrained hold after the stop is short.
    Json rig = ReadJsonFile(src + "/data/rig/default.json");
    rig["tunnel"]["wind_down_mps_per_s"] = 20.0;
    this->rig = dir + "/rig.json";
    vsds::testing::WriteTextFile(this->rig, rig.dump());
  }
};

void BM_Realtime10kHz(benchmark::State& state) {
  static const Files files;
  const bool with_client = state.range(0) != 0;
  const bool pinned = state.range(2) != 0;
  for (auto _ : state) {
    bundle::RunOptions o;
    o.config_path = files.config;
    o.scenario_path = files.scenario;
    o.rig_params_path = files.rig;
    o.duration_s = 8;
    o.realtime = true;
    // pinned: the default (--cpu -2), the loop on the last CPU, the writer and the monitor's
    // threads confined to the others; else `--cpu -1`, the loop floats (SCHED_FIFO only).
    if (!pinned) o.realtime_options.cpu = runtime::RealtimeOptions::kNoCpu;
    o.overrun_consecutive_max = o.overrun_total_max = 1 << 30;  // measure, do not stop
    o.log_path = vsds::testing::MakeTempDir("mbench_run") + "/run.csv";
    MonitorOptions mo;
    mo.endpoint = ParseEndpoint("127.0.0.1:0", "bench");
    mo.token = NewToken();
    mo.housekeeping = o.Housekeeping();
    Monitor mon(mo);
    runtime::ParamSlot slot;
    std::atomic<bool> stop{false}, wind_off{false}, done{false};
    std::atomic<uint64_t> bytes{0};
    std::thread client;
    if (with_client) {
      mon.AttachLive({&slot, &stop, &wind_off});
      std::string error;
      if (!mon.Start(&error)) state.SkipWithError(error.c_str());
      o.live_changes = &slot;
      o.operator_stop = &stop;
      o.operator_wind_off = &wind_off;
      o.record_tap = &mon;
      o.on_start = [&mon](const bundle::LiveRunInfo& info) { mon.OnRunStart(info); };
      client = std::thread([&] {
        httplib::Client c("127.0.0.1", mon.port());
        c.set_read_timeout(2);
        while (!done.load()) {
          c.Get("/api/stream", [&](const char*, size_t n) {
            bytes += n;
            return !done.load();
          });
        }
      });
    }
    const bundle::RunReport r = bundle::ExecuteRun(o);
    done = true;
    if (client.joinable()) client.join();
    const bundle::TimingSummary& t = r.summary.timing;
    state.counters["periods"] = double(r.summary.periods);
    state.counters["overruns"] = double(t.overruns_total);
    state.counters["step_p50_us"] = t.step_time_ns.p50 * 1e-3;
    state.counters["step_p99_us"] = t.step_time_ns.p99 * 1e-3;
    state.counters["step_max_us"] = t.step_time_ns.max * 1e-3;
    if (t.wake_latency_ns) {
      state.counters["wake_p99_us"] = t.wake_latency_ns->p99 * 1e-3;
      state.counters["wake_max_us"] = t.wake_latency_ns->max * 1e-3;
    }
    state.counters["log_dropped"] = r.summary.log ? double(r.summary.log->records_dropped) : 0;
    state.counters["monitor_dropped"] = double(mon.counters().samples_dropped);
    state.counters["stream_kB"] = double(bytes.load()) * 1e-3;
    mon.Stop();
  }
}
// Three rounds, without and with the client interleaved, so that a change of the machine's load
// during the benchmark hits both alike.
BENCHMARK(BM_Realtime10kHz)
    ->ArgNames({"client", "round", "pinned"})
    ->Apply([](benchmark::internal::Benchmark* b) {
      for (int pinned = 1; pinned >= 0; --pinned) {
        for (int round = 1; round <= 3; ++round) {
          b->Args({0, round, pinned});
          b->Args({1, round, pinned});
        }
      }
    })
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace vsds::monitor

BENCHMARK_MAIN();
