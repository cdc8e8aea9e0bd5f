#include "synthesis/riccati.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "common/error.h"
#include "common/json_io.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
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
  p = Simple();
  p.S = (MatrixXd(2, 1) << 2.0, 0.0).finished();  // Q − S R⁻¹ Sᵀ has −3 at (0, 0)
  ExpectMessage<InputError>([&] { SolveCare(p); }, "Q - S R^-1 S^T is not positive semidefinite");
  RiccatiProblem g;
  g.A = p.A;
  g.Q = MatrixXd::Identity(2, 2);
  g.G = -MatrixXd::Identity(2, 2);
  ExpectMessage<InputError>([&] { SolveCare(g); }, "G is not positive semidefinite");
  g.G = MatrixXd::Identity(2, 2);
  g.Q = -MatrixXd::Identity(2, 2);
  ExpectMessage<InputError>([&] { SolveDare(g); }, "Q is not positive semidefinite");
}

TEST(Preconditions, StabilizabilityNamed) {
  RiccatiProblem p = Simple();
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();  // unstable mode 1 not reached by B
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  ExpectMessage<ComputationError>([&] { SolveCare(p); }, "(A, B) is not stabilizable");
  p.A = (MatrixXd(2, 2) << 1.5, 0, 0, 0.2).finished();
  ExpectMessage<ComputationError>([&] { SolveDare(p); }, "(A, B) is not stabilizable");
}

TEST(Preconditions, DetectabilityNamed) {
  RiccatiProblem p = Simple();
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();
  p.B = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(2, 2);
  p.Q = (MatrixXd(2, 2) << 0, 0, 0, 1).finished();  // unstable mode 1 unseen by Q
  ExpectMessage<ComputationError>([&] { SolveCare(p); }, "(Q, A) is not detectable");
  RiccatiOptions o;
  o.require_detectable = false;  // then the stabilizing (non-minimal) solution exists
  EXPECT_TRUE(SolveCare(p, o).solved);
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

TEST(Preconditions, PencilEigenvaluesOnTheAxisNamed) {
  // With the PBH tolerance disabled, a mode that is controllable only at 1e-20 makes the
  // Hamiltonian's eigenvalues ±1e-20: on the imaginary axis numerically.
  RiccatiProblem p;
  p.A = MatrixXd::Zero(1, 1);
  p.B = MatrixXd::Constant(1, 1, 1e-20);
  p.R = MatrixXd::Identity(1, 1);
  p.Q = MatrixXd::Identity(1, 1);
  RiccatiOptions o;
  o.rank_tolerance = 1e-300;
  ExpectMessage<ComputationError>([&] { SolveCare(p, o); }, "eigenvalue on the imaginary axis");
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
      {"riccati", "--problem", vsds::testing::SourceDir() + "/data/riccati/darex_1_1.json", "--discrete"});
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
  vsds::testing::WriteTextFile(dir + "/unstab.json",
                               R"({"A": [[1, 0], [0, -1]], "B": [[0], [1]], "R": [[1]], "Q": [[1, 0], [0, 1]]})");
  r = vsds::testing::RunVsds({"riccati", "--problem", dir + "/unstab.json"});
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.err.find("not stabilizable"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vsds::synthesis
