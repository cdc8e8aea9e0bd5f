// End-to-end identification: synthetic chirp logs from the drive models of system.md section 3
// (exact ZOH simulation, so the true discrete system is known), and the DaISy real-data targets.
#include "identify/identify.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <complex>
#include <limits>
#include <random>
#include <utility>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/pipeline.h"
#include "testing/drive_models.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

// Logarithmic chirp f0 → f1 over duration_s, amplitude 1 V, sampled at rate_hz.
Eigen::VectorXd LogChirp(double f0, double f1, double duration_s, double rate_hz) {
  const int n = static_cast<int>(duration_s * rate_hz);
  Eigen::VectorXd u(n);
  const double k = std::log(f1 / f0) / duration_s;
  for (int i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    u[i] = std::sin(2 * M_PI * f0 * (std::exp(k * t) - 1.0) / k);
  }
  return u;
}

Eigen::VectorXd Simulate(const StateSpaceModel& m, const Eigen::VectorXd& u, double ts) {
  const DiscretePair d = DiscretizeZoh(m.A, m.B, ts);
  return SimulateDiscrete(d.Ad, d.Bd, m.C, m.D, Eigen::VectorXd::Zero(m.num_states()), u).col(0);
}

// Largest relative pole error after matching poles by nearest neighbour.
double WorstPoleError(const StateSpaceModel& est, const StateSpaceModel& truth) {
  const Eigen::VectorXcd pe = Poles(est), pt = Poles(truth);
  double worst = 0;
  for (Eigen::Index i = 0; i < pt.size(); ++i) {
    double best = 1e300;
    for (Eigen::Index j = 0; j < pe.size(); ++j) best = std::min(best, std::abs(pe[j] - pt[i]));
    worst = std::max(worst, best / std::abs(pt[i]));
  }
  return worst;
}

// The plunge drive's response to a log chirp f0 → f1 Hz with 30 dB white sensor noise (noise std
// the output's RMS / 31.6), seeded.
ingest::Log NoisyPlungeChirp(const char* name, double f0, double f1, double duration_s,
                             double rate_hz, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  const Eigen::VectorXd u = LogChirp(f0, f1, duration_s, rate_hz);
  Eigen::VectorXd y = Simulate(testing::SpecPlungeDrive(), u, 1.0 / rate_hz);
  const double sigma = std::sqrt((y.array() - y.mean()).square().mean()) / 31.6;
  for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
  return ingest::MakeLog(name, u, y, 1.0 / rate_hz);
}

struct SyntheticCase {
  const char* name;
  StateSpaceModel model;
};

// Noiseless 1-150 Hz log chirp at 10 kHz: poles within 0.1 % and fit ≥ 99.9 % (the issue's
// targets). 20 s = 200 000 samples for the plunge drive (the benchmark's size); 5 s for pitch to
// keep the suite fast (same excitation band, a faster sweep).
TEST(IdentifySynthetic, NoiselessDrivesIdentifyBack) {
  constexpr double kRateHz = 10000, kTs = 1.0 / kRateHz;
  constexpr double kPoleTol = 1e-3, kMinFit = 99.9;
  for (const auto& [name, truth, duration] : {std::tuple<const char*, StateSpaceModel, double>{
                                                  "plunge", testing::SpecPlungeDrive(), 20.0},
                                              std::tuple<const char*, StateSpaceModel, double>{
                                                  "pitch", testing::SpecPitchDrive(), 5.0}}) {
    const Eigen::VectorXd u = LogChirp(1, 150, duration, kRateHz);
    const Eigen::VectorXd y = Simulate(truth, u, kTs);
    const ingest::Log log = ingest::MakeLog(name, u, y, kTs);
    const IdentifyResult r = Identify({log}, IdentifyOptions());
    SCOPED_TRACE(r.summary.BriefReport());
    EXPECT_EQ(r.model.time_domain, TimeDomain::kContinuous);
    EXPECT_LT(WorstPoleError(r.model, truth), kPoleTol) << name;
    EXPECT_GE(r.summary.estimation_percent, kMinFit) << name;
    EXPECT_NEAR(DcGain(r.model)(0, 0), DcGain(truth)(0, 0), 1e-3 * std::abs(DcGain(truth)(0, 0)));
  }
}

