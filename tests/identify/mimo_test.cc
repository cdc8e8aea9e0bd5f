// MIMO identification: a known 2x2 system of order 4 identified back, the DDLC refinement from a
// perturbed start, the DaISy CD-player arm against Octave n4sid's validation fits, the model
// file's channel arrays, and the CLI with several --input/--output (and its bad-input errors).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "identify/identify.h"
#include "identify/internal/mimo_refine.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

// Noise-free data: the identified poles match the true ones to rounding of the subspace and
// refinement steps; 1e-6 relative leaves three orders of magnitude above what we observe
// (~1e-10) while catching any real error (a wrong Jacobian or basis stalls at ~1e-3).
constexpr double kNoiseFreePoleRelTol = 1e-6;
// Noise-free fit: issue 3's synthetic criterion.
constexpr double kNoiseFreeFitPercent = 99.9;
// Noise-free records simulated from rest, taken as generated: removing their means (MakeMimoLog's
// default, as MakeLog's) would make them inexact (a transient's mean is not the response to the
// input's mean) and the exact-recovery bounds above meaningless.
ingest::LogSelection AsGenerated() {
  ingest::LogSelection s;
  s.detrend = ingest::Detrend::kNone;
  return s;
}

// A 2-input 2-output discrete system of order 4 with two modes (z = 0.9 ± 0.3j, 0.7 ± 0.2j)
// coupled to both inputs and outputs.
StateSpaceModel TwoByTwo() {
  StateSpaceModel m;
  m.time_domain = TimeDomain::kDiscrete;
  m.sample_time_s = 1.0;
  m.A = (Eigen::MatrixXd(4, 4) << 0.9, 0.3, 0, 0,  //
         -0.3, 0.9, 0, 0,                          //
         0, 0, 0.7, 0.2,                           //
         0, 0, -0.2, 0.7)
            .finished();
  m.B = (Eigen::MatrixXd(4, 2) << 1, 0, 0.5, 1, 0, 1, 1, -0.5).finished();
  m.C = (Eigen::MatrixXd(2, 4) << 1, 0, 0.5, 0, 0, 0.7, 1, 0.3).finished();
  m.D = Eigen::MatrixXd::Zero(2, 2);
  return m;
}

Eigen::MatrixXd WhiteInputs(int samples, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(samples, channels);
  for (int i = 0; i < samples; ++i)
    for (int k = 0; k < channels; ++k) u(i, k) = g(rng);
  return u;
}

// TwoByTwo's output (from x0 = 0) for inputs u with white noise of std noise_std drawn by rng.
Eigen::MatrixXd NoisyTwoByTwoOutput(const Eigen::MatrixXd& u, double noise_std, std::mt19937* rng) {
  const StateSpaceModel truth = TwoByTwo();
  Eigen::MatrixXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(4), u);
  std::normal_distribution<double> g;
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] += noise_std * g(*rng);
  return y;
}

double WorstPoleError(const Eigen::VectorXcd& est, const Eigen::VectorXcd& truth) {
  double worst = 0;
  for (Eigen::Index i = 0; i < truth.size(); ++i) {
    double best = 1e300;
    for (Eigen::Index j = 0; j < est.size(); ++j)
      best = std::min(best, std::abs(est[j] - truth[i]));
    worst = std::max(worst, best / std::abs(truth[i]));
  }
  return worst;
}

// The in-memory MIMO log is preprocessed as the single-channel one is, channel by channel: the
// same samples and offsets as ingest::MakeLog for every (input, output) pair, with its defaults
// (the means removed) and with a selection (linear detrend, decimation). Before, MakeMimoLog
// took the signals as they were, and a SISO-against-MIMO comparison fed the two paths different
// samples (a 0.0015-point difference that looked like a convergence fault).
TEST(MimoLog, InMemoryChannelsArePreprocessedAsMakeLogDoes) {
  const Eigen::MatrixXd u = WhiteInputs(400, 2, 5).array() + 3.0;
  Eigen::MatrixXd y(400, 3);
  for (int k = 0; k < 400; ++k) {
    y.row(k) << 1.0 + 0.01 * k + u(k, 0), -2.0 + std::sin(0.1 * k), 0.5 * u(k, 1);
  }
  ingest::LogSelection decimated;
  decimated.detrend = ingest::Detrend::kLinear;
  decimated.decimation = 2;
  for (const ingest::LogSelection& sel : {ingest::LogSelection(), decimated}) {
    const MimoLog m = MakeMimoLog("mem", u, y, 0.01, sel);
    ASSERT_EQ(m.u.cols(), 2);
    ASSERT_EQ(m.y.cols(), 3);
    for (int j = 0; j < 3; ++j) {
      const ingest::Log l = ingest::MakeLog("mem", u.col(std::min(j, 1)), y.col(j), 0.01, sel);
      ASSERT_EQ(m.y.rows(), l.y.size());
      EXPECT_EQ(Eigen::VectorXd(m.y.col(j)), l.y);
      EXPECT_EQ(m.output_offsets[j], l.output_offset);
      if (j < 2) {
        EXPECT_EQ(Eigen::VectorXd(m.u.col(j)), l.u);
        EXPECT_EQ(m.input_offsets[j], l.input_offset);
      }
    }
    EXPECT_EQ(m.decimation, sel.decimation);
    EXPECT_EQ(m.detrend, sel.detrend);
  }
  EXPECT_NEAR(MakeMimoLog("mem", u, y, 0.01).y.col(1).mean(), 0.0, 1e-12);  // means removed
  EXPECT_THROW(MakeMimoLog("mem", u.topRows(10), y.topRows(10), 0.01), InputError);  // too short
}

