// Prediction-error identification (--noise-model innovations,
// identify/internal/prediction_error.h): a synthetic closed-loop plant with coloured noise, where
// output error is biased and prediction error is consistent, and the DaISy ball-and-beam record
// against Octave's n4sid.
#include "identify/internal/prediction_error.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <random>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/identify.h"
#include "identify/internal/model_structure.h"
#include "identify/malloc_count.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

// The true system, in innovations form (Ts = 1):
//   x⁺ = A x + B u + K e,  y = C x + e,  e white N(0, σ²), σ = 0.5,
// poles 0.8 ± 0.4j, under the proportional feedback u = r − 0.5·y with r white N(0, 1). The
// disturbance H(q) e = (1 + C (qI − A)⁻¹ K) e is coloured and, through the loop, correlated with
// u: output error (which models y − G u as white) is biased here, prediction error with the
// innovations model (the true model set) is not.
struct ClosedLoopRecord {
  Eigen::VectorXd u, y;
};
constexpr double kNoiseStd = 0.5;
const std::complex<double> kTruePole(0.8, 0.4);

ClosedLoopRecord SimulateClosedLoop(unsigned seed, int samples) {
  const Eigen::Matrix2d A = (Eigen::Matrix2d() << 1.6, -0.8, 1.0, 0.0).finished();
  const Eigen::Vector2d B(1.0, 0.0), K(0.9, 0.2);
  const Eigen::RowVector2d C(0.5, 0.3);
  constexpr double kFeedback = 0.5;
  std::mt19937 gen(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  ClosedLoopRecord rec{Eigen::VectorXd(samples), Eigen::VectorXd(samples)};
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  for (int k = 0; k < samples; ++k) {
    const double r = normal(gen);
    const double e = kNoiseStd * normal(gen);
    rec.y[k] = C.dot(x) + e;
    rec.u[k] = r - kFeedback * rec.y[k];
    x = A * x + B * rec.u[k] + K * e;
  }
  return rec;
}

// Distance of the model's upper pole to the true one.
double PoleError(const StateSpaceModel& m) {
  const Eigen::VectorXcd p = Poles(m);
  double best = 1e9;
  for (Eigen::Index i = 0; i < p.size(); ++i) best = std::min(best, std::abs(p[i] - kTruePole));
  return best;
}

TEST(IdentifyPredictionError, ClosedLoopColouredNoiseRecoversTheTruePolesWhereOutputErrorIsBiased) {
  const ClosedLoopRecord a = SimulateClosedLoop(1, 2000), b = SimulateClosedLoop(2, 2000);
  const ingest::Log est = ingest::MakeLog("closed_loop_est", a.u, a.y, 1.0);
  const ingest::Log val = ingest::MakeLog("closed_loop_val", b.u, b.y, 1.0);
  IdentifyOptions o;
  o.order = 2;
  o.time_domain = TimeDomain::kDiscrete;
  o.test_feedthrough = false;  // D = 0 in both fits: the true system has none
  const IdentifyResult oe = Identify({est}, o, {val});
  o.noise_model = NoiseModel::kInnovations;
  const IdentifyResult pe = Identify({est}, o, {val});
  SCOPED_TRACE(oe.summary.BriefReport() + pe.summary.BriefReport());
  ASSERT_TRUE(pe.summary.prediction.run);
  EXPECT_FALSE(oe.summary.prediction.run);
  const auto& f = pe.summary.prediction;
  EXPECT_TRUE(f.fit.converged);
  EXPECT_LT(f.fit.predictor_radius, 1.0);
  // Pole standard deviations of the prediction-error fit are ~0.002-0.004 on 2000 samples (its
  // covariance); 0.02 is 5 or more of them: the true pole is recovered. The output-error pole is
  // ~0.08 off (a bias, not noise: its own standard deviation is ~0.005): "visibly worse" is
  // stated as more than twice the tolerance and three times the prediction-error fit's error.
  const double pe_err = PoleError(pe.model), oe_err = PoleError(oe.model);
  EXPECT_LT(pe_err, 0.02);
  EXPECT_GT(oe_err, 0.04);
  EXPECT_GT(oe_err, 3.0 * pe_err);
  // The pole's own reported standard deviation covers the error (within 4 std).
  ASSERT_FALSE(pe.summary.poles.empty());
  const PoleEstimate& p = pe.summary.poles.front();
  const double sd = std::hypot(p.std_real, p.std_imag);
  ASSERT_TRUE(std::isfinite(sd));
  EXPECT_LT(pe_err, 4.0 * sd);
  // Innovations: the std of e (σ = 0.5; the sample std of 2000 draws varies by 1.6 %, 5 % is
  // three of those) and white (the residual test of the consistent model passes, while the
  // output-error residual, the coloured disturbance, fails it).
  EXPECT_NEAR(f.innovation_std, kNoiseStd, 0.05 * kNoiseStd);
  EXPECT_TRUE(f.whiteness.pass);
  EXPECT_FALSE(oe.summary.estimation.front().whiteness.pass);
  // The one-step-ahead fit of the innovations model is far above the simulation fits (the noise
  // model predicts the coloured part of the disturbance); both are reported.
  ASSERT_EQ(f.validation_one_step_percents.size(), 1u);
  EXPECT_GT(f.validation_one_step_percent, pe.summary.validation_percent + 10.0);
  EXPECT_NE(pe.summary.BriefReport().find("fit (one-step-ahead prediction)"), std::string::npos);
}

// The prediction-error refinement's sensitivity recursion runs in fixed buffers: its heap
// allocations do not grow with the record (it used to allocate temporaries at every sample of
// every evaluation: ~10^4 per evaluation on 500 samples). Two records of 400 and 4000 samples,
// the same start (the true model, its Kalman gain from the Riccati starts) and two iterations:
// the counts may differ by what does not scale with the samples (a different number of refused
// steps costs a few hundred allocations of Ceres' and Eigen's per evaluation at most), never by
// the 3600 extra samples times anything.
TEST(IdentifyPredictionError, AllocationsDoNotGrowWithTheRecord) {
  if (!kMallocsCounted) GTEST_SKIP() << "AddressSanitizer owns malloc: allocations are not counted";
  ModelStructure s;
  s.time_domain = TimeDomain::kDiscrete;
  s.order = 2;
  StateSpaceModel truth;
  truth.time_domain = TimeDomain::kDiscrete;
  truth.sample_time_s = 1.0;
  truth.A = (Eigen::Matrix2d() << 1.6, -0.8, 1.0, 0.0).finished();
  truth.B = Eigen::Vector2d(1.0, 0.0);
  truth.C = Eigen::RowVector2d(0.5, 0.3);
  truth.D = Eigen::MatrixXd::Zero(1, 1);
  bool stabilized = false;
  const Eigen::VectorXd theta0 = ParametersFromModel(&s, truth, &stabilized);
  RefineOptions ro;
  ro.max_iterations = 2;
  long counts[2];
  int iterations[2];
  const int lengths[2] = {400, 4000};
  for (int i = 0; i < 2; ++i) {
    const ClosedLoopRecord rec = SimulateClosedLoop(7, lengths[i]);
    const std::vector<SubspaceExperiment> ex{{&rec.u, &rec.y}};
    const long before = CountedMallocs();
    const PredictionErrorResult r = RefinePredictionError(s, theta0, ex, ro);
    counts[i] = CountedMallocs() - before;
    iterations[i] = r.iterations;
  }
  SCOPED_TRACE("allocations " + std::to_string(counts[0]) + " (400 samples, " +
               std::to_string(iterations[0]) + " it.) / " + std::to_string(counts[1]) +
               " (4000 samples, " + std::to_string(iterations[1]) + " it.)");
  EXPECT_GT(counts[0], 0);  // the counter sees the refinement's allocations at all
  EXPECT_LT(std::abs(counts[1] - counts[0]), 1000);
}

// The residual of the defining equation: with the identified (θ, K) the one-step prediction is the
// innovations recursion x̂⁺ = Ad x̂ + Bd u + K (y − C x̂), written out here on the model file's
// matrices (independent of the refinement's code), and its residual y − ŷ has the reported std.
TEST(IdentifyPredictionError, ReportedInnovationsFollowFromTheModelAndItsGain) {
  const ClosedLoopRecord a = SimulateClosedLoop(3, 1500);
  IdentifyOptions o;
  o.order = 2;
  o.time_domain = TimeDomain::kDiscrete;
  o.test_feedthrough = false;
  o.noise_model = NoiseModel::kInnovations;
  const ingest::Log log = ingest::MakeLog("cl", a.u, a.y, 1.0);  // means removed, as identified
  const IdentifyResult r = Identify({log}, o);
  const auto& f = r.summary.prediction;
  const Eigen::MatrixXd& A = r.model.A;
  const Eigen::VectorXd B = r.model.B.col(0), K = f.fit.K;
  const Eigen::RowVectorXd C = r.model.C.row(0);
  Eigen::VectorXd x = f.fit.x0.col(0);
  double sse = 0;
  for (Eigen::Index k = 0; k < log.y.size(); ++k) {
    const double e = log.y[k] - C.dot(x) - r.model.D(0, 0) * log.u[k];
    sse += e * e;
    x = A * x + B * log.u[k] + K * e;
  }
  // Same arithmetic in a different order: agreement to rounding (1e-9 relative).
  EXPECT_NEAR(std::sqrt(sse / static_cast<double>(log.y.size())), f.innovation_std,
              1e-9 * f.innovation_std);
  // The predictor matrix is stable and its radius is the reported one.
  Eigen::EigenSolver<Eigen::MatrixXd> es(A - K * C);
  EXPECT_NEAR(es.eigenvalues().cwiseAbs().maxCoeff(), f.fit.predictor_radius, 1e-12);
}

// The refinement's derivatives, checked independently: at the reported optimum the gradient of
// ½Σe² by central differences of the plain predictor recursion (PredictStructure, no
// sensitivities) vanishes in every θ and K direction, relative to its scale ‖e‖·‖∂e/∂p‖ (a wrong
// analytic Jacobian would have stopped Levenberg-Marquardt elsewhere). 1e-4: the solve stops at
// a relative cost change of 1e-10, i.e. relative gradients of order 1e-5; differences with steps
// of 1e-6 add ~1e-7. With D fitted and one sample of input delay, so those terms are checked too.
TEST(IdentifyPredictionError, GradientVanishesAtTheReportedOptimum) {
  const ClosedLoopRecord a = SimulateClosedLoop(4, 1500);
  const ingest::Log log = ingest::MakeLog("cl", a.u, a.y, 1.0);
  IdentifyOptions o;
  o.order = 2;
  o.time_domain = TimeDomain::kDiscrete;
  o.fit_d = true;
  o.input_delay_s = 1.0;
  o.noise_model = NoiseModel::kInnovations;
  const IdentifyResult r = Identify({log}, o);
  const auto& f = r.summary.prediction.fit;
  ASSERT_TRUE(f.converged) << f.termination;
  ModelStructure s;
  s.time_domain = TimeDomain::kDiscrete;
  s.order = 2;
  s.fit_d = true;
  s.delay_samples = 1;
  ASSERT_EQ(f.theta.size(), s.num_params());
  const Eigen::VectorXd x0 = f.x0.col(0);
  auto innovations = [&](const Eigen::VectorXd& th, const Eigen::VectorXd& K) {
    return Eigen::VectorXd(log.y - PredictStructure(s, th, K, x0, log.u, log.y));
  };
  const Eigen::VectorXd e = innovations(f.theta, f.K);
  EXPECT_NEAR(std::sqrt(e.squaredNorm() / e.size()), r.summary.prediction.innovation_std,
              1e-9 * r.summary.prediction.innovation_std);
  const int p = static_cast<int>(f.theta.size()), n = static_cast<int>(f.K.size());
  for (int k = 0; k < p + n; ++k) {
    Eigen::VectorXd tp = f.theta, tm = f.theta, kp = f.K, km = f.K;
    double& vp = k < p ? tp[k] : kp[k - p];
    double& vm = k < p ? tm[k] : km[k - p];
    const double h = 1e-6 * std::max(1.0, std::abs(vp));
    vp += h;
    vm -= h;
    const Eigen::VectorXd de = (innovations(tp, kp) - innovations(tm, km)) / (2 * h);
    EXPECT_LT(std::abs(e.dot(de)), 1e-4 * e.norm() * de.norm()) << "parameter " << k;
  }
}

// The Riccati start: the returned P solves the filter Riccati equation (its residual, relative to
// its terms, at rounding level: 1e-10 allows the conditioning of a marginal mode) and the gain
// makes the predictor stable, for a stable plant and for an unstable one (an unstable plant in
// closed loop, the ball and beam's case).
TEST(IdentifyPredictionError, KalmanGainSolvesTheFilterRiccatiEquation) {
  for (const double pole : {0.5, 1.05}) {
    const Eigen::Matrix3d Ad =
        (Eigen::Matrix3d() << pole, 0.3, 0.0, 0.0, 0.8, 0.4, 0.0, -0.4, 0.8).finished();
    const Eigen::RowVector3d C(1.0, 0.5, -0.2);
    const Eigen::Vector3d Bd(0.2, 1.0, 0.5);
    const Eigen::Matrix3d Q = 0.7 * Bd * Bd.transpose() + 1e-3 * Eigen::Matrix3d::Identity();
    const double r = 0.3;
    Eigen::MatrixXd P;
    const Eigen::VectorXd K = KalmanPredictorGain(Ad, C, Q, r, &P);
    ASSERT_EQ(K.size(), 3);
    const double s = C.dot(P * C.transpose()) + r;
    const Eigen::MatrixXd APC = Ad * P * C.transpose();
    const Eigen::MatrixXd res = Ad * P * Ad.transpose() - APC * APC.transpose() / s + Q - P;
    const double scale =
        (Ad * P * Ad.transpose()).norm() + (APC * APC.transpose()).norm() / s + Q.norm() + P.norm();
    EXPECT_LT(res.norm(), 1e-10 * scale) << "pole " << pole;
    EXPECT_LT((K - APC / s).norm(), 1e-12 * K.norm());
    Eigen::EigenSolver<Eigen::MatrixXd> es(Ad - K * C);
    EXPECT_LT(es.eigenvalues().cwiseAbs().maxCoeff(), 1.0) << "pole " << pole;
  }
}

// White measurement noise (data/logs/pitch_chirp_*.csv, simulated by SciPy with white sensor
// noise, a continuous model): the output-error model is already the innovations model with K = 0,
// so the prediction-error fit must stay there: a gain that hardly moves the prediction (|K·C| small
// beside the predictor's own dynamics), the same poles within a tenth of their standard
// deviation, and innovations no smaller than the output-error residual by more than 0.1 % (the
// gain can only fit a little of the white noise).
TEST(IdentifyPredictionError, WhiteNoiseKeepsTheOutputErrorModel) {
  const std::string dir = testing::SourceDir() + "/data/logs/";
  const ingest::Log est = ingest::LoadLog(dir + "pitch_chirp_est.csv", ingest::LogSelection());
  IdentifyOptions o;
  const IdentifyResult oe = Identify({est}, o);
  o.noise_model = NoiseModel::kInnovations;
  const IdentifyResult pe = Identify({est}, o);
  SCOPED_TRACE(pe.summary.BriefReport());
  ASSERT_TRUE(pe.summary.prediction.run);
  const auto& f = pe.summary.prediction;
  ASSERT_EQ(oe.summary.poles.size(), pe.summary.poles.size());
  for (size_t i = 0; i < pe.summary.poles.size(); ++i) {
    const PoleEstimate &a = oe.summary.poles[i], &b = pe.summary.poles[i];
    EXPECT_LT(std::hypot(a.real - b.real, a.imag - b.imag),
              0.1 * std::hypot(a.std_real, a.std_imag));
  }
  const double oe_rms = std::sqrt(2.0 * oe.summary.refinement.final_cost / est.num_samples());
  EXPECT_GT(f.innovation_std, 0.999 * oe_rms);
  EXPECT_LE(f.innovation_std, oe_rms * (1.0 + 1e-9));
  EXPECT_LT(f.fit.K.norm() * pe.model.C.norm(), 0.01);
  EXPECT_TRUE(f.whiteness.pass);
}

TEST(IdentifyPredictionError, OptionsThatCannotApplyAreRefused) {
  IdentifyOptions o;
  o.noise_model = NoiseModel::kInnovations;
  o.refine = false;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("--no-refine"), std::string::npos);
  o.refine = true;
  o.refinement.robust_loss = RobustLoss::kHuber;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("least squares"), std::string::npos);
  o.refinement.robust_loss = RobustLoss::kNone;
  EXPECT_TRUE(o.IsValid(&err));
  NoiseModel m = NoiseModel::kOutputError;
  EXPECT_TRUE(StringToNoiseModel("innovations", &m));
  EXPECT_EQ(m, NoiseModel::kInnovations);
  EXPECT_FALSE(StringToNoiseModel("armax", &m));
  // MIMO fits are output error so far: refused with the reason.
  const Eigen::MatrixXd u = Eigen::MatrixXd::Random(200, 2), y = Eigen::MatrixXd::Random(200, 2);
  o.time_domain = TimeDomain::kDiscrete;
  EXPECT_THROW(IdentifyMimo({MakeMimoLog("m", u, y, 1.0)}, o), InputError);
}

