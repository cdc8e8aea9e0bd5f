#include "riccati/riccati.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "common/error.h"
#include "common/json_io.h"
#include "riccati/riccati_io.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::riccati {
namespace {

using Eigen::MatrixXd;

// The benchmark problems used here have closed-form solutions and are well enough conditioned
// (or, for CAREX 2.3 / DAREX 2.1, structured so that the scaled Schur solution is exact) that
// the issue's target of 1e-12 relative error in X is reachable in double precision.
constexpr double kBenchmarkRelErr = 1e-12;
// Random problems: relative residual (residual over the sum of the terms' norms) is backward-
// error-like; a backward stable method with refinement reaches a few ulps. 1e-12 leaves room
// for the condition of the random Schur bases.
constexpr double kRandomRelResidual = 1e-12;
// X must be symmetric to rounding (we symmetrize, so exactly) and ⪰ 0 up to rounding of ‖X‖.
constexpr double kPsdSlack = 1e-10;

RiccatiProblem LoadProblem(const std::string& name, bool* discrete, MatrixXd* exact) {
  const std::string path = vsds::testing::SourceDir() + "/data/riccati/" + name + ".json";
  static Json storage;
  storage = Json();
  const JsonReader r = JsonReader::FromFile(path, &storage);
  *discrete = storage.at("discrete").get<bool>();
  *exact = r.GetMatrix("X_exact");
  return RiccatiProblemFromJson(r);
}

class Benchmark : public ::testing::TestWithParam<const char*> {};

TEST_P(Benchmark, MatchesClosedFormSolution) {
  bool discrete = false;
  MatrixXd exact;
  const RiccatiProblem p = LoadProblem(GetParam(), &discrete, &exact);
  const RiccatiSummary s = discrete ? SolveDare(p) : SolveCare(p);
  ASSERT_TRUE(s.solved);
  const double rel = (s.X - exact).norm() / exact.norm();
  EXPECT_LE(rel, kBenchmarkRelErr) << GetParam() << "\n" << s.FullReport();
  EXPECT_GT(s.stability_margin, 0.0);
  EXPECT_TRUE(std::isfinite(s.condition_estimate));
  EXPECT_LE(s.relative_residual, kRandomRelResidual);
}

INSTANTIATE_TEST_SUITE_P(CarexDarex, Benchmark,
                         ::testing::Values("carex_1_1", "carex_1_2", "carex_2_3", "carex_3_2",
                                           "darex_1_1", "darex_1_3", "darex_2_1"));

// CAREX 2.4 / 2.5 / 2.6 (tests/riccati/reference/make_carex_boundary_cases.py): the examples a
// wrong existence test refuses (2.4: Q = 1e-12·I; 2.5: indefinite Q; 2.6: Q eigenvalues spanning
// 1e-14). Each tolerance is the larger of two named bounds: the first-order error that rounding
// the data to double can cause, κ·u with κ the exact Byers condition number stored in the file
// (any backward-stable solver is entitled to it), and issue 9's target, SLICOT's error on the same
// file (reports/benchmarks.md, Octave care), floored at u as the report does. The test asserts
// the tighter of them where vsds can meet it, see kBoundaryCases.
constexpr double kUnitRoundoff = 1.1102230246251565e-16;

struct BoundaryCase {
  const char* file;
  // SLICOT's (Octave care) relative error on this problem, reports/benchmarks.md.
  double slicot_rel_err;
  // Required relative error in X.
  double tolerance;
};

// CAREX 2.4: κ = 3.4e6, but the rounding of the data (A = [[1+ε, 1], [1, 1+ε]], Q = ε²I) does not
// excite the ill-conditioned direction and SLICOT reaches 7.9e-17: require ≤ max(SLICOT, u).
// CAREX 2.6: κ = 10 (well conditioned once scaled): ≤ max(SLICOT 2.7e-15, κ·u) = 2.7e-15.
// CAREX 2.5: at ε = 0 the closed loop of X_exact is exactly ±i (κ = ∞): the computed pencil
// eigenvalues split by O(√u) and every solver's error is O(√u)·‖X‖ ≈ 1e-8; SLICOT 3.1e-8. We
// require ≤ SLICOT's; Newton refinement (linear, rate ½, towards the boundary) does better.
const BoundaryCase kBoundaryCases[] = {
    {"carex_2_4", 7.9e-17, std::max(7.9e-17, kUnitRoundoff)},
    {"carex_2_5", 3.1e-8, 3.1e-8},
    {"carex_2_6", 2.7e-15, 2.7e-15},
};

class CarexBoundary : public ::testing::TestWithParam<BoundaryCase> {};

TEST_P(CarexBoundary, SolvedToSlicotAccuracyOrBetter) {
  const BoundaryCase& c = GetParam();
  const std::string path =
      vsds::testing::SourceDir() + "/tests/riccati/reference/" + c.file + ".json";
  Json storage;
  const JsonReader r = JsonReader::FromFile(path, &storage);
  const MatrixXd exact = r.GetMatrix("X_exact");
  const RiccatiProblem p = RiccatiProblemFromJson(r);
  const RiccatiSummary s = SolveCare(p);
  ASSERT_TRUE(s.solved);
  const double rel = (s.X - exact).norm() / exact.norm();
  EXPECT_LE(rel, c.tolerance) << c.file << " (SLICOT " << c.slicot_rel_err << ")\n"
                              << s.FullReport();
  EXPECT_GT(s.stability_margin, 0.0);
  EXPECT_LE(s.relative_residual, kRandomRelResidual) << s.FullReport();
  // The CLI solves the same file (exit 0), no precondition refuses it.
  const auto cli = vsds::testing::RunVsds({"riccati", "--problem", path});
  EXPECT_EQ(cli.exit_status, 0) << cli.err;
}

INSTANTIATE_TEST_SUITE_P(Carex, CarexBoundary, ::testing::ValuesIn(kBoundaryCases),
                         [](const ::testing::TestParamInfo<BoundaryCase>& i) {
                           return std::string(i.param.file);
                         });

// Random stabilizable, detectable problems with a cross term: W = [Q S; Sᵀ R] = MᵀM + εI ⪰ 0.
RiccatiProblem RandomProblem(int n, int m, std::mt19937* rng, bool discrete) {
  std::normal_distribution<double> g(0.0, 1.0);
  auto rnd = [&](int r, int c) {
    MatrixXd x(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) x(i, j) = g(*rng);
    return x;
  };
  RiccatiProblem p;
  p.A = rnd(n, n);
  if (discrete) p.A *= 1.2 / std::sqrt(static_cast<double>(n));  // some modes outside the circle
  p.B = rnd(n, m);
  const MatrixXd M = rnd(n + m, n + m);
  const MatrixXd W = M.transpose() * M + 0.1 * MatrixXd::Identity(n + m, n + m);
  p.Q = W.topLeftCorner(n, n);
  p.S = W.topRightCorner(n, m);
  p.R = W.bottomRightCorner(m, m);
  return p;
}

void ExpectGoodSolution(const RiccatiProblem& p, const RiccatiSummary& s, bool discrete) {
  ASSERT_TRUE(s.solved);
  EXPECT_LE(s.relative_residual, kRandomRelResidual) << s.FullReport();
  const MatrixXd res = discrete ? DareResidual(p, s.X) : CareResidual(p, s.X);
  EXPECT_NEAR(res.norm(), s.residual_norm, 1e-9 * (1.0 + s.residual_norm));
  EXPECT_EQ((s.X - s.X.transpose()).norm(), 0.0);
  const double emin = Eigen::SelfAdjointEigenSolver<MatrixXd>(s.X).eigenvalues().minCoeff();
  EXPECT_GE(emin, -kPsdSlack * s.X.norm());
  // Closed loop from the gain recomputed here, independently of the reported poles.
  const MatrixXd F = p.A - p.B * s.K;
  const Eigen::VectorXcd ev = Eigen::EigenSolver<MatrixXd>(F, false).eigenvalues();
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    if (discrete) {
      EXPECT_LT(std::abs(ev(i)), 1.0);
    } else {
      EXPECT_LT(ev(i).real(), 0.0);
    }
  }
}