TEST(IdentifyMimo, KnownTwoByTwoOrderFourIdentifiesBack) {
  const StateSpaceModel truth = TwoByTwo();
  const Eigen::MatrixXd u = WhiteInputs(800, 2, 1), uv = WhiteInputs(600, 2, 2);
  const Eigen::MatrixXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(4), u);
  const Eigen::MatrixXd yv =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(4), uv);
  IdentifyOptions o;
  o.order = 4;
  o.time_domain = TimeDomain::kDiscrete;
  const IdentifyResult r = IdentifyMimo({MakeMimoLog("est", u, y, 1.0, AsGenerated())}, o,
                                        {MakeMimoLog("val", uv, yv, 1.0, AsGenerated())});
  SCOPED_TRACE(r.summary.FullReport());
  ASSERT_EQ(r.model.num_inputs(), 2);
  ASSERT_EQ(r.model.num_outputs(), 2);
  EXPECT_LT(WorstPoleError(Poles(r.model), Poles(truth)), kNoiseFreePoleRelTol);
  ASSERT_EQ(r.summary.estimation_output_percent.size(), 2u);
  ASSERT_EQ(r.summary.validation_output_percent.size(), 2u);
  for (int j = 0; j < 2; ++j) {
    EXPECT_GE(r.summary.estimation_output_percent[j], kNoiseFreeFitPercent);
    EXPECT_GE(r.summary.validation_output_percent[j], kNoiseFreeFitPercent);
  }
  // The DC-gain matrix is the true one (G = C (I − A)⁻¹ B).
  const Eigen::MatrixXd G = DcGain(truth);
  EXPECT_LT((r.summary.dc_gain_matrix - G).norm() / G.norm(), kNoiseFreePoleRelTol);
  // Several starts were tried and one was refined fully.
  EXPECT_GE(r.summary.starts.size(), 3u);
  EXPECT_EQ(std::count_if(r.summary.starts.begin(), r.summary.starts.end(),
                          [](const StartCandidate& s) { return s.selected; }),
            1);
  // The model file block: one fit per output.
  EXPECT_EQ(ModelFit(r.model).at("estimation_percent").size(), 2u);
  EXPECT_EQ(ModelFit(r.model).at("validation_percent").size(), 2u);
}

// Continuous MIMO: the plunge and pitch drives of system.md side by side (2 inputs, 2 outputs,
// order 4), white inputs at 2 kHz, exact ZOH data, no noise: the continuous model comes back
// through the discrete fit and the inverse ZOH.
TEST(IdentifyMimo, ContinuousTwoDrivesIdentifyBack) {
  StateSpaceModel truth;
  truth.A = Eigen::MatrixXd::Zero(4, 4);
  truth.A.topLeftCorner(2, 2) << -8.791, 364, -273.8, -165.9;
  truth.A.bottomRightCorner(2, 2) << 18.67, -464, 429.1, -716.3;
  truth.B = Eigen::MatrixXd::Zero(4, 2);
  truth.B.col(0).head(2) << 45.5, 29.19;
  truth.B.col(1).tail(2) << 5823, 7501;
  truth.C = Eigen::MatrixXd::Zero(2, 4);
  truth.C.row(0).head(2) << 25.53, 3.903;
  truth.C.row(1).tail(2) << 0.4412, -0.0669;
  truth.D = Eigen::MatrixXd::Zero(2, 2);
  constexpr double kTs = 5e-4;
  const DiscretePair d = DiscretizeZoh(truth.A, truth.B, kTs);
  const Eigen::MatrixXd u = WhiteInputs(2000, 2, 21);
  const Eigen::MatrixXd y =
      SimulateDiscrete(d.Ad, d.Bd, truth.C, truth.D, Eigen::VectorXd::Zero(4), u);
  IdentifyOptions o;
  o.order = 4;
  const IdentifyResult r = IdentifyMimo({MakeMimoLog("drives", u, y, kTs, AsGenerated())}, o);
  SCOPED_TRACE(r.summary.FullReport());
  EXPECT_EQ(r.model.time_domain, TimeDomain::kContinuous);
  EXPECT_LT(WorstPoleError(Poles(r.model), Poles(truth)), kNoiseFreePoleRelTol);
  for (int j = 0; j < 2; ++j)
    EXPECT_GE(r.summary.estimation_output_percent[j], kNoiseFreeFitPercent);
  const Eigen::MatrixXd G = DcGain(truth);
  EXPECT_LT((DcGain(r.model) - G).norm() / G.norm(), kNoiseFreePoleRelTol);
}

