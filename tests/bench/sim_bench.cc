// Simulated-rig and analysis benchmarks. The headline number is sim_s_per_s of the full rig at
// 10 kHz (goal >= 200): simulated seconds per second in lock-step, one Step per loop period, with
// all noise sources, friction and the nonlinear airfoil active. The plain registration divides by
// CPU time (what the code costs); the /real_time one by wall time (what a loaded machine gives).
#include <benchmark/benchmark.h>

#include <cmath>

#include "analysis/flutter.h"
#include "sim/chirp.h"
#include "sim/rig.h"
#include "testing/test_paths.h"

namespace {

vsds::sim::Scenario Case(int n) {
  return vsds::sim::LoadScenario(vsds::testing::SourceDir() + "/data/scenarios/case" +
                                 std::to_string(n) + ".json");
}

void BM_SimulatedRigStep(benchmark::State& state) {
  vsds::sim::RigOptions o;
  o.rate_hz = 10000;
  o.restrained = state.range(0) != 0;
  vsds::sim::SimulatedRig rig(vsds::sim::DefaultRigParameters(), Case(1), o);
  // A crude force loop keeps the drives and the airfoil moving like a VSDS test would.
  double u_h = 0.0, u_a = 0.0;
  for (auto _ : state) {
    rig.Step(u_h, u_a);
    const vsds::SensorFrame& m = rig.measurement();
    const double h = m.encoder_counts[0] * rig.plunge_m_per_count();
    const double a = m.encoder_counts[1] * rig.pitch_rad_per_count();
    u_h = 0.05 * (50.0 * h - m.force_n) + 0.2 * std::sin(1e-3 * m.sequence);
    u_a = 0.5 * (0.3 * a - m.torque_nm);
    benchmark::DoNotOptimize(u_h);
    benchmark::DoNotOptimize(u_a);
  }
  state.counters["sim_s_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) / o.rate_hz, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulatedRigStep)->Arg(0)->Arg(1)->ArgName("restrained");
BENCHMARK(BM_SimulatedRigStep)->Arg(0)->ArgName("restrained")->UseRealTime();

void BM_IdealSprings60s(benchmark::State& state) {
  const vsds::sim::Scenario s = Case(1);
  for (auto _ : state) {
    const vsds::sim::Trajectory tr = vsds::sim::SimulateIdealSprings(s, 60.0, 1000.0);
    benchmark::DoNotOptimize(tr.h.back());
  }
}
BENCHMARK(BM_IdealSprings60s)->Unit(benchmark::kMillisecond);

void BM_FlutterBoundary(benchmark::State& state) {
  const vsds::sim::Scenario s = Case(2);
  for (auto _ : state) {
    const vsds::analysis::FlutterResult r =
        vsds::analysis::FindFlutterBoundary(s, vsds::analysis::FlutterOptions{});
    benchmark::DoNotOptimize(r.flutter_speed_mps);
  }
}
BENCHMARK(BM_FlutterBoundary)->Unit(benchmark::kMillisecond);

void BM_Chirp20s(benchmark::State& state) {
  const vsds::sim::RigParameters rig = vsds::sim::DefaultRigParameters();
  for (auto _ : state) {
    vsds::sim::ChirpSummary summary;
    const vsds::sim::ChirpLog log = vsds::sim::RunChirp(rig, vsds::sim::ChirpOptions{}, &summary);
    benchmark::DoNotOptimize(log.y.back());
  }
}
BENCHMARK(BM_Chirp20s)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
