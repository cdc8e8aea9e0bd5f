// Runtime benchmarks. Timings live here, never in pass/fail tests.
//   BM_ControlStep_UieLqgMeso: the control computation of one period (MESO on both DOFs, the two
//     virtual laws, two UIE-LQG DofController steps, the supervisor's limits) on the config that
//     `vsds synthesize` makes from data/designs/default.json; per-step p50/p99 from a histogram
//     (each sample includes one clock_gettime pair, ~20-40 ns on this machine).
//   BM_LoopPeriod_Sim: a whole lock-step period with the simulated rig and the log ring.
//   BM_Udp*, BM_LogRingPush: the protocol and logging costs per period.
//   BM_Realtime30s: 30 s at 10 kHz under the absolute-deadline timer (no RT kernel here): overruns,
//     step time and wake-up latency figures for the README.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <vector>

#include "bundle/adapters.h"
#include "bundle/run.h"
#include "bundle/sim_backend.h"
#include "runtime/log_writer.h"
#include "runtime/loop.h"
#include "runtime/safety.h"
#include "runtime/timing.h"
#include "runtime/udp_protocol.h"
#include "synthesis/design.h"
#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

void BM_UdpEncodeValidateDecodeSensor(benchmark::State& state) {
  uint8_t buf[udp::kMaxDatagramBytes];
  udp::Sensor s;
  s.frame.force_n = 1.5;
  udp::PacketCounters c;
  const udp::Authenticator auth(std::vector<uint8_t>(32, 0x5a));
  const udp::SessionNonce session{1, 2};
  uint64_t seq = 0;
  for (auto _ : state) {
    const size_t n = udp::EncodeSensor(auth, session, ++seq, s, buf);  // CRC + HMAC-SHA256
    udp::Header h;
    udp::ValidateDatagram(auth, buf, n, &h, &c);
    udp::DecodeSensor(buf, &s);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_UdpEncodeValidateDecodeSensor);

void BM_LogRingPush(benchmark::State& state) {
  SpscRing<LogRecord> ring(1024);
  LogRecord r, out;
  for (auto _ : state) {
    ring.TryPush(r);
    ring.TryPop(&out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_LogRingPush);

void BM_SafetyLimit(benchmark::State& state) {
  SafetyOptions o;
  o.expected_config_hash = "h";
  SafetySupervisor s(o);
  std::string e;
  s.Arm("h", &e);
  s.Start(0);
  SensorFrame f;
  double q[2] = {0, 0}, u[2] = {0.1, -0.1};
  DriveCommand out;
  uint64_t k = 0;
  for (auto _ : state) {
    f.sequence = ++k;
    s.CheckSensors(ReadStatus::kNewSample, f, q, 0);
    s.LimitCommand(u, &out, 0);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_SafetyLimit);

using bundle::LawFor;
using bundle::MesoEstimator;
using bundle::SimRigBackend;
using bundle::UieLqgController;
constexpr control::ControllerKind kUie = control::ControllerKind::kUieLqg;

struct Bundle {
  config::ControllerConfig cfg;
  sim::Scenario scenario;
  Bundle() {
    const std::string src = vsds::testing::SourceDir();
    cfg = synthesis::Synthesize(synthesis::LoadDesign(src + "/data/designs/default.json")).config;
    // The hash is computed when the config is serialized (what `vsds run` verifies).
    cfg.content_hash = config::ControllerConfigToJson(cfg)["content_hash"].get<std::string>();
    scenario = sim::LoadScenario(src + "/data/scenarios/case1.json");
  }
};
Bundle& GetBundle() {
  static Bundle b;
  return b;
}

void BM_ControlStep_UieLqgMeso(benchmark::State& state) {
  Bundle& b = GetBundle();
  MesoEstimator meso(b.cfg.meso, b.cfg.rate_hz);
  UieLqgController c0(b.cfg.dofs.at("plunge"), kUie), c1(b.cfg.dofs.at("pitch"), kUie);
  const VirtualLaw laws[2] = {LawFor(b.cfg.dofs.at("plunge"), b.scenario.plunge),
                              LawFor(b.cfg.dofs.at("pitch"), b.scenario.pitch)};
  SafetyOptions so;
  so.expected_config_hash = "h";
  so.ramp_up_s = 0;
  so.dof[0].force_max = so.dof[1].force_max = 1e9;
  SafetySupervisor safety(so);
  std::string e;
  safety.Arm("h", &e);
  safety.Start(0);
  double q[2] = {0.001, 0.01};
  meso.Reset(q);
  DurationHistogram hist;
  uint64_t k = 0;
  for (auto _ : state) {
    const double t = double(k++) * 1e-4;
    q[0] = 0.01 * std::sin(15.7 * t);  // a 2.5 Hz motion through the encoders
    q[1] = 0.08 * std::sin(15.7 * t + 0.5);
    const int64_t t0 = MonotonicNowNs();
    meso.Step(q);
    double qh[2], qd[2];
    meso.Estimate(qh, qd);
    const double r0 = laws[0].Force(qh[0], qd[0]), r1 = laws[1].Force(qh[1], qd[1]);
    const double u_raw[2] = {c0.Step(r0, 0.9 * r0), c1.Step(r1, 0.9 * r1)};
    DriveCommand u;
    safety.LimitCommand(u_raw, &u, t);
    hist.Add(double(MonotonicNowNs() - t0));
    benchmark::DoNotOptimize(u);
  }
  state.counters["p50_ns"] = hist.Percentile(0.5);
  state.counters["p99_ns"] = hist.Percentile(0.99);
  state.counters["max_ns"] = hist.max_ns();
}
BENCHMARK(BM_ControlStep_UieLqgMeso);

struct SimLoop {
  SimRigBackend rig;
  MesoEstimator meso;
  UieLqgController c0, c1;
  SafetySupervisor safety;
  LoopComponents comp;
  static SafetyOptions Safety(const config::ControllerConfig& c) {
    SafetyOptions so = bundle::SafetyOptionsFor(c);
    so.ramp_up_s = so.ramp_down_s = 0.2;
    return so;
  }
  explicit SimLoop(Bundle& b)
      : rig(sim::DefaultRigParameters(), b.scenario, sim::RigOptions()),
        meso(b.cfg.meso, b.cfg.rate_hz),
        c0(b.cfg.dofs.at("plunge"), kUie),
        c1(b.cfg.dofs.at("pitch"), kUie),
        safety(Safety(b.cfg)) {
    comp.rig = &rig;
    comp.estimator = &meso;
    comp.controllers[0] = &c0;
    comp.controllers[1] = &c1;
    comp.laws[0] = LawFor(b.cfg.dofs.at("plunge"), b.scenario.plunge);
    comp.laws[1] = LawFor(b.cfg.dofs.at("pitch"), b.scenario.pitch);
    comp.safety = &safety;
  }
};

void BM_LoopPeriod_Sim(benchmark::State& state) {
  Bundle& b = GetBundle();
  SimLoop s(b);
  LogWriter log;
  log.Open(vsds::testing::MakeTempDir("bench_loop") + "/run.csv", {});
  s.comp.log = &log;
  LoopOptions lo;
  lo.rate_hz = b.cfg.rate_hz;
  lo.duration_s = 3600;
  RuntimeLoop loop(lo, s.comp);
  std::string e;
  if (!loop.Prepare(b.cfg.content_hash, &e)) state.SkipWithError(e.c_str());
  for (auto _ : state) loop.Step(0);
  state.counters["control_p99_ns"] = loop.result().timing.control_ns.Percentile(0.99);
  state.counters["period_p99_ns"] = loop.result().timing.step_ns.Percentile(0.99);
  log.Close({});
}
BENCHMARK(BM_LoopPeriod_Sim);

void BM_Realtime30s(benchmark::State& state) {
  Bundle& b = GetBundle();
  for (auto _ : state) {
    SimLoop s(b);
    LogWriter log;
    log.Open(vsds::testing::MakeTempDir("bench_rt") + "/run.csv", {});
    s.comp.log = &log;
    LoopOptions lo;
    lo.rate_hz = b.cfg.rate_hz;
    lo.duration_s = 30;
    lo.realtime = true;
    s.safety = SafetySupervisor([&] {
      SafetyOptions so = SimLoop::Safety(b.cfg);
      so.overrun_consecutive_max = so.overrun_total_max = 1 << 30;  // measure, do not stop
      return so;
    }());
    const LoopResult r = RunLoop(lo, s.comp, b.cfg.content_hash);
    const LogWriterSummary ls = log.Close({});
    const TimingStats& t = r.timing;
    state.counters["periods"] = double(t.periods);
    state.counters["overruns"] = double(t.overruns);
    state.counters["longest_overrun_run"] = double(t.longest_overrun_run);
    state.counters["worst_overrun_us"] = t.worst_overrun_ns * 1e-3;
    state.counters["missed_periods"] = double(t.missed_periods);
    state.counters["step_p50_us"] = t.step_ns.Percentile(0.5) * 1e-3;
    state.counters["step_p99_us"] = t.step_ns.Percentile(0.99) * 1e-3;
    state.counters["step_max_us"] = t.step_ns.max_ns() * 1e-3;
    state.counters["wake_p50_us"] = t.wake_latency_ns.Percentile(0.5) * 1e-3;
    state.counters["wake_p99_us"] = t.wake_latency_ns.Percentile(0.99) * 1e-3;
    state.counters["wake_max_us"] = t.wake_latency_ns.max_ns() * 1e-3;
    state.counters["log_dropped"] = double(ls.records_dropped);
    state.counters["fifo"] = r.realtime_setup.fifo_scheduling ? 1 : 0;
    state.counters["mlocked"] = r.realtime_setup.memory_locked ? 1 : 0;
  }
}
BENCHMARK(BM_Realtime30s)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
}  // namespace vsds::runtime

BENCHMARK_MAIN();
