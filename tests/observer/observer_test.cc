// Tests of the real-time observers: MESO (continuous model, discrete implementation), the filtered
// derivative and the linear ESO, and the vsds.meso/1 file.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "common/error.h"
#include "common/linear_systems.h"
#include "observer/filtered_derivative.h"
#include "observer/meso.h"
#include "observer/meso_file.h"
#include "testing/alloc_counter.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::observer {
namespace {

// Eigenvalues of a 3×3 companion-like matrix from LAPACK's QR: relative accuracy ~1e-12 for
// well-separated roots; 1e-9 leaves room for the clustered roots of the bandwidth gains.
constexpr double kPoleRelativeTolerance = 1e-9;

std::vector<std::complex<double>> Sorted(const Eigen::Vector3cd& v) {
  std::vector<std::complex<double>> s(v.data(), v.data() + 3);
  std::sort(s.begin(), s.end(), [](auto a, auto b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return s;
}

TEST(MesoLinearization, PolesAreRootsOfTheCubicFromKnownRoots) {
  // (s + a)(s² + 2σ s + σ² + ω²) = s³ + p1 s² + p2 s + p3 with poles −a, −σ ± jω.
  struct Case {
    double a, sigma, omega;
  };
  for (const Case c : {Case{4.0, 43.0, 137.0}, Case{9950.0, 21.4, 106.0}, Case{250, 120, 60.0},
                       Case{1e3, 10.0, 900.0}}) {
    const double w2 = c.sigma * c.sigma + c.omega * c.omega;
    const MesoParams p{c.a + 2 * c.sigma, 2 * c.a * c.sigma + w2, c.a * w2};
    const auto got = Sorted(LinearizedPoles(p));
    const std::vector<std::complex<double>> want =
        Sorted(Eigen::Vector3cd({-c.a, 0}, {-c.sigma, -c.omega}, {-c.sigma, c.omega}));
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(got[i] - want[i]), kPoleRelativeTolerance * std::abs(want[i]))
          << "a=" << c.a << " pole " << i << ": " << got[i] << " vs " << want[i];
    }
    // The StateSpaceModel form has the same poles.
    const auto model_poles = Poles(LinearizedMeso(p));
    for (int i = 0; i < 3; ++i) {
      const std::complex<double> s = model_poles[i];
      const std::complex<double> residual = s * s * s + p.p1 * s * s + p.p2 * s + p.p3;
      EXPECT_LT(std::abs(residual),
                kPoleRelativeTolerance *
                    (p.p3 + p.p2 * std::abs(s) + p.p1 * std::norm(s) + std::pow(std::abs(s), 3)));
    }
  }
}

TEST(MesoLinearization, HandTunedPolesSatisfyTheCubic) {
  const MesoParams p;  // 90 / 20000 / 80000
  for (const std::complex<double> s : Sorted(LinearizedPoles(p))) {
    const std::complex<double> residual = s * s * s + p.p1 * s * s + p.p2 * s + p.p3;
    EXPECT_LT(std::abs(residual), 1e-9 * p.p3) << s;
    EXPECT_LT(s.real(), 0.0);
  }
  // Independent values from numpy.roots([1, 90, 20000, 80000]) (NumPy 1.24):
  // −4.0712125 and −42.96439375 ± 133.43247924j.
  const auto s = Sorted(LinearizedPoles(p));
  EXPECT_NEAR(s[2].real(), -4.0712125, 1e-7);
  EXPECT_NEAR(s[0].real(), -42.96439375, 1e-7);
  EXPECT_NEAR(std::abs(s[0].imag()), 133.43247924, 1e-7);
}

TEST(MesoLinearization, BandwidthGainsPutAllPolesAtMinusOmega) {
  const MesoParams p = BandwidthGains(250.0);
  EXPECT_DOUBLE_EQ(p.p1, 750.0);
  EXPECT_DOUBLE_EQ(p.p2, 3.0 * 250 * 250);
  EXPECT_DOUBLE_EQ(p.p3, 250.0 * 250 * 250);
  // A triple root is ill-conditioned: a backward error ε moves it by ~ε^(1/3) relative
  // ((1e-11)^(1/3) ≈ 2e-4 with the Hessenberg QR's backward error here), so 1e-3 relative.
  for (const auto s : Sorted(LinearizedPoles(p))) EXPECT_NEAR(std::abs(s + 250.0), 0.0, 250 * 1e-3);
}

// The discrete step is exp(A T): its poles are exp(λ T), inside the unit circle for every stable
// continuous observer, at every rate, including p's up to 1e6 and beyond at 1 kHz where Euler
// (|1 + λT| ≤ 1 needs T·p1 < 2) would diverge. Checked on the characteristic polynomial of Φ
// (well-conditioned even for the clustered poles of the bandwidth gains) against the one built
// from exp(λ_i T) with the exactly known λ_i, and on det Φ = exp(trace(A) T) = exp(−p1 T).
TEST(DiscreteMeso, DiscretePolesAreExpOfContinuousPolesAtAllRates) {
  struct Case {
    double a, sigma, omega;
  };  // poles −a, −σ ± jω
  for (const Case c : {Case{4.0712125, 42.96439375, 133.43247924}, Case{9950, 21.4, 106},
                       Case{100, 100, 0}, Case{1e3, 500, 800}, Case{1e4, 1e3, 3e3}}) {
    const double w2 = c.sigma * c.sigma + c.omega * c.omega;
    const MesoParams p{c.a + 2 * c.sigma, 2 * c.a * c.sigma + w2, c.a * w2};
    for (double rate : {1000.0, 10000.0, 20000.0}) {
      const double t = 1.0 / rate;
      const Eigen::Matrix3d phi = ExactTransition(p, 1.0, rate);
      const std::complex<double> z1 = std::exp(-c.a * t);
      const std::complex<double> z2 = std::exp(std::complex<double>(-c.sigma, c.omega) * t);
      const std::complex<double> z3 = std::conj(z2);
      // det(zI − Φ) = z³ − c2 z² + c1 z − c0
      const double c2 = phi.trace();
      const double c1 = phi(0, 0) * phi(1, 1) - phi(0, 1) * phi(1, 0) + phi(0, 0) * phi(2, 2) -
                        phi(0, 2) * phi(2, 0) + phi(1, 1) * phi(2, 2) - phi(1, 2) * phi(2, 1);
      const double c0 = phi.determinant();
      // expm by scaling and squaring has a backward error ~1e-15 relative to ‖A T‖; the error on
      // Φ is amplified by its largest entries (up to ~1e5 here: the p3-row of the stiffest gains
      // at 1 kHz). 1e-12 · ‖Φ‖² bounds what we measured (1.3e-8 with ‖Φ‖ ≈ 4e4) with margin.
      const double kCoefficientTolerance = 1e-12 * std::max(1.0, phi.squaredNorm());
      EXPECT_NEAR(c2, (z1 + z2 + z3).real(), kCoefficientTolerance)
          << "p1=" << p.p1 << " rate " << rate;
      EXPECT_NEAR(c1, (z1 * z2 + z1 * z3 + z2 * z3).real(), kCoefficientTolerance);
      EXPECT_NEAR(c0, (z1 * z2 * z3).real(), kCoefficientTolerance);
      EXPECT_NEAR(c0, std::exp(-p.p1 * t), kCoefficientTolerance);
      const double radius = DiscreteLinearizedPoles(p, rate).cwiseAbs().maxCoeff();
      EXPECT_LT(radius, 1.0);
      // Eigenvalues of the non-normal Φ are far less accurate than its coefficients (and those of
      // a triple root only to ~(backward error)^(1/3)): a loose check, the coefficients are exact.
      EXPECT_NEAR(radius, std::max(std::abs(z1), std::abs(z2)), 1e-3);
    }
  }
}

TEST(DiscreteMeso, TransitionTableMatchesExpmAndIsStableForEveryN) {
  // Linear interpolation on 64 intervals of n: error ≤ h²/8 max‖∂²Φ/∂n²‖. Relative to the largest
  // entry: 1e-3 for n ≥ 0.05 (|e| ≤ 20 m or rad) bounds the measured 1.1e-4 worst case (stiff gains
  // at 1 kHz); below, the slow poles move like √n and only a coarse 3e-2 holds (|e| > 20 is a
  // fault, not an operating point) — but the interpolated step must stay stable for every n.
  constexpr double kInterpolationTolerance = 1e-3;
  constexpr double kCoarseTolerance = 3e-2;
  for (const MesoParams& p :
       {MesoParams{}, MesoParams{1e4, 4.3e5, 1.2e8}, MesoParams{3e3, 1e6, 1e6}}) {
    for (double rate : {1000.0, 10000.0}) {
      const DiscreteMeso meso(p, rate);
      for (double n : {1.0, 0.999, 0.97, 0.7, 0.5, 0.31, 0.05, 0.004, 0.0}) {
        const double tol = n >= 0.05 ? kInterpolationTolerance : kCoarseTolerance;
        const Eigen::Matrix3d exact = ExactTransition(p, n, rate);
        const Eigen::Matrix3d table = meso.TransitionFor(n);
        EXPECT_LT((exact - table).cwiseAbs().maxCoeff(), tol * exact.cwiseAbs().maxCoeff())
            << "p1=" << p.p1 << " rate=" << rate << " n=" << n;
        const Eigen::Vector3d g_exact = ExactSlopeInput(p, n, rate);
        EXPECT_LT((g_exact - meso.SlopeInputFor(n)).cwiseAbs().maxCoeff(),
                  tol * g_exact.cwiseAbs().maxCoeff());
        if (n > 0) {
          const double radius =
              Eigen::EigenSolver<Eigen::Matrix3d>(table).eigenvalues().cwiseAbs().maxCoeff();
          EXPECT_LT(radius, 1.0) << "n=" << n;
        }
      }
      // n = 1 is a table node: the normal-operation step is the exact one (to the round-off of
      // the augmented expm that builds the table: 1.3e-12 relative measured for the stiffest case).
      const Eigen::Matrix3d exact1 = ExactTransition(p, 1.0, rate);
      EXPECT_LT((meso.TransitionFor(1.0) - exact1).cwiseAbs().maxCoeff(),
                1e-11 * exact1.cwiseAbs().maxCoeff());
    }
  }
}

TEST(DiscreteMeso, ResetInitializesFromTheFirstMeasurement) {
  DiscreteMeso meso(MesoParams{}, 10000);
  meso.Reset(Eigen::Vector2d(0.012, -0.3));
  EXPECT_EQ(meso.position(), Eigen::Vector2d(0.012, -0.3));
  EXPECT_EQ(meso.velocity(), Eigen::Vector2d::Zero());
  EXPECT_EQ(meso.acceleration(), Eigen::Vector2d::Zero());
  // Stepping with the same measurement keeps it at rest exactly (ε = 0 is the fixed point).
  for (int k = 0; k < 100; ++k) meso.Step(Eigen::Vector2d(0.012, -0.3));
  EXPECT_EQ(meso.position(), Eigen::Vector2d(0.012, -0.3));
  EXPECT_EQ(meso.velocity(), Eigen::Vector2d::Zero());
}

// Constant-velocity ramp: the ESO's internal model (two integrators behind the error) makes the
// steady-state velocity error zero, at every rate and for stiff gains.
TEST(DiscreteMeso, ConvergesOnAConstantVelocityRampToZeroSteadyError) {
  const Eigen::Vector2d v(0.25, -1.5);  // m/s, rad/s
  const Eigen::Vector2d q0(0.01, 0.2);
  for (const MesoParams& p :
       {MesoParams{}, MesoParams{1e4, 4.3e5, 1.2e8}, MesoParams{3e3, 1e6, 1e8}}) {
    for (double rate : {1000.0, 10000.0, 20000.0}) {
      DiscreteMeso meso(p, rate);
      // 12 s: 50 time constants of the hand-tuned gains' slowest pole (−4.09 rad/s).
      const int n = static_cast<int>(12.0 * rate);
      meso.Reset(q0);
      for (int k = 0; k < n; ++k) meso.Step(q0 + v * (k / rate));
      // Zero steady error to round-off: the transient decays below 1e-12 relative after 50 time
      // constants (exp(-50) ≈ 2e-22), so what is left is floating-point error on values ~10.
      EXPECT_LT((meso.velocity() - v).cwiseAbs().maxCoeff(), 1e-9)
          << "p1=" << p.p1 << " rate " << rate;
      // Position: the estimate after Step(y_k) is the state at t_k, so it converges to q(t_k).
      const Eigen::Vector2d q_last = q0 + v * ((n - 1) / rate);
      EXPECT_LT((meso.position() - q_last).cwiseAbs().maxCoeff(), 1e-9);
      // The lumped acceleration of a ramp is zero; ẑ3's round-off scales with p3/p1 (its gain).
      EXPECT_LT(meso.acceleration().cwiseAbs().maxCoeff(), 1e-9 * (1.0 + p.p3 / p.p1));
    }
  }
}

// The discrete implementation against the continuous model integrated by RK4 with fine sub-steps
// and the same measurement reconstruction (linear between samples). Low gains against a large,
// fast motion keep the error O(1), so the normalization is active throughout (n down to ~0.3);
// the only difference left is holding n over a sample.
TEST(DiscreteMeso, MatchesTheContinuousModelWithTheNonlinearityActive) {
  const MesoParams p{20, 150, 300};
  const double rate = 10000;
  DiscreteMeso meso(p, rate);
  auto measurement = [](double t) {
    return Eigen::Vector2d(3.0 * std::sin(2 * M_PI * 2 * t), 2.0 * std::cos(2 * M_PI * 3 * t));
  };
  meso.Reset(measurement(0.0));
  MesoState z = MesoState::Zero();
  z.row(0) = measurement(0.0).transpose();
  Eigen::Vector2d y_prev = measurement(0.0);
  constexpr int kSubsteps = 50;
  const double h = 1.0 / (rate * kSubsteps);
  double worst = 0, scale = 0, n_min = 1;
  for (int k = 1; k < 10000; ++k) {  // 1 s
    const Eigen::Vector2d y = measurement(k / rate);
    meso.Step(y);
    auto y_at = [&](double tau) { return Eigen::Vector2d(y_prev + (y - y_prev) * (tau * rate)); };
    for (int s = 0; s < kSubsteps; ++s) {
      const double tau = s * h;
      const MesoState k1 = MesoDerivative(p, z, y_at(tau));
      const MesoState k2 = MesoDerivative(p, z + 0.5 * h * k1, y_at(tau + 0.5 * h));
      const MesoState k3 = MesoDerivative(p, z + 0.5 * h * k2, y_at(tau + 0.5 * h));
      const MesoState k4 = MesoDerivative(p, z + h * k3, y_at(tau + h));
      z += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    y_prev = y;
    const Eigen::Vector2d e = z.row(0).transpose() - y;
    n_min = std::min(n_min, 1.0 / std::sqrt(e.squaredNorm() + 1.0));
    const MesoState diff = meso.state() - z;
    for (int r = 0; r < 3; ++r) {
      worst = std::max(worst,
                       diff.row(r).cwiseAbs().maxCoeff() / (1.0 + z.row(r).cwiseAbs().maxCoeff()));
    }
    scale = std::max(scale, z.row(1).cwiseAbs().maxCoeff());
  }
  // Holding n at its midpoint value is second order in T·dn/dt per step and the error dynamics
  // are stable, so the global error stays at the local one. 1e-4 relative per state bounds the
  // measured 6.3e-7 with a wide margin (sub-step RK4 error is ~1e-12 here).
  EXPECT_LT(worst, 1e-4) << "velocity scale " << scale << " n_min " << n_min;
  EXPECT_LT(n_min, 0.6);  // the normalization was active
}

TEST(DiscreteMeso, NormalizationCouplesTheDofs) {
  // The same plunge error with and without a large pitch error: the pitch error lowers n and
  // with it the plunge's p2, p3 correction.
  const MesoParams p{200, 2e4, 3e5};
  DiscreteMeso a(p, 10000), b(p, 10000);
  a.Reset(Eigen::Vector2d::Zero());
  b.Reset(Eigen::Vector2d::Zero());
  a.Step(Eigen::Vector2d(0.5, 0.0));
  b.Step(Eigen::Vector2d(0.5, 3.0));
  EXPECT_GT(a.velocity()[0], 1.05 * b.velocity()[0]);
}

TEST(DiscreteMeso, IgnoresNonFiniteMeasurements) {
  DiscreteMeso meso(MesoParams{}, 10000);
  meso.Reset(Eigen::Vector2d(1, 2));
  meso.Step(Eigen::Vector2d(NAN, 2));
  meso.Step(Eigen::Vector2d(1, INFINITY));
  EXPECT_EQ(meso.rejected_samples(), 2u);
  EXPECT_TRUE(meso.position().allFinite());
  EXPECT_EQ(meso.position(), Eigen::Vector2d(1, 2));
}

TEST(DiscreteMeso, RejectsInvalidConfiguration) {
  EXPECT_THROW(DiscreteMeso(MesoParams{10, 10, 1000}, 10000), InputError);  // p1 p2 < p3
  EXPECT_THROW(DiscreteMeso(MesoParams{-1, 10, 1}, 10000), InputError);
  EXPECT_THROW(DiscreteMeso(MesoParams{}, 0.0), InputError);
  EXPECT_THROW(FilteredDerivative(0.0, 10000), InputError);
  EXPECT_THROW(LinearEso(-5.0, 10000), InputError);
  std::string why;
  EXPECT_FALSE((MesoParams{10, 10, 1000}.IsValid(&why)));
  EXPECT_NE(why.find("p1·p2 must exceed p3"), std::string::npos) << why;
}

TEST(FilteredDerivative, IsExactOnARampAndHasTheDocumentedPole) {
  const double rate = 10000, tau = 0.004;
  FilteredDerivative fd(tau, rate);
  EXPECT_NEAR(fd.pole(), std::exp(-1.0 / (tau * rate)), 1e-15);
  const Eigen::Vector2d v(0.3, -2.0);
  fd.Reset(Eigen::Vector2d::Zero());
  double t = 0;
  for (int k = 1; k <= 20000; ++k) {  // 50 τ
    fd.Step(v * (k / rate));
    t = k / rate;
  }
  EXPECT_LT((fd.velocity() - v).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(fd.position(), Eigen::Vector2d(v * t));
  // After one step from rest the filter has moved (1 − a) of the way (first-order lag).
  FilteredDerivative one(tau, rate);
  one.Reset(Eigen::Vector2d::Zero());
  one.Step(v / rate);
  EXPECT_NEAR(one.velocity()[0], (1 - one.pole()) * v[0], 1e-15);
}

TEST(LinearEso, EqualsMesoWithoutNormalization) {
  const double rate = 10000;
  LinearEso eso(150.0, rate);
  EXPECT_LT(
      (eso.transition() - ExactTransition(BandwidthGains(150.0), 1.0, rate)).cwiseAbs().maxCoeff(),
      1e-15);
  // With errors of micrometres (n = 1 − 1e-12) MESO and linear ESO agree to round-off.
  DiscreteMeso meso(BandwidthGains(150.0), rate);
  eso.Reset(Eigen::Vector2d::Zero());
  meso.Reset(Eigen::Vector2d::Zero());
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector2d y(1e-6 * std::sin(k * 0.01), 1e-6 * std::cos(k * 0.003));
    eso.Step(y);
    meso.Step(y);
  }
  EXPECT_LT((eso.velocity() - meso.velocity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RealTime, StepsAllocateNothing) {
  std::vector<std::unique_ptr<VelocityObserver>> obs;
  obs.push_back(std::make_unique<DiscreteMeso>(MesoParams{}, 10000));
  obs.push_back(std::make_unique<FilteredDerivative>(0.004, 10000));
  obs.push_back(std::make_unique<LinearEso>(200.0, 10000));
  double sink = 0;
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (auto& o : obs) {
      o->Reset(Eigen::Vector2d(0.1, 0.2));
      for (int k = 0; k < 10000; ++k) {
        o->Step(Eigen::Vector2d(0.1 + 1e-3 * std::sin(k * 1e-3), 0.2 + (k % 7) * 1e-4));
        sink += o->velocity()[0] + o->position()[1];
      }
      o->Step(Eigen::Vector2d(NAN, 0.0));
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(sink));
  // The counter works (guards against a test that cannot fail).
  uint64_t probe_allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    auto* probe = new std::vector<int>(10);
    probe_allocations = counter.count();
    delete probe;
  }
  EXPECT_GE(probe_allocations, 1u);
}

TEST(MesoFile, DiscreteDescriptionMatchesTheRuntimeObserver) {
  const MesoParams p{1e4, 4.3e5, 1.2e8};
  const Json j = DiscreteMesoToJson(p, 10000);
  const Eigen::MatrixXd phi = MatrixFromJson(j["Phi"], "Phi");
  const DiscreteMeso meso(p, 10000);
  EXPECT_LT((phi - meso.TransitionFor(1.0)).cwiseAbs().maxCoeff(),
            1e-11 * phi.cwiseAbs().maxCoeff());
  EXPECT_LT(j["spectral_radius"].get<double>(), 1.0);
  EXPECT_EQ(j["discrete_poles"].size(), 3u);
  EXPECT_THROW(DiscreteMesoToJson(MesoParams{1, 1, 5}, 10000), InputError);
}

// ---- vsds.meso/1 ----
TEST(MesoFile, RoundTripsAndValidates) {
  const std::string dir = testing::MakeTempDir("meso_file");
  MesoFile f;
  f.params = MesoParams{412.5, 6.1e4, 2.9e6};
  f.rate_hz = 20000;
  f.metrics = Json{{"tuning_objective_percent", 4.2}};
  SaveMesoFile(dir + "/m.json", f);
  const MesoFile g = ReadMesoFile(dir + "/m.json");
  EXPECT_EQ(g.params.p1, 412.5);
  EXPECT_EQ(g.params.p2, 6.1e4);
  EXPECT_EQ(g.params.p3, 2.9e6);
  EXPECT_EQ(g.rate_hz, 20000);
  EXPECT_EQ(g.metrics["tuning_objective_percent"], 4.2);
  EXPECT_EQ(LoadMesoFile(dir + "/m.json").p1, 412.5);

  auto expect_error = [&](const std::string& text, const std::string& fragment) {
    testing::WriteTextFile(dir + "/bad.json", text);
    try {
      LoadMesoFile(dir + "/bad.json");
      ADD_FAILURE() << "accepted " << text;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
      EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
    }
  };
  expect_error(R"({"format": "vsds.meso/1", "p1": 90, "p3": 80000, "rate_hz": 10000})", "'p2'");
  expect_error(R"({"format": "vsds.meso/2", "p1": 90, "p2": 2e4, "p3": 8e4, "rate_hz": 1e4})",
               "format");
  expect_error(R"({"format": "vsds.model/1", "p1": 90, "p2": 2e4, "p3": 8e4, "rate_hz": 1e4})",
               "format");
  expect_error(R"({"format": "vsds.meso/1", "p1": "90", "p2": 2e4, "p3": 8e4, "rate_hz": 1e4})",
               "'p1'");
  expect_error(R"({"format": "vsds.meso/1", "p1": -90, "p2": 2e4, "p3": 8e4, "rate_hz": 1e4})",
               "'p1'");
  expect_error(R"({"format": "vsds.meso/1", "p1": 1, "p2": 2, "p3": 8e4, "rate_hz": 1e4})",
               "p1·p2 > p3");
  expect_error(R"({"format": "vsds.meso/1", "p1": 90, "p2": 2e4, "p3": 8e4})", "'rate_hz'");
  expect_error(
      R"({"format": "vsds.meso/1", "p1": 90, "p2": 2e4, "p3": 8e4, "rate_hz": 1e4, "metrics": 3})",
      "'metrics'");
  expect_error("{\"format\": \"vsds.meso/1\",", "bad.json");
}

}  // namespace
}  // namespace vsds::observer