// 30 dB SNR white sensor noise: fit consistent with the noise level (noise-to-signal 1/31.6 →
// fit ≈ 100·(1 − 0.0316) = 96.8 %), poles within 2 %, and a validation log with its own noise.
TEST(IdentifySynthetic, ThirtyDbNoise) {
  constexpr double kRateHz = 10000, kTs = 1.0 / kRateHz;
  const StateSpaceModel truth = testing::SpecPlungeDrive();
  std::mt19937 rng(42);
  std::normal_distribution<double> g;
  auto noisy = [&](double duration) {
    const Eigen::VectorXd u = LogChirp(1, 150, duration, kRateHz);
    Eigen::VectorXd y = Simulate(truth, u, kTs);
    const double rms = std::sqrt((y.array() - y.mean()).square().mean());
    const double sigma = rms / std::pow(10.0, 30.0 / 20.0);
    for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
    return ingest::MakeLog("noisy", u, y, kTs);
  };
  const ingest::Log est = noisy(5.0), val = noisy(5.0);
  const IdentifyResult r = Identify({est}, IdentifyOptions(), {val});
  SCOPED_TRACE(r.summary.BriefReport());
  const double expected_fit = 100.0 * (1.0 - std::pow(10.0, -30.0 / 20.0));
  // The optimum leaves exactly the noise as residual: fit within 0.3 points of the noise bound
  // (sampling variation of the noise's norm over 5e4 samples is ~0.01 points; 0.3 allows the
  // estimation error of 4 + 2 parameters).
  EXPECT_NEAR(r.summary.estimation_percent, expected_fit, 0.3);
  EXPECT_NEAR(r.summary.validation_percent, expected_fit, 0.3);
  EXPECT_LT(WorstPoleError(r.model, truth), 0.02);
  // With white measurement noise the output-error residual is white and independent of u.
  EXPECT_TRUE(r.summary.estimation.front().cross_correlation.pass);
  // Pole standard deviations are reported and small with this excitation.
  ASSERT_EQ(r.summary.poles.size(), 2u);
  for (const auto& p : r.summary.poles) EXPECT_LT(p.relative_std, 0.01);
}

// The source's narrow 2-5 Hz chirp does not excite the 50-70 Hz poles: the report must say so.
TEST(IdentifySynthetic, NarrowChirpIsFlaggedAsPoorlyDetermined) {
  const IdentifyResult r =
      Identify({NoisyPlungeChirp("narrow", 2, 5, 5.0, 10000, 3)}, IdentifyOptions());
  const std::string report = r.summary.BriefReport();
  SCOPED_TRACE(report);
  bool excitation = false, poorly = false;
  for (const auto& w : r.summary.warnings) {
    excitation |= w.find("excitation") != std::string::npos;
    poorly |= w.find("poorly determined") != std::string::npos;
  }
  EXPECT_TRUE(excitation);
  EXPECT_TRUE(poorly);
  double worst_rel_std = 0;
  for (const auto& p : r.summary.poles)
    worst_rel_std = std::max(worst_rel_std, std::isnan(p.relative_std) ? 1e9 : p.relative_std);
  EXPECT_GT(worst_rel_std, 0.10);
  EXPECT_NE(report.find("WARNING"), std::string::npos);
}

