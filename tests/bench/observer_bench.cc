// Benchmarks of the observer stage: the real-time step of each observer (target: MESO < 100 ns)
// and a full tuning run with the default budget (target: < 30 s).
//   build/bench/observer_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cmath>

#include "observer/filtered_derivative.h"
#include "observer/meso.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/tuner.h"

namespace {

using namespace vsds::observer;         // NOLINT
using namespace vsds::observer_tuning;  // NOLINT

// Quantized sine at 10 kHz, precomputed so the loop measures the step only.
std::vector<Eigen::Vector2d> Measurements() {
  std::vector<Eigen::Vector2d> y(4096);
  const double res[2] = {4.149e-5, 6.283e-4};
  for (size_t k = 0; k < y.size(); ++k) {
    const double t = k / 1e4;
    y[k] = Eigen::Vector2d(std::round(0.01 * std::sin(2 * M_PI * 2.5 * t) / res[0]) * res[0],
                           std::round(0.1 * std::sin(2 * M_PI * 2.5 * t + 0.8) / res[1]) * res[1]);
  }
  return y;
}

template <typename Observer>
void RunSteps(benchmark::State& state, Observer& obs) {
  const std::vector<Eigen::Vector2d> y = Measurements();
  obs.Reset(y[0]);
  size_t k = 0;
  for (auto _ : state) {
    obs.Step(y[k]);
    benchmark::DoNotOptimize(obs.velocity());
    k = (k + 1) & 4095;
  }
}

void BM_DiscreteMesoStep(benchmark::State& state) {
  DiscreteMeso meso(MesoParams{1e4, 4.3e5, 1.2e8}, 1e4);
  RunSteps(state, meso);
}
BENCHMARK(BM_DiscreteMesoStep);

void BM_DiscreteMesoStepViaInterface(benchmark::State& state) {
  DiscreteMeso meso(MesoParams{}, 1e4);
  VelocityObserver& obs = meso;
  RunSteps(state, obs);
}
BENCHMARK(BM_DiscreteMesoStepViaInterface);

// Worst-case path: errors of O(1) m/rad keep n < 1, so every step interpolates the table twice.
void BM_DiscreteMesoStepNonlinearRegion(benchmark::State& state) {
  DiscreteMeso meso(MesoParams{20, 150, 300}, 1e4);
  std::vector<Eigen::Vector2d> y(4096);
  for (size_t k = 0; k < y.size(); ++k) {
    y[k] = Eigen::Vector2d(3.0 * std::sin(2 * M_PI * 2.44 * k / 1e4),
                           2.0 * std::cos(2 * M_PI * 3.66 * k / 1e4));
  }
  meso.Reset(y[0]);
  size_t k = 0;
  for (auto _ : state) {
    meso.Step(y[k]);
    benchmark::DoNotOptimize(meso.velocity());
    k = (k + 1) & 4095;
  }
}
BENCHMARK(BM_DiscreteMesoStepNonlinearRegion);

void BM_LinearEsoStep(benchmark::State& state) {
  LinearEso eso(200.0, 1e4);
  RunSteps(state, eso);
}
BENCHMARK(BM_LinearEsoStep);

void BM_FilteredDerivativeStep(benchmark::State& state) {
  FilteredDerivative fd(0.004, 1e4);
  RunSteps(state, fd);
}
BENCHMARK(BM_FilteredDerivativeStep);

void BM_DiscreteMesoConstruction(benchmark::State& state) {
  for (auto _ : state) {
    DiscreteMeso meso(MesoParams{}, 1e4);
    benchmark::DoNotOptimize(meso.velocity());
  }
}
BENCHMARK(BM_DiscreteMesoConstruction)->Unit(benchmark::kMicrosecond);

void BM_TuningObjectiveEvaluation(benchmark::State& state) {
  const EvaluationSet set{EvaluationOptions{}};
  MesoTuneOptions options;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ScoreMesoCandidate(MesoParams{}, options, set));
  }
}
BENCHMARK(BM_TuningObjectiveEvaluation)->Unit(benchmark::kMillisecond);

// The full `vsds meso tune` computation with the default budget (set-up of the motions included).
void BM_TuningRunDefaultBudget(benchmark::State& state) {
  for (auto _ : state) {
    const EvaluationSet set{EvaluationOptions{}};
    const MesoTuneSummary s = TuneMeso(MesoTuneOptions{}, set);
    benchmark::DoNotOptimize(s.params.p1);
  }
}
BENCHMARK(BM_TuningRunDefaultBudget)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