TEST(RandomProblems, CareResidualSmallForSizes1To20) {
  std::mt19937 rng(12345);
  for (int n = 1; n <= 20; ++n) {
    const int m = 1 + n % 3;
    const RiccatiProblem p = RandomProblem(n, m, &rng, false);
    SCOPED_TRACE("n=" + std::to_string(n));
    ExpectGoodSolution(p, SolveCare(p), false);
  }
}

TEST(RandomProblems, DareResidualSmallForSizes1To20) {
  std::mt19937 rng(54321);
  for (int n = 1; n <= 20; ++n) {
    const int m = 1 + n % 3;
    const RiccatiProblem p = RandomProblem(n, m, &rng, true);
    SCOPED_TRACE("n=" + std::to_string(n));
    ExpectGoodSolution(p, SolveDare(p), true);
  }
}

TEST(RandomProblems, GFormAgreesWithBForm) {
  std::mt19937 rng(7);
  for (bool discrete : {false, true}) {
    RiccatiProblem p = RandomProblem(6, 2, &rng, discrete);
    p.S.resize(0, 0);
    RiccatiProblem g;
    g.A = p.A;
    g.Q = p.Q;
    g.G = p.B * p.R.ldlt().solve(p.B.transpose());
    const RiccatiSummary sb = discrete ? SolveDare(p) : SolveCare(p);
    const RiccatiSummary sg = discrete ? SolveDare(g) : SolveCare(g);
    EXPECT_LE((sb.X - sg.X).norm() / sb.X.norm(), 1e-11);
    EXPECT_EQ(sg.K.size(), 0);
  }
}

