// Benchmarks of the synthesis stage: CARE/DARE solve time by size, per-DOF UIE-LQG synthesis
// (continuous + DARE design + sampled-data check + loop analysis), and the real-time
// DofController::Step. Run: build/bench/synthesis_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <random>

#include "control/dof_controller.h"
#include "synthesis/design.h"
#include "synthesis/riccati.h"
#include "synthesis/uie_lqg.h"
#include "testing/test_paths.h"

namespace {

using Eigen::MatrixXd;
using vsds::synthesis::RiccatiProblem;

RiccatiProblem Random(int n, bool discrete) {
  std::mt19937 rng(static_cast<unsigned>(n));
  std::normal_distribution<double> g(0.0, 1.0);
  const int m = std::max(1, n / 4);
  RiccatiProblem p;
  p.A = MatrixXd::NullaryExpr(n, n, [&] { return g(rng); });
  if (discrete) p.A *= 1.1 / std::sqrt(static_cast<double>(n));
  p.B = MatrixXd::NullaryExpr(n, m, [&] { return g(rng); });
  p.Q = MatrixXd::Identity(n, n);
  p.R = MatrixXd::Identity(m, m);
  return p;
}

void BM_Care(benchmark::State& state) {
  const RiccatiProblem p = Random(static_cast<int>(state.range(0)), false);
  for (auto _ : state) benchmark::DoNotOptimize(vsds::synthesis::SolveCare(p).X.data());
}
BENCHMARK(BM_Care)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);

// The same without the O(n⁴) PBH pre-checks (ordered QZ + Newton + condition estimate only).
void BM_CareNoPbh(benchmark::State& state) {
  const RiccatiProblem p = Random(static_cast<int>(state.range(0)), false);
  vsds::synthesis::RiccatiOptions o;
  o.check_pbh = false;
  for (auto _ : state) benchmark::DoNotOptimize(vsds::synthesis::SolveCare(p, o).X.data());
}
BENCHMARK(BM_CareNoPbh)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_DareNoPbh(benchmark::State& state) {
  const RiccatiProblem p = Random(static_cast<int>(state.range(0)), true);
  vsds::synthesis::RiccatiOptions o;
  o.check_pbh = false;
  for (auto _ : state) benchmark::DoNotOptimize(vsds::synthesis::SolveDare(p, o).X.data());
}
BENCHMARK(BM_DareNoPbh)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_Dare(benchmark::State& state) {
  const RiccatiProblem p = Random(static_cast<int>(state.range(0)), true);
  for (auto _ : state) benchmark::DoNotOptimize(vsds::synthesis::SolveDare(p).X.data());
}
BENCHMARK(BM_Dare)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);

const vsds::synthesis::Design& DefaultDesign() {
  static const vsds::synthesis::Design d =
      vsds::synthesis::LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  return d;
}

// Per DOF: 0 = pitch, 1 = plunge (sorted keys of the default design).
void BM_SynthesizeDof(benchmark::State& state) {
  const vsds::synthesis::DesignDof& dd = DefaultDesign().dofs.at(static_cast<size_t>(state.range(0)));
  vsds::synthesis::SynthesisOptions o;
  o.rate_hz = DefaultDesign().rate_hz;
  state.SetLabel(dd.name);
  for (auto _ : state) {
    benchmark::DoNotOptimize(vsds::synthesis::SynthesizeDof(dd.name, dd.model, dd.weights, o).spectral_radius);
  }
}
BENCHMARK(BM_SynthesizeDof)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_DofControllerStep(benchmark::State& state) {
  const vsds::synthesis::DesignDof& dd = DefaultDesign().dofs.at(1);
  vsds::synthesis::SynthesisOptions o;
  o.points_per_decade = 20;
  const auto s = vsds::synthesis::SynthesizeDof(dd.name, dd.model, dd.weights, o);
  vsds::config::DofConfig dof;
  dof.name = dd.name;
  dof.continuous = s.continuous;
  dof.discrete = s.discrete;
  vsds::control::DofController c(dof, true);
  double y = 0.0;
  for (auto _ : state) {
    y = 0.999 * y + 1e-3 * c.Step(1.0, y);
    benchmark::DoNotOptimize(y);
  }
}
BENCHMARK(BM_DofControllerStep)->Unit(benchmark::kNanosecond);

}  // namespace

BENCHMARK_MAIN();