// An open-loop unstable plant (poles 1.02 and 0.7) measured in closed loop under u = r − 0.6 y
// (closed-loop poles inside the unit circle), r white: the data a lab gets from an unstable rig.
// With allow_unstable the refinement recovers the true poles (noise-free data: the output-error
// optimum is the plant itself; tolerance 1e-6, the refinement's convergence tolerance on a
// 400-sample record); without it the stable structure cannot, and the report says the data look
// integrating or unstable.
TEST(IdentifySynthetic, UnstablePlantInClosedLoop) {
  const Eigen::Vector2d true_poles(1.02, 0.7);
  const double a1 = -(true_poles[0] + true_poles[1]), a2 = true_poles[0] * true_poles[1];
  const double b1 = 0.5, b2 = 0.2;  // y[k] = -a1 y[k-1] - a2 y[k-2] + b1 u[k-1] + b2 u[k-2]
  constexpr int kSamples = 400;
  constexpr double kFeedback = 0.6;
  std::mt19937 rng(17);
  std::normal_distribution<double> g;
  Eigen::VectorXd u = Eigen::VectorXd::Zero(kSamples), y = Eigen::VectorXd::Zero(kSamples);
  for (int k = 0; k < kSamples; ++k) {
    if (k >= 2) y[k] = -a1 * y[k - 1] - a2 * y[k - 2] + b1 * u[k - 1] + b2 * u[k - 2];
    u[k] = g(rng) - kFeedback * y[k];
  }
  ASSERT_LT(y.cwiseAbs().maxCoeff(), 1e3);  // the loop is stable
  // Raw signals: removing each signal's mean would add an offset the unstable mode amplifies.
  ingest::LogSelection raw;
  raw.detrend = ingest::Detrend::kNone;
  const ingest::Log log = ingest::MakeLog("unstable[est]", u, y, 1.0, raw);
  IdentifyOptions o;
  o.order = 2;
  o.time_domain = TimeDomain::kDiscrete;
  o.allow_unstable = true;
  const IdentifyResult r = Identify({log}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  Eigen::VectorXd poles = Poles(r.model).real();
  std::sort(poles.data(), poles.data() + poles.size(), std::greater<double>());
  EXPECT_NEAR(poles[0], true_poles[0], 1e-6);
  EXPECT_NEAR(poles[1], true_poles[1], 1e-6);
  EXPECT_GT(r.summary.estimation_percent, 99.999);
  bool unstable_warning = false;
  for (const auto& w : r.summary.warnings)
    unstable_warning |= w.find("the model is unstable") != std::string::npos;
  EXPECT_TRUE(unstable_warning);

  o.allow_unstable = false;
  const IdentifyResult s = Identify({log}, o);
  EXPECT_LT(Poles(s.model).cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT(s.summary.estimation_percent, 99.0);
  bool slow_warning = false;
  for (const auto& w : s.summary.warnings)
    slow_warning |= w.find("integrating or unstable") != std::string::npos;
  EXPECT_TRUE(slow_warning);

  o.time_domain = TimeDomain::kContinuous;
  o.allow_unstable = true;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("discrete"), std::string::npos);
}

// ---- DaISy real data (../shared/data/benchmarks/README.md): discrete models, Ts = 1,
// estimate on the first part, validate on the rest. Targets of issue 3. ----
struct RealCase {
  const char* file;
  int split, order, block_rows;
  // Feedthrough: the robot arm's output is an acceleration, which responds to the torque input
  // within the sample (D ≠ 0 physically); the dryer (transport delay) and the flutter data do not.
  bool fit_d;
  double min_validation_percent;
};

IdentifyResult RunRealCase(const RealCase& c) {
  ingest::LogSelection sel;
  sel.input = "1";
  sel.output = "2";
  sel.sample_time_s = 1.0;
  sel.detrend = ingest::Detrend::kNone;
  const ingest::Log all = ingest::LoadLog(testing::BenchmarkData(c.file), sel);
  // Each part has its own mean removed (LogSelection's default detrend, what the CLI does with
  // an estimation and a validation log).
  const Eigen::VectorXd& u = all.u;
  const Eigen::VectorXd& y = all.y;
  const ingest::Log est =
      ingest::MakeLog(std::string(c.file) + "[est]", u.head(c.split), y.head(c.split), 1.0);
  const ingest::Log val = ingest::MakeLog(std::string(c.file) + "[val]", u.tail(u.size() - c.split),
                                          y.tail(y.size() - c.split), 1.0);
  IdentifyOptions o;
  o.order = c.order;
  o.time_domain = TimeDomain::kDiscrete;
  o.subspace.block_rows = c.block_rows;
  o.fit_d = c.fit_d;
  const IdentifyResult r = Identify({est}, o, {val});
  SCOPED_TRACE(r.summary.BriefReport());
  std::printf("%s order %d: estimation %.2f %%, validation %.2f %% (subspace %.2f %%)\n", c.file,
              c.order, r.summary.estimation_percent, r.summary.validation_percent,
              r.summary.subspace_estimation_percent);
  EXPECT_GE(r.summary.validation_percent, c.min_validation_percent);
  return r;
}

bool HasCoverageWarning(const IdentifyResult& r) {
  for (const auto& w : r.summary.warnings) {
    if (w.find("measures extrapolation") != std::string::npos) return true;
  }
  return false;
}

TEST(IdentifyRealData, Dryer) {
  VSDS_REQUIRE_SHARED();
  const IdentifyResult r = RunRealCase({"dryer.dat", 500, 3, 15, false, 89.5});
  // The binary input has the same spectrum in both halves.
  ASSERT_TRUE(r.summary.validation.at(0).coverage_checked);
  EXPECT_LT(r.summary.validation[0].coverage.uncovered_fraction, 0.01);
  EXPECT_FALSE(HasCoverageWarning(r));
}
TEST(IdentifyRealData, RobotArm) {
  VSDS_REQUIRE_SHARED();
  RunRealCase({"robot_arm.dat", 512, 4, 20, true, 96.4});
}
TEST(IdentifyRealData, Flutter) {
  VSDS_REQUIRE_SHARED();
  const IdentifyResult r = RunRealCase({"flutter.dat", 600, 2, 15, false, 56.0});
  // The validation part (601:1024) is driven at 0.094-0.11 Hz, where the estimation part's input
  // has < 0.1 % of its peak power. Reference: SciPy 1.10 scipy.signal.welch (Hann, 128-sample
  // segments, 50 % overlap, each part's mean removed), share of the validation input's power in
  // the bins where the estimation input's is below 1 % of its peak: 0.9220341064287751. Same
  // definition, independent FFT and averaging: agreement to 1e-9 (rounding of two Welch sums).
  ASSERT_TRUE(r.summary.validation.at(0).coverage_checked);
  const ExcitationCoverage& c = r.summary.validation[0].coverage;
  EXPECT_NEAR(c.uncovered_fraction, 0.9220341064287751, 1e-9);
  EXPECT_EQ(c.segment_samples, 128);
  EXPECT_NEAR(c.uncovered_low_hz, 0.09375, 1e-12);
  EXPECT_NEAR(c.uncovered_high_hz, 0.109375, 1e-12);
  EXPECT_TRUE(HasCoverageWarning(r));
}
// Ball and beam (DaISy 96-004): an open-loop unstable, integrating plant; n4sid gives unstable
// models (benchmarks README). vsds's structures are stable, so its model has a pole at the
// structure's radius bound, and the report must say the data look integrating or unstable.
TEST(IdentifyRealData, BallbeamIsReportedAsIntegratingOrUnstable) {
  VSDS_REQUIRE_SHARED();
  const IdentifyResult r = RunRealCase({"ballbeam.dat", 500, 2, 15, true, -1e9});
  EXPECT_LT(Poles(r.model).cwiseAbs().maxCoeff(), 1.0);
  bool warned = false;
  for (const auto& w : r.summary.warnings)
    warned |= w.find("integrating or unstable") != std::string::npos;
  EXPECT_TRUE(warned);
}

// Order 8 once came out unstable (|z| > 1: a reflection coefficient tanh(θ) rounded to ±1 and the
// companion form put a pole across the unit circle). The structure now bounds every pole by
// kMaxDiscretePoleRadius; the reported model must be stable.
TEST(IdentifyRealData, FlutterOrderEightIsStable) {
  VSDS_REQUIRE_SHARED();
  const IdentifyResult r = RunRealCase({"flutter.dat", 600, 8, 15, false, 50.0});
  EXPECT_LT(Poles(r.model).cwiseAbs().maxCoeff(), kMaxDiscretePoleRadius);
  EXPECT_LT(Poles(r.model).cwiseAbs().maxCoeff(), 1.0);
}

}  // namespace
}  // namespace vsds::identify