// The two subspace paths (2n Hamiltonian / symplectic form with G = B R⁻¹ Bᵀ, and the (2n + m)
// extended pencil) are independent computations of the same X.
TEST(RandomProblems, ReducedFormAgreesWithExtendedPencil) {
  std::mt19937 rng(2024);
  RiccatiOptions extended;
  extended.force_extended_pencil = true;
  for (bool discrete : {false, true}) {
    for (int n : {1, 3, 7, 12}) {
      const RiccatiProblem p = RandomProblem(n, 2, &rng, discrete);
      const RiccatiSummary a = discrete ? SolveDare(p) : SolveCare(p);
      const RiccatiSummary b = discrete ? SolveDare(p, extended) : SolveCare(p, extended);
      // Both end at a relative residual ≤ 1e-12 (above); with X's condition on these random
      // problems (≤ ~1e3) that leaves agreement to ~1e-10.
      EXPECT_LE((a.X - b.X).norm() / a.X.norm(), 1e-10) << "n=" << n << " discrete=" << discrete;
    }
  }
}

TEST(RandomProblems, NewtonRefinementNeverIncreasesTheResidual) {
  std::mt19937 rng(99);
  for (int n : {3, 8, 15}) {
    const RiccatiProblem p = RandomProblem(n, 2, &rng, false);
    const RiccatiSummary s = SolveCare(p);
    EXPECT_LE(s.residual_norm, s.schur_residual_norm);
  }
}

TEST(LinearMatrixEquations, LyapunovAndSteinResiduals) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 7;
  MatrixXd F(n, n), M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      F(i, j) = g(rng) * 0.3;
      M(i, j) = g(rng);
    }
  F -= 2.0 * MatrixXd::Identity(n, n);  // stable, |λ| may exceed 1: Stein still regular
  const MatrixXd N = SolveLyapunov(F, M);
  EXPECT_LE((F.transpose() * N + N * F - M).norm(), 1e-12 * M.norm() * 10);
  const MatrixXd Ns = SolveStein(F, M);
  EXPECT_LE((F.transpose() * Ns * F - Ns - M).norm(), 1e-11 * M.norm() * 10);
  MatrixXd Z = MatrixXd::Zero(2, 2);  // λ = 0 twice: λi + λj = 0, singular Lyapunov operator
  EXPECT_THROW(SolveLyapunov(Z, MatrixXd::Identity(2, 2)), ComputationError);
}

// ---- every failing condition names itself ----

RiccatiProblem Simple() {
  RiccatiProblem p;
  p.A = (MatrixXd(2, 2) << 0, 1, 0, 0).finished();
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  p.Q = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  return p;
}

