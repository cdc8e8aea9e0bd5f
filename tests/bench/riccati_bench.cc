// Benchmarks of the riccati stage: CARE/DARE solve time by size on CAREX 3.2 / DAREX 4.1 and
// random problems, with and without the checks, and the (2n+m) extended pencil.
// Run: build/bench/riccati_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>

#include "riccati/riccati.h"

namespace {

using Eigen::MatrixXd;
using vsds::riccati::RiccatiProblem;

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

// The peer comparison's timing problems (tests/bench/peers/riccati_examples.py): CAREX 3.2
// (circulant A, B = Q = R = I) and DAREX 4.1 (shift A, B = e_n, Q = I, R = 1) at size n.
RiccatiProblem Carex32(int n) {
  RiccatiProblem p;
  p.A = -2.0 * MatrixXd::Identity(n, n);
  for (int i = 0; i < n; ++i) {
    p.A(i, (i + 1) % n) += 1.0;
    p.A((i + 1) % n, i) += 1.0;
  }
  p.B = MatrixXd::Identity(n, n);
  p.Q = MatrixXd::Identity(n, n);
  p.R = MatrixXd::Identity(n, n);
  return p;
}

RiccatiProblem Darex41(int n) {
  RiccatiProblem p;
  p.A = MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) p.A(i, i + 1) = 1.0;
  p.B = MatrixXd::Zero(n, 1);
  p.B(n - 1, 0) = 1.0;
  p.Q = MatrixXd::Identity(n, n);
  p.R = MatrixXd::Identity(1, 1);
  return p;
}

// Runs the solver and reports the per-phase means (RiccatiSummary's timers) as counters, so the
// table in src/synthesis/README.md shows where the time goes.
void RunRiccati(benchmark::State& state, const RiccatiProblem& p, bool discrete,
                const vsds::riccati::RiccatiOptions& o = {}) {
  double checks = 0, qz = 0, newton = 0, cond = 0;
  for (auto _ : state) {
    const auto s = discrete ? vsds::riccati::SolveDare(p, o) : vsds::riccati::SolveCare(p, o);
    benchmark::DoNotOptimize(s.X.data());
    checks += s.time_checks_s;
    qz += s.time_qz_s;
    newton += s.time_newton_s;
    cond += s.time_condition_s;
  }
  const double k =
      1e3 / static_cast<double>(std::max<benchmark::IterationCount>(1, state.iterations()));
  state.counters["checks_ms"] = checks * k;
  state.counters["qz_ms"] = qz * k;
  state.counters["newton_ms"] = newton * k;
  state.counters["cond_ms"] = cond * k;
}

void BM_CareCarex32(benchmark::State& state) {
  RunRiccati(state, Carex32(static_cast<int>(state.range(0))), false);
}
BENCHMARK(BM_CareCarex32)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_DareDarex41(benchmark::State& state) {
  RunRiccati(state, Darex41(static_cast<int>(state.range(0))), true);
}
BENCHMARK(BM_DareDarex41)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_Care(benchmark::State& state) {
  RunRiccati(state, Random(static_cast<int>(state.range(0)), false), false);
}
BENCHMARK(BM_Care)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_Dare(benchmark::State& state) {
  RunRiccati(state, Random(static_cast<int>(state.range(0)), true), true);
}
BENCHMARK(BM_Dare)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

// The same with the optional parts off: no PBH pre-checks, no condition estimate (ordered Schur /
// QZ + Newton only), the lower bound of what the solver costs.
void BM_CareBare(benchmark::State& state) {
  vsds::riccati::RiccatiOptions o;
  o.check_pbh = false;
  o.estimate_condition = false;
  RunRiccati(state, Random(static_cast<int>(state.range(0)), false), false, o);
}
BENCHMARK(BM_CareBare)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

void BM_DareBare(benchmark::State& state) {
  vsds::riccati::RiccatiOptions o;
  o.check_pbh = false;
  o.estimate_condition = false;
  RunRiccati(state, Random(static_cast<int>(state.range(0)), true), true, o);
}
BENCHMARK(BM_DareBare)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

// The (2n + m) extended pencil forced (what every B-form problem used before): QZ of the
// compressed pencil instead of the Hamiltonian's ordered real Schur form.
void BM_CareExtendedPencil(benchmark::State& state) {
  vsds::riccati::RiccatiOptions o;
  o.force_extended_pencil = true;
  RunRiccati(state, Carex32(static_cast<int>(state.range(0))), false, o);
}
BENCHMARK(BM_CareExtendedPencil)->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
