// Benchmarks of the synthesis stage: per-DOF UIE-LQG synthesis (continuous + DARE design +
// sampled-data check + loop analysis) and the real-time DofController::Step. The Riccati solves
// are riccati_bench's. Run: build/bench/synthesis_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include "control/dof_controller.h"
#include "synthesis/design.h"
#include "synthesis/uie_lqg.h"
#include "testing/test_paths.h"

namespace {

const vsds::synthesis::Design& DefaultDesign() {
  static const vsds::synthesis::Design d =
      vsds::synthesis::LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  return d;
}

// Per DOF: 0 = pitch, 1 = plunge (sorted keys of the default design).
void BM_SynthesizeDof(benchmark::State& state) {
  const vsds::synthesis::DesignDof& dd =
      DefaultDesign().dofs.at(static_cast<size_t>(state.range(0)));
  vsds::synthesis::SynthesisOptions o;
  o.rate_hz = DefaultDesign().rate_hz;
  state.SetLabel(dd.name);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        vsds::synthesis::SynthesizeDof(dd.name, dd.model, dd.weights, o).spectral_radius);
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