template <typename E, typename F>
void ExpectMessage(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one containing: " << needle;
  } catch (const E& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Preconditions, ShapesNamed) {
  RiccatiProblem p = Simple();
  p.A = MatrixXd::Zero(2, 3);
  ExpectMessage<InputError>([&] { SolveCare(p); }, "A must be square");
  p = Simple();
  p.Q = MatrixXd::Identity(3, 3);
  ExpectMessage<InputError>([&] { SolveCare(p); }, "Q must be 2x2");
  p = Simple();
  p.R = MatrixXd::Identity(2, 2);
  ExpectMessage<InputError>([&] { SolveCare(p); }, "R must be 1x1");
  p = Simple();
  p.S = MatrixXd::Zero(1, 1);
  ExpectMessage<InputError>([&] { SolveCare(p); }, "S must be 2x1");
  p = Simple();
  p.B = MatrixXd::Zero(3, 1);
  ExpectMessage<InputError>([&] { SolveDare(p); }, "B must have 2 rows");
}

TEST(Preconditions, SymmetryNamed) {
  RiccatiProblem p = Simple();
  p.Q(0, 1) = 0.5;
  ExpectMessage<InputError>([&] { SolveCare(p); }, "Q is not symmetric");
  RiccatiProblem g;
  g.A = p.A;
  g.Q = MatrixXd::Identity(2, 2);
  g.G = (MatrixXd(2, 2) << 0, 1, 0, 1).finished();
  ExpectMessage<InputError>([&] { SolveCare(g); }, "G is not symmetric");
}

TEST(Preconditions, DefinitenessNamed) {
  RiccatiProblem p = Simple();
  p.R(0, 0) = 0.0;
  ExpectMessage<InputError>([&] { SolveCare(p); }, "R is not positive definite");
  p.R(0, 0) = -1.0;
  ExpectMessage<InputError>([&] { SolveDare(p); }, "R is not positive semidefinite");
  RiccatiProblem g;
  g.A = p.A;
  g.Q = MatrixXd::Identity(2, 2);
  g.G = -MatrixXd::Identity(2, 2);
  ExpectMessage<InputError>([&] { SolveCare(g); }, "G is not positive semidefinite");
}

// The opt-in PSD-weight check (synthesis uses it) keeps the old messages.
TEST(Preconditions, PsdWeightsWhenRequired) {
  RiccatiOptions o;
  o.require_psd_weights = true;
  RiccatiProblem p = Simple();
  p.S = (MatrixXd(2, 1) << 2.0, 0.0).finished();  // Q − S R⁻¹ Sᵀ has −3 at (0, 0)
  ExpectMessage<InputError>([&] { SolveCare(p, o); },
                            "Q - S R^-1 S^T is not positive semidefinite");
  RiccatiProblem g;
  g.A = p.A;
  g.G = MatrixXd::Identity(2, 2);
  g.Q = -MatrixXd::Identity(2, 2);
  ExpectMessage<InputError>([&] { SolveDare(g, o); }, "Q is not positive semidefinite");
}

// Indefinite weights are legitimate (H∞-type and some LQ problems): only the dichotomy matters.
// Double integrator, R = 1, Q = diag(q1, q2), S = 0: X₁₂ = √q1, X₂₂ = √(q2 + 2√q1), X₁₁ =
// X₁₂ X₂₂ (from the three scalar equations). With q2 = −1, q1 = 4: X₂₂ = √3, Q indefinite.
TEST(IndefiniteWeights, CareWithIndefiniteQMatchesClosedForm) {
  RiccatiProblem p = Simple();
  p.Q = (MatrixXd(2, 2) << 4.0, 0.0, 0.0, -1.0).finished();
  const RiccatiSummary s = SolveCare(p);
  const double x12 = 2.0, x22 = std::sqrt(3.0);
  const MatrixXd exact = (MatrixXd(2, 2) << x12 * x22, x12, x12, x22).finished();
  // Closed loop s² + √3 s + 2 (poles (−√3 ± i√5)/2): well conditioned, the benchmark bound holds.
  EXPECT_LE((s.X - exact).norm() / exact.norm(), kBenchmarkRelErr) << s.FullReport();
  EXPECT_GT(s.stability_margin, 0.0);
  // The same cost written with a cross term: [Q S; Sᵀ R] indefinite, Q − S R⁻¹ Sᵀ = diag(4, −1).
  RiccatiProblem c = p;
  c.S = (MatrixXd(2, 1) << 2.0, 0.0).finished();
  c.Q = (MatrixXd(2, 2) << 8.0, 0.0, 0.0, -1.0).finished();
  c.A = p.A + p.B * c.S.transpose();  // A − B R⁻¹ Sᵀ = the original A
  const RiccatiSummary sc = SolveCare(c);
  EXPECT_LE((sc.X - exact).norm() / exact.norm(), kBenchmarkRelErr) << sc.FullReport();
}