// The refinement itself (exact Jacobians, DDLC basis, stability rejection): from a start 2 %
// off in every entry it must return to the true transfer function.
TEST(IdentifyMimo, DdlcRefinementRecoversFromPerturbedStart) {
  const StateSpaceModel truth = TwoByTwo();
  const Eigen::MatrixXd u = WhiteInputs(600, 2, 3);
  const Eigen::MatrixXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(4), u);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> d(-0.02, 0.02);
  auto perturb = [&](Eigen::MatrixXd m) {
    for (Eigen::Index i = 0; i < m.size(); ++i)
      m.data()[i] += d(rng) * std::max(1.0, std::abs(m.data()[i]));
    return m;
  };
  MimoStructure s;
  s.n = 4;
  s.m = 2;
  s.p = 2;
  const std::vector<MimoExperiment> ex{MimoExperiment(u, y)};
  RefineOptions ro;
  const MimoRefineResult r = RefineMimo(s, perturb(truth.A), perturb(truth.B), perturb(truth.C),
                                        truth.D, ex, Eigen::MatrixXd::Zero(4, 1), ro);
  SCOPED_TRACE(r.ceres_full_report);
  EXPECT_LT(r.final_cost, 1e-10 * r.initial_cost);
  StateSpaceModel est = truth;
  est.A = r.A;
  EXPECT_LT(WorstPoleError(Poles(est), Poles(truth)), kNoiseFreePoleRelTol);
  // The basis is orthonormal and orthogonal to the similarity directions: a similarity
  // transform of the result has (to first order) no component along it.
  const Eigen::VectorXd z = PackMimo(s, r.A, r.B, r.C, r.D);
  const Eigen::MatrixXd Q = SimilarityComplementBasis(s, z.data());
  EXPECT_EQ(Q.cols(), s.tangent_size());
  // The covariance's coordinates are those of the chart centred at the result (the last Jacobian
  // evaluation's): the same basis, bit for bit.
  EXPECT_EQ(r.tangent_basis, Q);
  EXPECT_LT((Q.transpose() * Q - Eigen::MatrixXd::Identity(Q.cols(), Q.cols())).norm(), 1e-10);
  const double eps = 1e-6;
  Eigen::MatrixXd T = Eigen::MatrixXd::Identity(4, 4);
  T(0, 2) += eps;
  T(3, 1) -= eps;
  const Eigen::MatrixXd Ti = T.inverse();
  const Eigen::VectorXd zt = PackMimo(s, T * r.A * Ti, T * r.B, r.C * Ti, r.D);
  // Second order in eps: ‖Qᵀ Δz‖ ~ eps² · ‖z‖.
  EXPECT_LT((Q.transpose() * (zt - z)).norm(), 100 * eps * eps * z.norm());
}

// The compressed residual blocks of long records (mimo_refine.cc MimoCost: [q; ρ] and [R; 0]
// from the normal matrix of [J r]) against the full N·p residuals Ceres sees otherwise, on a noisy
// 2x2 order-4 record with D fitted, from a start 2 % off: the same iterations, optimum, model and
// covariance. The two solves differ only in rounding (the normal matrix summed in another order,
// QR of R against Cholesky of JᵀJ, ~κ(J)²·ε ≈ 1e-12 on the cost here); the tolerances leave that
// margin, while a wrong q or ρ (a gradient or a cost off by any visible amount) ends elsewhere.
TEST(IdentifyMimo, CompressedResidualsRefineAsTheFullOnes) {
  const StateSpaceModel truth = TwoByTwo();
  const Eigen::MatrixXd u = WhiteInputs(3000, 2, 7);
  std::mt19937 rng(8);
  const Eigen::MatrixXd y = NoisyTwoByTwoOutput(u, 0.05, &rng);
  std::uniform_real_distribution<double> d(-0.02, 0.02);
  auto perturb = [&](Eigen::MatrixXd m) {
    for (Eigen::Index i = 0; i < m.size(); ++i)
      m.data()[i] += d(rng) * (1.0 + std::abs(m.data()[i]));
    return m;
  };
  MimoStructure s;
  s.n = 4;
  s.m = 2;
  s.p = 2;
  s.fit_d = true;
  const std::vector<MimoExperiment> ex{MimoExperiment(u, y)};
  const Eigen::MatrixXd A0 = perturb(truth.A), B0 = perturb(truth.B), C0 = perturb(truth.C);
  const Eigen::MatrixXd D0 = perturb(Eigen::MatrixXd::Zero(2, 2));
  RefineOptions ro;
  const Eigen::MatrixXd x0 = Eigen::MatrixXd::Zero(4, 1);
  const MimoRefineResult full = RefineMimo(s, A0, B0, C0, D0, ex, x0, ro, MimoResiduals::kFull);
  const MimoRefineResult comp =
      RefineMimo(s, A0, B0, C0, D0, ex, x0, ro, MimoResiduals::kCompressed);
  SCOPED_TRACE(full.ceres_full_report + "\n" + comp.ceres_full_report);
  ASSERT_TRUE(full.converged);
  ASSERT_TRUE(comp.converged);
  EXPECT_EQ(full.iterations, comp.iterations);
  EXPECT_NEAR(full.initial_cost, comp.initial_cost, 1e-12 * full.initial_cost);
  constexpr double kSameOptimum = 1e-9;  // relative, on the cost and the Markov parameters
  EXPECT_NEAR(full.final_cost, comp.final_cost, kSameOptimum * full.final_cost);
  Eigen::MatrixXd Af = Eigen::MatrixXd::Identity(4, 4), Ac = Af;
  EXPECT_LT((full.D - comp.D).norm(), 1e-6 * full.D.norm());
  for (int k = 0; k < 8; ++k) {
    const Eigen::MatrixXd mf = full.C * Af * full.B, mc = comp.C * Ac * comp.B;
    EXPECT_LT((mf - mc).norm(), 1e-6 * mf.norm()) << k;
    Af = Af * full.A;
    Ac = Ac * comp.A;
  }
  ASSERT_TRUE(full.covariance_ok);
  ASSERT_TRUE(comp.covariance_ok);
  // Both in the chart centred at each one's optimum (bases equal to the optimum's agreement).
  EXPECT_LT((full.tangent_covariance - comp.tangent_covariance).norm(),
            1e-4 * full.tangent_covariance.norm());
}