namespace vsds::identify {
namespace {

// data/logs/pitch_chirp_*.csv were simulated by SciPy (cont2discrete ZOH, an implementation
// independent of ours) from the pitch drive with 30 dB noise: the identified poles and DC gain
// match the true ones within the noise's effect (2 %), the fits the 30 dB bound (96.84 %).
TEST(IdentifySampleLogs, ScipyGeneratedPitchChirp) {
  const std::string dir = testing::SourceDir() + "/data/logs/";
  const ingest::Log est = ingest::LoadLog(dir + "pitch_chirp_est.csv", ingest::LogSelection());
  const ingest::Log val = ingest::LoadLog(dir + "pitch_chirp_val.csv", ingest::LogSelection());
  EXPECT_EQ(est.metadata.at("dof"), "pitch");
  const IdentifyResult r = Identify({est}, IdentifyOptions(), {val});
  SCOPED_TRACE(r.summary.BriefReport());
  EXPECT_LT(WorstPoleError(r.model, testing::SpecPitchDrive()), 0.02);
  EXPECT_NEAR(DcGain(r.model)(0, 0), DcGain(testing::SpecPitchDrive())(0, 0),
              0.02 * std::abs(DcGain(testing::SpecPitchDrive())(0, 0)));
  EXPECT_NEAR(r.summary.estimation_percent, 96.84, 0.5);
  EXPECT_NEAR(r.summary.validation_percent, 96.84, 0.5);
}

}  // namespace
}  // namespace vsds::identify