TEST(Preconditions, StabilizabilityNamed) {
  RiccatiProblem p = Simple();
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();  // unstable mode 1 not reached by B
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  ExpectMessage<ComputationError>([&] { SolveCare(p); }, "(A, B) is not stabilizable");
  p.A = (MatrixXd(2, 2) << 1.5, 0, 0, 0.2).finished();
  ExpectMessage<ComputationError>([&] { SolveDare(p); }, "(A, B) is not stabilizable");
}

// (Q, A) not detectable but a stabilizing solution exists: mode 1 is unstable and unseen by Q.
// Decoupled scalar CAREs: mode 1: 2x − x² = 0 → x = 2 (stabilizing; x = 0 is not), mode −1:
// −2x − x² + 1 = 0 → x = √2 − 1.
TEST(Existence, UndetectableButSolvableIsSolved) {
  RiccatiProblem p = Simple();
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();
  p.B = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(2, 2);
  p.Q = (MatrixXd(2, 2) << 0, 0, 0, 1).finished();
  const RiccatiSummary s = SolveCare(p);
  const MatrixXd exact = (MatrixXd(2, 2) << 2.0, 0.0, 0.0, std::sqrt(2.0) - 1.0).finished();
  EXPECT_LE((s.X - exact).norm() / exact.norm(), kBenchmarkRelErr) << s.FullReport();
  EXPECT_GT(s.stability_margin, 0.0);
  // The DARE analogue: z = 2 unseen by Q; scalar DARE 4x − x − 4x²/(1 + x) = 0 → x = 3.
  RiccatiProblem d = p;
  d.A = (MatrixXd(2, 2) << 2, 0, 0, 0.5).finished();
  const RiccatiSummary sd = SolveDare(d);
  // Mode 0.5 (seen by Q): its scalar DARE 0.25x − x − 0.25x²/(1 + x) + 1 = 0, checked as is.
  EXPECT_NEAR(sd.X(0, 0), 3.0, 3.0 * kBenchmarkRelErr) << sd.FullReport();
  const double x2 = sd.X(1, 1);
  EXPECT_NEAR(0.25 * x2 - x2 - 0.25 * x2 * x2 / (1.0 + x2) + 1.0, 0.0, 1e-14);
  // Detectability stays available as an opt-in design check.
  RiccatiOptions o;
  o.require_detectable = true;
  ExpectMessage<ComputationError>([&] { SolveCare(p, o); }, "(Q, A) is not detectable");
  ExpectMessage<ComputationError>([&] { SolveDare(d, o); }, "(Q, A) is not detectable");
}

// The PBH tests must not depend on how Q or B is scaled: (Q, A) with Q = 1e-12·I is as
// observable as with Q = I, and (A, 1e-12·B) as stabilizable as (A, B). Scaling Q by c and
// R by c scales X by c exactly (the equation is homogeneous), so X is checked against that.
TEST(Existence, PbhTestsAreScaleInvariant) {
  RiccatiProblem p = Simple();
  p.A = (MatrixXd(2, 2) << 1, 1, 0, 2).finished();  // both modes unstable
  const RiccatiSummary ref = SolveCare(p);
  for (double c : {1e-12, 1e12}) {
    RiccatiProblem q = p;
    q.Q *= c;
    q.R *= c;
    RiccatiOptions o;
    o.require_detectable = true;  // also the opt-in test must see Q = 1e-12·I as full rank
    const RiccatiSummary s = SolveCare(q, o);
    EXPECT_LE((s.X / c - ref.X).norm() / ref.X.norm(), 1e-13) << "c=" << c << "\n"
                                                              << s.FullReport();
    RiccatiProblem b = p;
    b.B *= c;
    b.R *= c * c;  // same G = B R⁻¹ Bᵀ, same X
    const RiccatiSummary sb = SolveDare(b);
    const RiccatiSummary refd = SolveDare(p);
    EXPECT_LE((sb.X - refd.X).norm() / refd.X.norm(), 1e-13) << "c=" << c;
  }
}