// ---- DaISy CD-player arm (../shared/data/benchmarks/README.md): 2 inputs, 2 outputs, column
// means removed over the record, estimate 1:1024, validate 1025:2048, s = 15, discrete, Ts = 1.
// Octave n4sid at order 4 validates at [64.2 77.9] %: meet or beat per output. ----
struct CdData {
  MimoLog est, val;
};
CdData LoadCdPlayer() {
  ingest::LogSelection sel;
  sel.sample_time_s = 1.0;
  sel.detrend = ingest::Detrend::kMean;  // whole-record means, as the README's baseline
  const MimoLog all =
      LoadMimoLog(testing::BenchmarkData("CD_player_arm.dat"), sel, {"1", "2"}, {"3", "4"});
  EXPECT_EQ(all.num_samples(), 2048);
  return {MakeMimoLog("cd[est]", all.u.topRows(1024), all.y.topRows(1024), 1.0),
          MakeMimoLog("cd[val]", all.u.bottomRows(1024), all.y.bottomRows(1024), 1.0)};
}

// The options of the CD-player tests: discrete, s = 15, the given order.
IdentifyOptions CdOptions(int order) {
  IdentifyOptions o;
  o.order = order;
  o.time_domain = TimeDomain::kDiscrete;
  o.subspace.block_rows = 15;
  return o;
}

TEST(IdentifyMimoRealData, CdPlayerArmOrderFourBeatsN4sid) {
  VSDS_REQUIRE_SHARED();
  const CdData d = LoadCdPlayer();
  const IdentifyOptions o = CdOptions(4);
  const IdentifyResult r = IdentifyMimo({d.est}, o, {d.val});
  SCOPED_TRACE(r.summary.FullReport());
  std::printf(
      "CD_player_arm order 4: estimation [%.2f %.2f] %%, validation [%.2f %.2f] %%, start %s\n",
      r.summary.estimation_output_percent[0], r.summary.estimation_output_percent[1],
      r.summary.validation_output_percent[0], r.summary.validation_output_percent[1],
      r.summary.winning_start.c_str());
  EXPECT_GE(r.summary.validation_output_percent[0], 64.2);
  EXPECT_GE(r.summary.validation_output_percent[1], 77.9);
  EXPECT_LT(SpectralRadius(r.model.A), 1.0);
  // The feedthrough decided by the data, as n4sid fits D: the score test finds it (χ²(4)).
  EXPECT_TRUE(r.summary.feedthrough.tested);
  EXPECT_EQ(r.summary.feedthrough.degrees_of_freedom, 4);
  EXPECT_TRUE(r.summary.feedthrough.fitted);
}

TEST(IdentifyMimoRealData, CdPlayerArmOrderEightIsStable) {
  VSDS_REQUIRE_SHARED();
  const CdData d = LoadCdPlayer();
  const IdentifyOptions o = CdOptions(8);
  const IdentifyResult r = IdentifyMimo({d.est}, o, {d.val});
  SCOPED_TRACE(r.summary.FullReport());
  std::printf(
      "CD_player_arm order 8: estimation [%.2f %.2f] %%, validation [%.2f %.2f] %%, start %s\n",
      r.summary.estimation_output_percent[0], r.summary.estimation_output_percent[1],
      r.summary.validation_output_percent[0], r.summary.validation_output_percent[1],
      r.summary.winning_start.c_str());
  EXPECT_LT(SpectralRadius(r.model.A), kMaxMimoPoleRadius);
  // Order 8 (SLICOT's choice for this record) validates at least as well as n4sid's order 4.
  EXPECT_GE(r.summary.validation_output_percent[0], 64.2);
  EXPECT_GE(r.summary.validation_output_percent[1], 77.9);
}

// ---- The scale-invariant cost (issue 18) ----

// The outputs of `y` with white noise of `relative` times each output's standard deviation.
Eigen::MatrixXd WithNoise(Eigen::MatrixXd y, double relative, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  for (Eigen::Index j = 0; j < y.cols(); ++j) {
    const double sd = std::sqrt((y.col(j).array() - y.col(j).mean()).square().mean());
    for (Eigen::Index i = 0; i < y.rows(); ++i) y(i, j) += relative * sd * g(rng);
  }
  return y;
}