namespace vsds::identify {
namespace {

// Issue 19: the pitch drive, 2 s of a 1-150 Hz log chirp at 5 kHz with 30 dB noise and 5 glitches
// of 50x the output's RMS (a sensor's bad samples).
struct GlitchData {
  ingest::Log clean, glitched;
  StateSpaceModel truth;
};
GlitchData MakeGlitchData() {
  constexpr double kRate = 5000;
  const Eigen::VectorXd u = 0.5 * LogChirp(1.0, 150.0, 2.0, kRate);
  Eigen::VectorXd y = Simulate(testing::SpecPitchDrive(), u, 1 / kRate);
  const double rms = std::sqrt(y.array().square().mean());
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (Eigen::Index i = 0; i < y.size(); ++i) y[i] += rms / 31.6 * g(rng);
  Eigen::VectorXd yg = y;
  for (int i : {1500, 3700, 5200, 7100, 9300}) yg[i] += (i % 2 ? -50.0 : 50.0) * rms;
  GlitchData d;
  d.clean = ingest::MakeLog("clean", u, y, 1 / kRate);
  d.glitched = ingest::MakeLog("glitched", u, yg, 1 / kRate);
  d.truth = testing::SpecPitchDrive();
  return d;
}

TEST(IdentifyGlitch, RobustLossRecoversTheCleanPolesWherePlainLeastSquaresDoesNot) {
  const GlitchData d = MakeGlitchData();
  const IdentifyResult clean = Identify({d.clean}, IdentifyOptions());
  const IdentifyResult plain = Identify({d.glitched}, IdentifyOptions());
  IdentifyOptions huber_options;
  huber_options.refinement.robust_loss = RobustLoss::kHuber;
  const IdentifyResult huber = Identify({d.glitched}, huber_options);
  IdentifyOptions cauchy_options;
  cauchy_options.refinement.robust_loss = RobustLoss::kCauchy;
  const IdentifyResult cauchy = Identify({d.glitched}, cauchy_options);
  SCOPED_TRACE(clean.summary.BriefReport() + plain.summary.BriefReport() +
               huber.summary.BriefReport() + cauchy.summary.BriefReport());
  const double e_clean = WorstPoleError(clean.model, d.truth);
  const double e_plain = WorstPoleError(plain.model, d.truth);
  const double e_huber = WorstPoleError(huber.model, d.truth);
  const double e_cauchy = WorstPoleError(cauchy.model, d.truth);
  // The clean fit's pole error is the noise floor (30 dB on 10^4 samples: well below 1 %).
  EXPECT_LT(e_clean, 0.01);
  // The robust fits stay within 1.5x the clean fit's error (plus 0.1 % for rounding): the glitches
  // no longer decide the model.
  EXPECT_LT(e_huber, 1.5 * e_clean + 1e-3);
  EXPECT_LT(e_cauchy, 1.5 * e_clean + 1e-3);
  // Plain least squares is clearly worse: at least 3x the clean error.
  EXPECT_GT(e_plain, 3.0 * e_clean);
  // All five glitches reported, at their times (sample index / 5 kHz).
  EXPECT_EQ(huber.summary.outliers.count, 5);
  ASSERT_FALSE(huber.summary.outliers.samples.empty());
  EXPECT_NEAR(huber.summary.outliers.samples[0].time_s, 1500 / 5000.0, 1e-12);
  EXPECT_EQ(plain.summary.outliers.count, 5);
  EXPECT_EQ(clean.summary.outliers.count, 0);
}

// Multiple shooting (SuiteSparse, then the single-shooting polish) and plain single shooting reach
// the same optimum on a noisy 4-s plunge chirp (40 000 samples, 20 segments).
TEST(IdentifyShooting, MultipleAndSingleAgree) {
  constexpr double kTs = 1e-4;
  const Eigen::VectorXd u = LogChirp(1, 150, 4.0, 1 / kTs);
  Eigen::VectorXd y = Simulate(testing::SpecPlungeDrive(), u, kTs);
  std::mt19937 rng(9);
  std::normal_distribution<double> g;
  const double sigma = std::sqrt(y.array().square().mean()) / 31.6;
  for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
  const ingest::Log log = ingest::MakeLog("shoot", u, y, kTs);
  IdentifyOptions single, multiple;
  single.refinement.shooting = Shooting::kSingle;
  multiple.refinement.shooting = Shooting::kMultiple;
  const IdentifyResult a = Identify({log}, single), b = Identify({log}, multiple);
  EXPECT_FALSE(a.summary.refinement.used_multiple_shooting);
  EXPECT_TRUE(b.summary.refinement.used_multiple_shooting);
  EXPECT_EQ(b.summary.refinement.segments, 20);
  // Same minimum of the same cost: fits agree to 1e-6 points, poles to 1e-6 relative.
  EXPECT_NEAR(a.summary.estimation_percent, b.summary.estimation_percent, 1e-6);
  EXPECT_LT(WorstPoleError(a.model, b.model), 1e-6);
}

// --order auto without a validation log picks by AIC and never prefers order 1 for a 2nd-order
// plant.
TEST(IdentifyOrderAuto, AicWithoutValidation) {
  constexpr double kTs = 1e-4;
  const Eigen::VectorXd u = LogChirp(1, 150, 2.0, 1 / kTs);
  Eigen::VectorXd y = Simulate(testing::SpecPitchDrive(), u, kTs);
  std::mt19937 rng(10);
  std::normal_distribution<double> g;
  const double sigma = std::sqrt(y.array().square().mean()) / 31.6;
  for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
  IdentifyOptions o;
  o.auto_order = true;
  const IdentifyResult r = Identify({ingest::MakeLog("auto", u, y, kTs)}, o);
  ASSERT_EQ(r.summary.order_candidates.size(), 4u);
  EXPECT_GE(r.model.num_states(), 2);
  EXPECT_LT(r.summary.order_candidates[0].estimation_percent,
            r.summary.order_candidates[1].estimation_percent - 5.0);
  EXPECT_NE(r.summary.BriefReport().find("order selection (AIC)"), std::string::npos);
}

}  // namespace
}  // namespace vsds::identify