TEST(Preconditions, UnobservableModeOnTheBoundaryNamed) {
  RiccatiProblem p;
  p.A = MatrixXd::Zero(1, 1);  // λ = 0 on the imaginary axis, Q = 0 cannot see it
  p.B = MatrixXd::Identity(1, 1);
  p.R = MatrixXd::Identity(1, 1);
  p.Q = MatrixXd::Zero(1, 1);
  ExpectMessage<ComputationError>([&] { SolveCare(p); }, "unobservable mode on the imaginary axis");
  p.A = MatrixXd::Identity(1, 1);  // z = 1 on the unit circle
  ExpectMessage<ComputationError>([&] { SolveDare(p); }, "unobservable mode on the unit circle");
}

// With indefinite Q the pencil can reach the axis without any unobservable mode: A = 0, B = R = 1,
// Q = −1 gives the Hamiltonian [[0, −1], [1, 0]] with eigenvalues ±i (the CARE −X² − 1 = 0 has no
// real solution). Only the pencil test can see it.
TEST(Preconditions, PencilEigenvaluesOnTheAxisNamed) {
  RiccatiProblem p;
  p.A = MatrixXd::Zero(1, 1);
  p.B = MatrixXd::Identity(1, 1);
  p.R = MatrixXd::Identity(1, 1);
  p.Q = -MatrixXd::Identity(1, 1);
  ExpectMessage<ComputationError>([&] { SolveCare(p); }, "eigenvalue on the imaginary axis");
  // Discrete analogue: A = B = R = 1, Q = −1: the DARE x − x − x²/(1 + x) − 1 = 0 ⇔ x² + x + 1 = 0
  // has no real root; the symplectic pencil's det is z² − z + 1, roots (1 ± i√3)/2 on the circle.
  p.A = MatrixXd::Identity(1, 1);
  ExpectMessage<ComputationError>([&] { SolveDare(p); }, "eigenvalue on the unit circle");
}

TEST(Preconditions, InvalidOptionsNamed) {
  RiccatiOptions o;
  o.max_newton_steps = -1;
  std::string e;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("max_newton_steps"), std::string::npos);
  ExpectMessage<InputError>([&] { SolveCare(Simple(), o); }, "max_newton_steps");
}

TEST(ProblemJson, RejectsAmbiguousAndMissingKeys) {
  Json j = Json::parse(R"({"A": [[0]], "Q": [[1]], "B": [[1]], "R": [[1]], "G": [[1]]})");
  ExpectMessage<InputError>([&] { RiccatiProblemFromJson(JsonReader(j, "p.json")); },
                            "p.json: key 'G'");
  j = Json::parse(R"({"A": [[0]], "Q": [[1]]})");
  ExpectMessage<InputError>([&] { RiccatiProblemFromJson(JsonReader(j, "p.json")); },
                            "p.json: key 'B'");
  j = Json::parse(R"({"A": [[0]], "Q": [[1, 0]], "G": [[1]]})");
  ExpectMessage<InputError>([&] { RiccatiProblemFromJson(JsonReader(j, "p.json")); },
                            "p.json: key 'Q': expected 1x1");
}

// ---- the CLI ----