// The known 2x2 system with 10 % output noise, identified once as it is and once with its second
// output in units 1000x smaller (values 1000x larger): the cost weights each output by its noise
// std, so both fits recover the true poles and fit every output within 1 point of each other
// (the issue's criterion), and the weights reported differ by the scale.
TEST(IdentifyMimoScale, OutputsDifferingThousandfoldFitAsTheScaleFreeCase) {
  const StateSpaceModel truth = TwoByTwo();
  const Eigen::MatrixXd u = WhiteInputs(2000, 2, 31), uv = WhiteInputs(1000, 2, 32);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(4);
  const Eigen::MatrixXd y =
      WithNoise(SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, zero, u), 0.1, 33);
  const Eigen::MatrixXd yv =
      WithNoise(SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, zero, uv), 0.1, 34);
  constexpr double kScale = 1000.0;
  Eigen::MatrixXd ys = y, yvs = yv;
  ys.col(1) *= kScale;
  yvs.col(1) *= kScale;
  IdentifyOptions o;
  o.order = 4;
  o.time_domain = TimeDomain::kDiscrete;
  const IdentifyResult plain =
      IdentifyMimo({MakeMimoLog("est", u, y, 1.0)}, o, {MakeMimoLog("val", uv, yv, 1.0)});
  const IdentifyResult scaled =
      IdentifyMimo({MakeMimoLog("est", u, ys, 1.0)}, o, {MakeMimoLog("val", uv, yvs, 1.0)});
  SCOPED_TRACE(plain.summary.FullReport() + "\n" + scaled.summary.FullReport());
  // 10 % noise on 2000 samples: the poles' standard deviations are ~0.3 % (the reports'); 2 %
  // is several of them while a model that ignores an output is off by far more.
  constexpr double kNoisyPoleRelTol = 0.02;
  EXPECT_LT(WorstPoleError(Poles(plain.model), Poles(truth)), kNoisyPoleRelTol);
  EXPECT_LT(WorstPoleError(Poles(scaled.model), Poles(truth)), kNoisyPoleRelTol);
  constexpr double kSameFitPoints = 1.0;  // the issue's criterion
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(scaled.summary.estimation_output_percent[j],
                plain.summary.estimation_output_percent[j], kSameFitPoints);
    EXPECT_NEAR(scaled.summary.validation_output_percent[j],
                plain.summary.validation_output_percent[j], kSameFitPoints);
  }
  // The noise std estimates are the injected ones (10 % of the output std; 20 % tolerance: the
  // RMS residual of a fitted model over 2000 samples) and carry the scale.
  ASSERT_EQ(scaled.summary.output_weights.size(), 2u);
  ASSERT_EQ(scaled.summary.output_noise_std.size(), 2u);
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(scaled.summary.output_noise_std[j] / scaled.summary.output_std[j], 0.1, 0.02);
  }
  EXPECT_NEAR(scaled.summary.output_weights[0] / scaled.summary.output_weights[1],
              kScale * plain.summary.output_weights[0] / plain.summary.output_weights[1],
              0.01 * kScale);
  // The DC-gain matrix comes back in each output's own units.
  const Eigen::MatrixXd G = DcGain(truth);
  EXPECT_NEAR(scaled.summary.dc_gain_matrix(1, 0) / kScale, G(1, 0), 0.05 * G.norm());
  // The report and the model file state the weights.
  EXPECT_NE(scaled.summary.BriefReport().find("output weights (1/noise std"), std::string::npos);
  EXPECT_EQ(ModelIdentification(scaled.model).at("output_weighting").at("weights").size(), 2u);
}

// The DaISy CD-player arm with its second output in units 1000x smaller: a least-squares cost
// in raw units would fit that output alone (its residual is 10^6 times heavier); the weighted
// cost still validates both outputs above n4sid's figures. (Not within 1 point of the unscaled
// record: the multi-start includes starts computed in the recorded units, which differ.)
TEST(IdentifyMimoRealData, CdPlayerArmScaledOutputStillBeatsN4sid) {
  VSDS_REQUIRE_SHARED();
  const CdData d = LoadCdPlayer();
  const IdentifyOptions o = CdOptions(4);
  constexpr double kScale = 1000.0;
  const auto scaled_log = [&](const MimoLog& l) {
    Eigen::MatrixXd y = l.y;
    y.col(1) *= kScale;
    return MakeMimoLog(l.source, l.u, y, 1.0);
  };
  const IdentifyResult r = IdentifyMimo({scaled_log(d.est)}, o, {scaled_log(d.val)});
  SCOPED_TRACE(r.summary.FullReport());
  std::printf("CD_player_arm order 4, output 2 x1000: validation [%.2f %.2f] %%\n",
              r.summary.validation_output_percent[0], r.summary.validation_output_percent[1]);
  EXPECT_GE(r.summary.validation_output_percent[0], 64.2);
  EXPECT_GE(r.summary.validation_output_percent[1], 77.9);
}