namespace vsds::identify {
namespace {

// Two experiments of one plant (different chirps, different initial states): one model, one
// initial state each; a log at another sample time is refused naming it.
TEST(IdentifyExperiments, SeveralLogsOnePlant) {
  constexpr double kTs = 1e-4;
  const StateSpaceModel truth = testing::SpecPlungeDrive();
  const DiscretePair d = DiscretizeZoh(truth.A, truth.B, kTs);
  // Explicit return type: the column of a temporary matrix must be copied, not referenced.
  auto run = [&](double f0, double f1, const Eigen::Vector2d& x0) -> Eigen::VectorXd {
    const Eigen::MatrixXd u = LogChirp(f0, f1, 1.5, 1 / kTs);
    return SimulateDiscrete(d.Ad, d.Bd, truth.C, truth.D, x0, u).col(0);
  };
  const Eigen::VectorXd u1 = LogChirp(1, 150, 1.5, 1 / kTs), u2 = LogChirp(20, 120, 1.5, 1 / kTs);
  ingest::LogSelection none;
  none.detrend = ingest::Detrend::kNone;  // the free response of x0 is not an offset
  const ingest::Log a =
      ingest::MakeLog("a", u1, run(1, 150, Eigen::Vector2d(0.01, -0.02)), kTs, none);
  const ingest::Log b =
      ingest::MakeLog("b", u2, run(20, 120, Eigen::Vector2d(-0.03, 0.0)), kTs, none);
  const IdentifyResult r = Identify({a, b}, IdentifyOptions());
  SCOPED_TRACE(r.summary.BriefReport());
  ASSERT_EQ(r.summary.estimation.size(), 2u);
  EXPECT_GE(r.summary.estimation[0].fit_percent, 99.9);
  EXPECT_GE(r.summary.estimation[1].fit_percent, 99.9);
  EXPECT_LT(WorstPoleError(r.model, truth), 1e-3);
  EXPECT_EQ(r.summary.refinement.x0.cols(), 2);
  const ingest::Log c = ingest::MakeLog("slow.csv", u1, u1, 2 * kTs);
  try {
    Identify({a, c}, IdentifyOptions());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("slow.csv: sample time"), std::string::npos) << e.what();
  }
}

// ---- The feedthrough decided by the data (issue 18) ----

// The robot arm's output is an acceleration: it responds to the torque within a sample. Without
// --fit-d the score test at the D = 0 fit finds the feedthrough and the model meets the floor
// that the forced --fit-d meets (strictly proper it stays far below, README).
TEST(IdentifyRealData, RobotArmFeedthroughDecidedByTheData) {
  VSDS_REQUIRE_SHARED();
  const IdentifyResult r = RunRealCase({"robot_arm.dat", 512, 4, 20, false, 96.4});
  const FeedthroughDecision& f = r.summary.feedthrough;
  EXPECT_TRUE(f.tested);
  EXPECT_TRUE(f.fitted);
  EXPECT_GT(f.score_statistic, f.threshold);
  EXPECT_NE(r.model.D(0, 0), 0.0);
  EXPECT_GT(r.summary.estimation_percent, f.estimation_percent_without_d);
}

// A drive (plunge, continuous, D = 0) with 30 dB white sensor noise: the statistic is χ²(1)
// distributed, so D stays 0 (at the 99.9 % threshold, in all but one fit of a thousand); the
// report says so. The seed is fixed, so the test is deterministic.
TEST(IdentifyFeedthrough, DriveWithoutFeedthroughKeepsDZero) {
  const IdentifyResult r =
      Identify({NoisyPlungeChirp("plunge", 1, 150, 2.0, 10000, 7)}, IdentifyOptions());
  SCOPED_TRACE(r.summary.BriefReport());
  const FeedthroughDecision& f = r.summary.feedthrough;
  EXPECT_TRUE(f.tested);
  EXPECT_FALSE(f.fitted);
  EXPECT_LT(f.score_statistic, f.threshold);
  EXPECT_EQ(r.model.D(0, 0), 0.0);
  EXPECT_NE(r.summary.BriefReport().find("feedthrough: D = 0 (score test"), std::string::npos);
}

// A discrete order-2 system with D = 0.5 (modes 0.8 ± 0.3j), white input, 5 % output noise: the
// score test fits D, and the estimate agrees with the truth (independent check: the simulated
// system) within 4 of its standard deviations from the covariance; --no-fit-d forces D = 0.
TEST(IdentifyFeedthrough, DiscreteSystemWithFeedthroughGetsIt) {
  StateSpaceModel truth;
  truth.time_domain = TimeDomain::kDiscrete;
  truth.sample_time_s = 1.0;
  truth.A = (Eigen::MatrixXd(2, 2) << 0.8, 0.3, -0.3, 0.8).finished();
  truth.B = (Eigen::MatrixXd(2, 1) << 1.0, 0.5).finished();
  truth.C = (Eigen::MatrixXd(1, 2) << 1.0, -0.4).finished();
  truth.D = (Eigen::MatrixXd(1, 1) << 0.5).finished();
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(2000, 1);
  for (Eigen::Index k = 0; k < u.rows(); ++k) u(k, 0) = g(rng);
  Eigen::VectorXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(2), u).col(0);
  const double sigma = 0.05 * std::sqrt((y.array() - y.mean()).square().mean());
  for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
  const ingest::Log log = ingest::MakeLog("with_d", u.col(0), y, 1.0);
  IdentifyOptions o;
  o.order = 2;
  o.time_domain = TimeDomain::kDiscrete;
  const IdentifyResult r = Identify({log}, o);
  SCOPED_TRACE(r.summary.FullReport());
  const FeedthroughDecision& f = r.summary.feedthrough;
  EXPECT_TRUE(f.tested);
  EXPECT_TRUE(f.fitted);
  EXPECT_GT(f.score_statistic, f.threshold);
  ASSERT_TRUE(r.summary.refinement.covariance_ok);
  const int kD = 2 * o.order;  // θ = [structure | D] (model_structure.h)
  const double d_std = std::sqrt(r.summary.refinement.theta_covariance(kD, kD));
  EXPECT_NEAR(r.model.D(0, 0), 0.5, 4 * d_std);
  EXPECT_LT(d_std, 0.05);
  o.test_feedthrough = false;
  const IdentifyResult forced = Identify({log}, o);
  EXPECT_EQ(forced.model.D(0, 0), 0.0);
  EXPECT_FALSE(forced.summary.feedthrough.tested);
  EXPECT_EQ(forced.summary.feedthrough.mode, "forced D = 0 (--no-fit-d)");
  EXPECT_LT(forced.summary.estimation_percent, r.summary.estimation_percent);
}

