// Benchmarks of the shared plumbing: ZOH discretization and model JSON round trip.
#include <benchmark/benchmark.h>

#include "common/linear_systems.h"
#include "common/state_space.h"
#include "common/state_space_json.h"

namespace {

void BM_DiscretizeZoh(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) - 2.0 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 1);
  for (auto _ : state) benchmark::DoNotOptimize(vsds::DiscretizeZoh(A, B, 1e-4));
}
BENCHMARK(BM_DiscretizeZoh)->Arg(2)->Arg(4)->Arg(16);

void BM_ModelJsonRoundTrip(benchmark::State& state) {
  vsds::StateSpaceModel m;
  m.A = Eigen::MatrixXd::Random(4, 4);
  m.B = Eigen::MatrixXd::Random(4, 1);
  m.C = Eigen::MatrixXd::Random(1, 4);
  m.D = Eigen::MatrixXd::Zero(1, 1);
  for (auto _ : state) {
    const std::string text = vsds::ModelToJson(m).dump();
    benchmark::DoNotOptimize(vsds::ModelFromJson(vsds::JsonReader(vsds::Json::parse(text), "b")));
  }
}
BENCHMARK(BM_ModelJsonRoundTrip);

}  // namespace

BENCHMARK_MAIN();