// ---- The model file: channel arrays for MIMO, the single objects for SISO ----
TEST(ModelFileChannels, MimoArraysRoundTripAndSisoUnchanged) {
  const std::string dir = testing::MakeTempDir("mimo_model");
  StateSpaceModel m = TwoByTwo();
  m.inputs = {{"u1", "V"}, {"u2", "V"}};
  m.outputs = {{"y1", "N"}, {"y2", "N*m"}};
  m.input = m.inputs[0];
  m.output = m.outputs[0];
  SaveModel(dir + "/m.json", m);
  const Json j = Json::parse(testing::ReadTextFile(dir + "/m.json"));
  ASSERT_TRUE(j["input"].is_array());
  EXPECT_EQ(j["output"][1]["unit"], "N*m");
  const StateSpaceModel back = LoadModel(dir + "/m.json");
  ASSERT_EQ(back.outputs.size(), 2u);
  EXPECT_EQ(back.outputs[1].name, "y2");
  EXPECT_EQ(back.input.name, "u1");
  // SISO: the object form of interfaces.md.
  StateSpaceModel siso;
  siso.A = Eigen::MatrixXd::Constant(1, 1, -1);
  siso.B = siso.C = Eigen::MatrixXd::Ones(1, 1);
  siso.D = Eigen::MatrixXd::Zero(1, 1);
  SaveModel(dir + "/s.json", siso);
  const Json js = Json::parse(testing::ReadTextFile(dir + "/s.json"));
  EXPECT_TRUE(js["input"].is_object());
  EXPECT_EQ(js["input"]["name"], "u");
  // A channel list that does not match B is an error naming the file and key.
  testing::WriteTextFile(dir + "/bad.json",
                         R"({"format": "vsds.model/1", "time_domain": "continuous",
    "input": [{"name": "a"}, {"name": "b"}], "A": [[-1]], "B": [[1]], "C": [[1]]})");
  try {
    LoadModel(dir + "/bad.json");
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("input channel list has 2 entries for 1 inputs"),
              std::string::npos)
        << e.what();
  }
}

// ---- CLI ----
std::string MimoCsv(unsigned seed) {
  const StateSpaceModel truth = TwoByTwo();
  const Eigen::MatrixXd u = WhiteInputs(500, 2, seed);
  const Eigen::MatrixXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(4), u);
  std::string s = "t,u1,u2,y1,y2\n";
  char buf[160];
  for (int i = 0; i < 500; ++i) {
    std::snprintf(buf, sizeof buf, "%d,%.17g,%.17g,%.17g,%.17g\n", i, u(i, 0), u(i, 1), y(i, 0),
                  y(i, 1));
    s += buf;
  }
  return s;
}