// Issue 19: the text reports printed unbounded figures with %f: a diverged fit of -1e300 % came out
// as 301 digits (cut at the formatting buffer's 63rd). Now every figure is short.
TEST(IdentifyReport, HugeFiguresPrintShort) {
  IdentifySummary s;
  s.run = true;
  s.order = 2;
  s.estimation_percent = -1e300;
  s.subspace_estimation_percent = -3e250;
  s.total_seconds = 1e12;
  OrderCandidate c;
  c.order = 2;
  c.estimation_percent = -1e300;
  c.validation_percent = -1e299;
  c.aic = 1e305;
  s.order_candidates.push_back(c);
  for (const std::string& report : {s.BriefReport(), s.FullReport()}) {
    SCOPED_TRACE(report);
    EXPECT_NE(report.find("-1e+300 %"), std::string::npos);
    EXPECT_NE(report.find("-3e+250 %"), std::string::npos);
    size_t digits = 0, longest = 0;
    for (char ch : report) {
      digits = std::isdigit(static_cast<unsigned char>(ch)) ? digits + 1 : 0;
      longest = std::max(longest, digits);
    }
    EXPECT_LE(longest, 17u);  // a double's round-trip digits at most
  }
  EXPECT_NE(s.FullReport().find("1e+305"), std::string::npos);
}

// The one rule of both paths for the starts refined fully (pipeline.h FullRefinementStarts): the
// ranked starts in order, at most max_starts, none whose converged short refinement ends at the
// cost of one already chosen within kSameOptimumRelativeCost (1e-8): a difference 100x below it
// is one optimum, 100x above it two. An unconverged short refinement repeats nothing.
TEST(IdentifyStartChoice, OneRuleForTheStartsRefinedFully) {
  std::vector<StartCandidate> starts(4);
  const double same = 5.0 * (1 + 1e-10), other = 5.0 * (1 + 1e-6);
  const std::vector<double> costs = {5.0, same, 7.0, other};
  for (size_t i = 0; i < starts.size(); ++i) starts[i].refined_cost = costs[i];
  const std::vector<int> ranked = {0, 1, 3, 2};
  const std::vector<bool> all(4, true);
  EXPECT_EQ(FullRefinementStarts(ranked, all, 2, starts), (std::vector<int>{0, 3}));
  EXPECT_EQ(FullRefinementStarts(ranked, all, 3, starts), (std::vector<int>{0, 3, 2}));
  EXPECT_EQ(FullRefinementStarts(ranked, all, 1, starts), (std::vector<int>{0}));
  const std::vector<bool> second_unconverged = {true, false, true, true};
  EXPECT_EQ(FullRefinementStarts(ranked, second_unconverged, 2, starts), (std::vector<int>{0, 1}));
}