TEST(RiccatiCli, SolvesAFileAndPrintsJson) {
  const auto r = vsds::testing::RunVsds(
      {"riccati", "--problem", vsds::testing::SourceDir() + "/data/riccati/darex_1_1.json",
       "--discrete"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json j = Json::parse(r.out);
  for (const char* k : {"X", "K", "residual_norm", "relative_residual", "closed_loop_poles",
                        "condition_estimate"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  const MatrixXd X = MatrixFromJson(j["X"], "out");
  EXPECT_NEAR(X(0, 0), 9.0 * (1.0 + std::sqrt(5.0)) / 2.0, 1e-12 * 20);
}

TEST(RiccatiCli, BadInputIsExit2AndNoSolutionIsExit1) {
  const std::string dir = vsds::testing::MakeTempDir("riccati_cli");
  vsds::testing::WriteTextFile(dir + "/bad.json", R"({"A": [[0]], "B": [[1]], "R": [[1]]})");
  auto r = vsds::testing::RunVsds({"riccati", "--problem", dir + "/bad.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("key 'Q'"), std::string::npos) << r.err;
  vsds::testing::WriteTextFile(
      dir + "/unstab.json",
      R"({"A": [[1, 0], [0, -1]], "B": [[0], [1]], "R": [[1]], "Q": [[1, 0], [0, 1]]})");
  r = vsds::testing::RunVsds({"riccati", "--problem", dir + "/unstab.json"});
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.err.find("not stabilizable"), std::string::npos) << r.err;
}

// A mode on the imaginary axis unobservable from Q: no stabilizing solution → exit 1 (a
// computation that cannot produce a result, interfaces.md), naming the mode.
TEST(RiccatiCli, BoundaryModeIsExit1) {
  const std::string dir = vsds::testing::MakeTempDir("riccati_cli_boundary");
  // Undamped oscillator ±i, both states weighted by nothing: Q = 0.
  vsds::testing::WriteTextFile(
      dir + "/axis.json",
      R"({"A": [[0, 1], [-1, 0]], "B": [[0], [1]], "R": [[1]], "Q": [[0, 0], [0, 0]]})");
  const auto r = vsds::testing::RunVsds({"riccati", "--problem", dir + "/axis.json"});
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.err.find("unobservable mode on the imaginary axis"), std::string::npos) << r.err;
  // --require-detectable: the opt-in check refuses an undetectable but solvable problem.
  vsds::testing::WriteTextFile(
      dir + "/undet.json",
      R"({"A": [[1, 0], [0, -1]], "B": [[1, 0], [0, 1]], "R": [[1, 0], [0, 1]], "Q": [[0, 0], [0, 1]]})");
  EXPECT_EQ(vsds::testing::RunVsds({"riccati", "--problem", dir + "/undet.json"}).exit_status, 0);
  const auto rd =
      vsds::testing::RunVsds({"riccati", "--problem", dir + "/undet.json", "--require-detectable"});
  EXPECT_EQ(rd.exit_status, 1);
  EXPECT_NE(rd.err.find("(Q, A) is not detectable"), std::string::npos) << rd.err;
  // The same with an indefinite Q that only the pencil can judge (A = 0, Q = −1): exit 1 too.
  vsds::testing::WriteTextFile(dir + "/pencil.json",
                               R"({"A": [[0]], "B": [[1]], "R": [[1]], "Q": [[-1]]})");
  const auto rp = vsds::testing::RunVsds({"riccati", "--problem", dir + "/pencil.json"});
  EXPECT_EQ(rp.exit_status, 1);
  EXPECT_NE(rp.err.find("eigenvalue on the imaginary axis"), std::string::npos) << rp.err;
}

TEST(RiccatiEquationNames, RoundTripAndAnyCase) {
  for (RiccatiEquation e : kAllRiccatiEquations) {
    RiccatiEquation parsed =
        e == RiccatiEquation::kCare ? RiccatiEquation::kDare : RiccatiEquation::kCare;
    ASSERT_TRUE(StringToRiccatiEquation(ToString(e), &parsed));
    EXPECT_EQ(parsed, e);
  }
  EXPECT_STREQ(ToString(RiccatiEquation::kCare), "CARE");  // the result file's "equation"
  EXPECT_STREQ(ToString(RiccatiEquation::kDare), "DARE");
  RiccatiEquation e = RiccatiEquation::kCare;
  EXPECT_TRUE(StringToRiccatiEquation("dare", &e));
  EXPECT_EQ(e, RiccatiEquation::kDare);
  EXPECT_FALSE(StringToRiccatiEquation("lyapunov", &e));
  EXPECT_EQ(e, RiccatiEquation::kDare);
}

}  // namespace
}  // namespace vsds::riccati