TEST(IdentifyMimoCli, SeveralInputsAndOutputs) {
  const std::string dir = testing::MakeTempDir("identify_mimo_cli");
  testing::WriteTextFile(dir + "/est.csv", MimoCsv(11));
  testing::WriteTextFile(dir + "/val.csv", MimoCsv(12));
  const std::string out = dir + "/m.json";
  const auto r = testing::RunVsds({"identify",
                                   "--log",
                                   dir + "/est.csv",
                                   "--validate",
                                   dir + "/val.csv",
                                   "--input",
                                   "u1",
                                   "--input",
                                   "u2",
                                   "--output",
                                   "y1",
                                   "--output",
                                   "y2",
                                   "--output-unit",
                                   "N",
                                   "--output-unit",
                                   "N*m",
                                   "--detrend",
                                   "none",
                                   "--time-domain",
                                   "discrete",
                                   "--order",
                                   "4",
                                   "--verbose",
                                   "--out",
                                   out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("2 inputs x 2 outputs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("fit per output"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("<- refined fully"), std::string::npos) << r.out;
  const StateSpaceModel m = LoadModel(out);
  EXPECT_EQ(m.num_inputs(), 2);
  EXPECT_EQ(m.num_outputs(), 2);
  ASSERT_EQ(m.outputs.size(), 2u);
  EXPECT_EQ(m.outputs[1].name, "y2");
  EXPECT_EQ(m.outputs[1].unit, "N*m");
  EXPECT_EQ(m.inputs[1].unit, "V");
  for (int j = 0; j < 2; ++j)
    EXPECT_GE(ModelFit(m).at("validation_percent")[j].get<double>(), kNoiseFreeFitPercent);
}

TEST(IdentifyMimoCli, BadChannelsAreInputErrors) {
  const std::string dir = testing::MakeTempDir("identify_mimo_cli");
  const std::string est = dir + "/est.csv";
  testing::WriteTextFile(est, MimoCsv(13));
  const auto base = [&](std::vector<std::string> extra) {
    std::vector<std::string> a{"identify", "--log", est,     "--time-domain", "discrete",
                               "--order",  "2",     "--out", dir + "/x.json"};
    a.insert(a.end(), extra.begin(), extra.end());
    return testing::RunVsds(a);
  };
  // An unknown second input column: the message names the file and the column.
  const auto unknown = base({"--input", "u1", "--input", "u3", "--output", "y1"});
  EXPECT_EQ(unknown.exit_status, 2) << unknown.err;
  EXPECT_NE(unknown.err.find("est.csv"), std::string::npos) << unknown.err;
  EXPECT_NE(unknown.err.find("u3"), std::string::npos) << unknown.err;
  // Units given neither once nor once per channel.
  const auto units = base({"--input", "u1", "--input", "u2", "--output", "y1", "--output", "y2",
                           "--input-unit", "V", "--input-unit", "A", "--input-unit", "V"});
  EXPECT_EQ(units.exit_status, 2) << units.err;
  EXPECT_NE(units.err.find("--input-unit: given 3 times for 2 inputs"), std::string::npos)
      << units.err;
  // A channel named twice.
  const auto twice = base({"--input", "u1", "--input", "u1", "--output", "y1"});
  EXPECT_EQ(twice.exit_status, 2) << twice.err;
  EXPECT_NE(twice.err.find("column 'u1' is named twice"), std::string::npos) << twice.err;
  // An input delay is SISO-only.
  const auto delay =
      base({"--input", "u1", "--input", "u2", "--output", "y1", "--input-delay", "2"});
  EXPECT_EQ(delay.exit_status, 2) << delay.err;
  EXPECT_NE(delay.err.find("input delay is supported for SISO models only"), std::string::npos)
      << delay.err;
  // A validation log without the second output.
  testing::WriteTextFile(dir + "/val.csv",
                         "t,u1,u2,y1\n0,1,2,3\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n"
                         "5,1,2,3\n6,1,2,3\n7,1,2,3\n8,1,2,3\n9,1,2,3\n10,1,2,3\n"
                         "11,1,2,3\n12,1,2,3\n13,1,2,3\n14,1,2,3\n15,1,2,3\n16,1,2,3\n");
  const auto val = base({"--input", "u1", "--input", "u2", "--output", "y1", "--output", "y2",
                         "--validate", dir + "/val.csv"});
  EXPECT_EQ(val.exit_status, 2) << val.err;
  EXPECT_NE(val.err.find("val.csv"), std::string::npos) << val.err;
  EXPECT_NE(val.err.find("y2"), std::string::npos) << val.err;
}

// The outlier report of both paths gives a glitch's time in the log's time, as the SISO path
// always did (the MIMO path used to count from the record's first sample). A 2x2 record whose
// time column starts at 100 s, outputs with white noise of std 0.01, and one glitch of +1 (100
// noise sigma) in y2 at sample 300: the only sample beyond the 6-sigma threshold (a Gaussian
// sample exceeds it with probability 2e-9, once in 10^6 records of this size).
TEST(IdentifyMimo, OutlierIsReportedInTheLogsTime) {
  const Eigen::MatrixXd u = WhiteInputs(500, 2, 21);
  std::mt19937 rng(22);
  constexpr double kNoiseStd = 0.01, kGlitch = 1.0, kStart = 100.0;
  constexpr int kGlitchSample = 300;
  Eigen::MatrixXd y = NoisyTwoByTwoOutput(u, kNoiseStd, &rng);
  y(kGlitchSample, 1) += kGlitch;
  std::string csv = "t,u1,u2,y1,y2\n";
  char buf[160];
  for (int i = 0; i < 500; ++i) {
    std::snprintf(buf, sizeof buf, "%.1f,%.17g,%.17g,%.17g,%.17g\n", kStart + i, u(i, 0), u(i, 1),
                  y(i, 0), y(i, 1));
    csv += buf;
  }
  const std::string dir = testing::MakeTempDir("identify_mimo_outlier");
  testing::WriteTextFile(dir + "/est.csv", csv);
  ingest::LogSelection sel;
  sel.detrend = ingest::Detrend::kNone;
  const MimoLog log = LoadMimoLog(dir + "/est.csv", sel, {"u1", "u2"}, {"y1", "y2"});
  IdentifyOptions o;
  o.time_domain = TimeDomain::kDiscrete;
  o.order = 4;
  const IdentifyResult r = IdentifyMimo({log}, o);
  ASSERT_EQ(r.summary.outliers.count, 1);
  ASSERT_EQ(r.summary.outliers.samples.size(), 1u);
  EXPECT_EQ(r.summary.outliers.samples[0].index, kGlitchSample);
  // The time column's values are whole seconds: exact in double.
  EXPECT_EQ(r.summary.outliers.samples[0].time_s, kStart + kGlitchSample);
}

// The poles of a result, ordered by imaginary then real part (conjugate pairs side by side).
std::vector<PoleEstimate> SortedPoles(const IdentifyResult& r) {
  std::vector<PoleEstimate> p = r.summary.poles;
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.imag != b.imag ? a.imag < b.imag : a.real < b.real;
  });
  return p;
}

// SISO data through both paths: the SISO structure (companion form, reflection coefficients, or
// the continuous drive structure) and the MIMO one (full discrete A, B, C, D in DDLC
// coordinates) parameterize the same model set, so both refinements must end at the same
// output-error optimum, the SISO path's being the independent reference. Tolerances: the fit
// within 1e-3 points and every pole within 0.01 of its standard deviation (issue 18's
// criterion; both are reached to ~1e-9 points and ~1e-4 sigma, the refinements' function
// tolerance); the poles' and the DC gain's standard deviations, first-order invariant under a
// change of coordinates and computed through two independent sets of derivatives (jets of θ,
// and the unpacked DDLC tangent basis), within 0.1 % (a wrong derivative, a covariance in other
// coordinates than its derivatives or a missing σ² scale is off by factors).
void ExpectSameOptimum(const ingest::Log& log, IdentifyOptions o) {
  o.test_feedthrough = false;  // D as the options say in both (the MIMO path has no test)
  const IdentifyResult siso = Identify({log}, o);
  // The SISO record's samples as loaded (its preprocessing, e.g. the mean removed): MakeMimoLog
  // takes signals as they are.
  const IdentifyResult mimo = IdentifyMimo(
      {MakeMimoLog(log.source, Eigen::MatrixXd(log.u), Eigen::MatrixXd(log.y), log.sample_time_s)},
      o);
  SCOPED_TRACE(log.source + "\n" + siso.summary.BriefReport() + "\n" + mimo.summary.BriefReport());
  ASSERT_TRUE(siso.summary.refinement.covariance_ok);
  ASSERT_TRUE(mimo.summary.refinement.covariance_ok);
  EXPECT_TRUE(mimo.summary.refinement.converged) << mimo.summary.refinement.termination;
  constexpr double kFitPoints = 1e-3, kPoleSigmas = 0.01, kStdRelTol = 1e-3;
  EXPECT_NEAR(siso.summary.estimation_percent, mimo.summary.estimation_percent, kFitPoints);
  const std::vector<PoleEstimate> ps = SortedPoles(siso), pm = SortedPoles(mimo);
  ASSERT_EQ(ps.size(), pm.size());
  for (size_t i = 0; i < ps.size(); ++i) {
    EXPECT_NEAR(ps[i].real, pm[i].real, kPoleSigmas * ps[i].std_real) << i;
    EXPECT_NEAR(ps[i].imag, pm[i].imag, kPoleSigmas * std::max(ps[i].std_imag, ps[i].std_real))
        << i;
    EXPECT_NEAR(ps[i].std_real, pm[i].std_real, kStdRelTol * ps[i].std_real) << i;
  }
  EXPECT_NEAR(siso.summary.dc_gain, mimo.summary.dc_gain, kPoleSigmas * siso.summary.dc_gain_std);
  EXPECT_NEAR(siso.summary.dc_gain_std, mimo.summary.dc_gain_std,
              kStdRelTol * siso.summary.dc_gain_std);
}

// Discrete order 2 (z = 0.9 ± 0.2j), 2000 samples of white input, output noise of 5 % of the
// output's std. (This test once compared the MIMO path on the raw signals with the SISO path on
// MakeLog's record, whose means are removed: two data sets, whose optima are 0.0015 points of
// fit and 0.14 pole standard deviations apart; on the same samples the two paths agree.)
TEST(IdentifyBothPaths, SisoDataGiveTheSameModelAndStatisticsThroughEither) {
  StateSpaceModel truth;
  truth.time_domain = TimeDomain::kDiscrete;
  truth.sample_time_s = 1.0;
  truth.A = (Eigen::MatrixXd(2, 2) << 0.9, 0.2, -0.2, 0.9).finished();
  truth.B = (Eigen::MatrixXd(2, 1) << 1, 0.5).finished();
  truth.C = (Eigen::MatrixXd(1, 2) << 1, 0.3).finished();
  truth.D = Eigen::MatrixXd::Zero(1, 1);
  const Eigen::MatrixXd u = WhiteInputs(2000, 1, 31);
  Eigen::MatrixXd y =
      SimulateDiscrete(truth.A, truth.B, truth.C, truth.D, Eigen::VectorXd::Zero(2), u);
  const double noise = 0.05 * std::sqrt((y.array() - y.mean()).square().mean());
  std::mt19937 rng(32);
  std::normal_distribution<double> g;
  for (Eigen::Index i = 0; i < y.rows(); ++i) y(i, 0) += noise * g(rng);
  IdentifyOptions o;
  o.time_domain = TimeDomain::kDiscrete;
  o.order = 2;
  ExpectSameOptimum(ingest::MakeLog("siso", u.col(0), y.col(0), 1.0), o);
}

// Real SISO records through both paths: DaISy dryer (order 3) and robot arm (order 4 with D;
// the estimation parts of IdentifyRealData, discrete), and the SciPy-generated pitch chirp with
// the defaults (continuous: the SISO drive structure against the MIMO discrete fit mapped back
// by the inverse ZOH, the same model set).
TEST(IdentifyBothPaths, RealSisoRecordsReachTheSameOptimumThroughEither) {
  VSDS_REQUIRE_SHARED();
  const auto daisy = [](const char* file, int split) {
    ingest::LogSelection sel;
    sel.input = "1";
    sel.output = "2";
    sel.sample_time_s = 1.0;
    sel.detrend = ingest::Detrend::kNone;
    const ingest::Log all = ingest::LoadLog(testing::BenchmarkData(file), sel);
    return ingest::MakeLog(file, all.u.head(split), all.y.head(split), 1.0);
  };
  IdentifyOptions o;
  o.time_domain = TimeDomain::kDiscrete;
  o.order = 3;
  ExpectSameOptimum(daisy("dryer.dat", 500), o);
  o.order = 4;
  o.fit_d = true;
  ExpectSameOptimum(daisy("robot_arm.dat", 512), o);
  const std::string dir = testing::SourceDir() + "/data/logs/";
  ExpectSameOptimum(ingest::LoadLog(dir + "pitch_chirp_est.csv", ingest::LogSelection()),
                    IdentifyOptions());
}

}  // namespace
}  // namespace vsds::identify