// DaISy ball and beam (96-004; an open-loop unstable plant measured in closed loop), prepared as
// tests/bench/peers/run_peers.py prepares it (whole-record means removed, 500/500 split, s = 15,
// --fit-d, --allow-unstable, discrete, Ts = 1): the innovations model's simulation fit on the
// validation part, the figure run_peers.py scores n4sid by, is at or above Octave n4sid's at
// orders 2, 3 and 4 (reports/benchmarks.md: 76.2, 54.3, 76.7 %; output error: 75.0, 73.6, 74.3).
TEST(IdentifyPredictionError, BallbeamValidatesAtOrAboveN4sid) {
  VSDS_REQUIRE_SHARED();
  ingest::LogSelection sel;
  sel.input = "1";
  sel.output = "2";
  sel.sample_time_s = 1.0;
  sel.detrend = ingest::Detrend::kMean;  // the whole record's means, as run_peers.py removes them
  const ingest::Log all = ingest::LoadLog(testing::BenchmarkData("ballbeam.dat"), sel);
  constexpr int kSplit = 500;
  ingest::LogSelection as_is;  // the parts keep the whole record's mean removal (--detrend none)
  as_is.detrend = ingest::Detrend::kNone;
  const ingest::Log est =
      ingest::MakeLog("ballbeam[est]", all.u.head(kSplit), all.y.head(kSplit), 1.0, as_is);
  const ingest::Log val = ingest::MakeLog("ballbeam[val]", all.u.tail(all.u.size() - kSplit),
                                          all.y.tail(all.y.size() - kSplit), 1.0, as_is);
  const struct {
    int order;
    double n4sid_validation_percent;
  } cases[] = {{2, 76.2}, {3, 54.3}, {4, 76.7}};
  for (const auto& c : cases) {
    IdentifyOptions o;
    o.order = c.order;
    o.time_domain = TimeDomain::kDiscrete;
    o.subspace.block_rows = 15;
    o.fit_d = true;
    o.allow_unstable = true;
    o.noise_model = NoiseModel::kInnovations;
    const IdentifyResult r = Identify({est}, o, {val});
    SCOPED_TRACE(r.summary.BriefReport());
    std::printf("ballbeam order %d innovations: validation %.2f %% (n4sid %.1f %%)\n", c.order,
                r.summary.validation_percent, c.n4sid_validation_percent);
    EXPECT_GE(r.summary.validation_percent, c.n4sid_validation_percent);
  }
}

}  // namespace
}  // namespace vsds::identify