// The one comparison of the fully refined starts (pipeline.h RefineChosenStarts): a failed full
// refinement is that start's failure and the other start is taken; the least criterion wins and
// is recorded per start; the winner's refinement fields are the summary's; every start failing is
// the last failure's ComputationError; a lone start needs no criterion (NaN).
TEST(IdentifyStartChoice, AFailedFullRefinementIsThatStartsFailure) {
  IdentifySummary sum;
  sum.starts.resize(3);
  for (int i = 0; i < 3; ++i) sum.starts[i].label = "start " + std::to_string(i);
  const auto refine = [](int k, IdentifySummary* trial) {
    if (k == 0) throw ComputationError("diverged");
    trial->refinement.final_cost = 10.0 * k;
    return std::pair<int, double>{k, k == 1 ? -1.0 : -2.0};
  };
  IdentifySummary a = sum;
  EXPECT_EQ(RefineChosenStarts<int>({0, 1, 2}, refine, &a), 2);
  EXPECT_EQ(a.starts[0].failure, "diverged");
  EXPECT_EQ(a.starts[1].full_criterion, -1.0);
  EXPECT_EQ(a.starts[2].full_criterion, -2.0);
  EXPECT_TRUE(a.starts[2].selected);
  EXPECT_FALSE(a.starts[1].selected);
  EXPECT_EQ(a.winning_start, "start 2");
  EXPECT_EQ(a.refinement.final_cost, 20.0);

  IdentifySummary b = sum;
  const auto fail = [](int k, IdentifySummary*) -> std::pair<int, double> {
    throw ComputationError("diverged " + std::to_string(k));
  };
  try {
    RefineChosenStarts<int>({0, 2}, fail, &b);
    ADD_FAILURE() << "every start failed, no ComputationError";
  } catch (const ComputationError& e) {
    EXPECT_EQ(std::string(e.what()), "diverged 2");
  }

  IdentifySummary c = sum;
  const auto lone = [](int k, IdentifySummary*) {
    return std::pair<int, double>{k, std::numeric_limits<double>::quiet_NaN()};
  };
  EXPECT_EQ(RefineChosenStarts<int>({1}, lone, &c), 1);
  EXPECT_TRUE(std::isnan(c.starts[1].full_criterion));
  EXPECT_EQ(c.winning_start, "start 1");
}

// The excited band of several inputs spans all of them (pipeline.h InputsExcitedBand): MIMO used
// only the first input's band for its decimation, so a second input excited above it was outside
// the band. Two sines, 0.05 Hz and 0.2 Hz at 1 s sampling: the band holds both, the first
// input's alone does not reach 0.2 Hz.
TEST(IdentifyExcitation, TheBandOfSeveralInputsHoldsEveryInputsPower) {
  constexpr int kN = 4096;
  Eigen::MatrixXd u(kN, 2);
  for (int k = 0; k < kN; ++k) {
    u(k, 0) = std::sin(2 * M_PI * 0.05 * k);
    u(k, 1) = std::sin(2 * M_PI * 0.2 * k);
  }
  const ExcitedBand both = InputsExcitedBand(u, 1.0);
  const ExcitedBand first = InputsExcitedBand(u.col(0), 1.0);
  EXPECT_LE(both.lo_hz, 0.05);
  EXPECT_GE(both.hi_hz, 0.2);
  EXPECT_LT(first.hi_hz, 0.2);
  EXPECT_EQ(both.lo_hz, first.lo_hz);
}

// The excitation warning of both paths (pipeline.h ExcitationWarning): a pole more than an octave
// above the band's top (or below its bottom) is named; one within an octave is not. A continuous
// first-order pole at s = -2π rad/s is at 1 Hz.
TEST(IdentifyExcitation, APoleAnOctaveOutsideTheBandIsNamed) {
  StateSpaceModel m;
  m.time_domain = TimeDomain::kContinuous;
  m.A = Eigen::MatrixXd::Constant(1, 1, -2 * M_PI);
  m.B = Eigen::MatrixXd::Ones(1, 2);
  m.C = Eigen::MatrixXd::Ones(1, 1);
  m.D = Eigen::MatrixXd::Zero(1, 2);
  const std::string outside = ExcitationWarning(m, {0.1, 0.3}, 2);
  EXPECT_NE(outside.find("the inputs excite 0.1-0.3 Hz"), std::string::npos) << outside;
  EXPECT_NE(outside.find("pole at 1 Hz"), std::string::npos) << outside;
  EXPECT_EQ(ExcitationWarning(m, {0.1, 0.6}, 2), "");
  EXPECT_EQ(ExcitationWarning(m, {2.5, 5.0}, 1).rfind("excitation: the input excites", 0), 0u);
}

}  // namespace
}  // namespace vsds::identify
