// The feedthrough decided by the data (internal/feedthrough.h): the score statistic's null
// distribution and degrees of freedom, its robustness to coloured residuals, the χ² thresholds,
// and MIMO / MISO fits where D is or is not in the data.
#include "identify/internal/feedthrough.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/linear_systems.h"
#include "common/state_space.h"
#include "identify/identify.h"

namespace vsds::identify {
namespace {

// Gaussian samples, or an AR(1) sequence x_t = a x_{t-1} + e_t of them (a = 0: white).
Eigen::MatrixXd Gaussian(Eigen::Index rows, Eigen::Index cols, double a, std::mt19937* rng) {
  std::normal_distribution<double> g;
  Eigen::MatrixXd x(rows, cols);
  for (Eigen::Index k = 0; k < cols; ++k) {
    double prev = 0;
    for (Eigen::Index t = 0; t < rows; ++t) x(t, k) = prev = a * prev + g(*rng);
  }
  return x;
}

// One record of the score test under D = 0: `outputs` outputs, m inputs (AR(1) with coefficient
// a_u), residuals AR(1) with a_r made orthogonal to three fitted columns, as at an optimum.
FeedthroughRecord NullRecord(int samples, int outputs, int inputs, double a_u, double a_r,
                             std::mt19937* rng) {
  const Eigen::Index rows = static_cast<Eigen::Index>(samples) * outputs;
  FeedthroughRecord rec;
  rec.fitted = Gaussian(rows, 3, 0.0, rng);
  const Eigen::VectorXd e = Gaussian(rows, 1, a_r, rng).col(0);
  const Eigen::MatrixXd& X = rec.fitted;
  rec.residuals = e - X * (X.transpose() * X).ldlt().solve(X.transpose() * e);
  rec.d_columns = FeedthroughColumns(Gaussian(samples, inputs, a_u, rng), outputs);
  return rec;
}

// The χ² quantiles from tables (Abramowitz & Stegun 26.8): 99.9 % of χ²(1) is 10.828, of χ²(4)
// 18.467; Boost computes them to ~1e-15, the tables round to 5 digits.
TEST(FeedthroughThreshold, IsTheChiSquaredQuantile) {
  EXPECT_NEAR(FeedthroughThreshold(1), 10.828, 1e-3);
  EXPECT_NEAR(FeedthroughThreshold(4), 18.467, 1e-3);
}

// Under D = 0 with white residuals the statistic is χ²(p·m): over 1000 records of 2 outputs and
// 2 inputs (4 degrees) its mean is 4 (the mean of 1000 draws has standard deviation
// √(2·4/1000) = 0.089; 0.4 allows 4.5 of them), and the 99.9 % threshold is passed about once
// (5 or more times has probability 0.4 % for a Poisson(1) count).
TEST(FeedthroughScore, NullDistributionIsChiSquaredWithOneDegreePerElementOfD) {
  std::mt19937 rng(11);
  double sum = 0;
  int above = 0;
  constexpr int kRecords = 1000;
  for (int i = 0; i < kRecords; ++i) {
    const FeedthroughScore s =
        ScoreTestOfFeedthrough({NullRecord(400, 2, 2, 0.0, 0.0, &rng)}, 2, 0);
    ASSERT_EQ(s.degrees_of_freedom, 4);
    sum += s.statistic;
    above += s.statistic > FeedthroughThreshold(4);
  }
  EXPECT_NEAR(sum / kRecords, 4.0, 0.4);
  EXPECT_LE(above, 4);
}

// An output-error residual is coloured, and so is a chirp input: with both AR(1) at 0.9 the
// white-noise variance (0 lags) understates the score's variance about (1 + 0.81)/(1 − 0.81) =
// 9.5 times, and the test fires on records without a feedthrough with probability
// P(χ²(1) > 10.83 / 9.5) = 29 % (57 of 200; more than 33 is 3.7 standard deviations below that);
// the Bartlett long-run variance over 40 lags (several correlation times, 1/(1 − 0.9) = 10
// samples) keeps it rare.
TEST(FeedthroughScore, LongRunVarianceKeepsColouredResidualsFromFakingAFeedthrough) {
  std::mt19937 rng(5);
  int white_above = 0, long_run_above = 0;
  constexpr int kRecords = 200;
  for (int i = 0; i < kRecords; ++i) {
    const std::vector<FeedthroughRecord> rec = {NullRecord(2000, 1, 1, 0.9, 0.9, &rng)};
    white_above += ScoreTestOfFeedthrough(rec, 1, 0).statistic > FeedthroughThreshold(1);
    long_run_above += ScoreTestOfFeedthrough(rec, 1, 40).statistic > FeedthroughThreshold(1);
  }
  EXPECT_GT(white_above, 33);
  // Nominal 0.2 of 200; the Bartlett estimate's downward bias at 2000 samples raises it a little.
  EXPECT_LE(long_run_above, 4);
}

// An input that is zero, or a copy of another, excites no element of D of its own: the degrees
// of freedom count only what the inputs excite.
TEST(FeedthroughScore, DegreesOfFreedomCountOnlyExcitedElements) {
  std::mt19937 rng(3);
  FeedthroughRecord rec = NullRecord(300, 2, 3, 0.0, 0.0, &rng);
  EXPECT_EQ(ScoreTestOfFeedthrough({rec}, 2, 5).degrees_of_freedom, 6);
  Eigen::MatrixXd u = Gaussian(300, 3, 0.0, &rng);
  u.col(1).setZero();
  u.col(2) = u.col(0);
  rec.d_columns = FeedthroughColumns(u, 2);
  EXPECT_EQ(ScoreTestOfFeedthrough({rec}, 2, 5).degrees_of_freedom, 2);
  rec.d_columns.setZero();
  EXPECT_EQ(ScoreTestOfFeedthrough({rec}, 2, 5).degrees_of_freedom, 0);
}

// ---- MIMO and MISO fits ----

// A 2-input 2-output discrete system of order 2 (poles 0.8 ± 0.3j) with the given D.
StateSpaceModel Plant(const Eigen::MatrixXd& D) {
  StateSpaceModel m;
  m.time_domain = TimeDomain::kDiscrete;
  m.sample_time_s = 1.0;
  m.A = (Eigen::MatrixXd(2, 2) << 0.8, 0.3, -0.3, 0.8).finished();
  m.B = (Eigen::MatrixXd(2, 2) << 1, 0.5, 0, 1).finished();
  m.C = Eigen::MatrixXd(D.rows(), 2);
  m.C.row(0) << 1, 0.4;
  if (D.rows() > 1) m.C.row(1) << 0.2, 1;
  m.D = D;
  return m;
}

// The plant's response to white inputs plus white output noise of std `noise`.
MimoLog Record(const StateSpaceModel& m, int samples, double noise, unsigned seed,
               const std::string& label) {
  std::mt19937 rng(seed);
  const Eigen::MatrixXd u = Gaussian(samples, m.B.cols(), 0.0, &rng);
  Eigen::MatrixXd y(samples, m.C.rows());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  for (int t = 0; t < samples; ++t) {
    y.row(t) = (m.C * x + m.D * u.row(t).transpose()).transpose();
    x = m.A * x + m.B * u.row(t).transpose();
  }
  y += noise * Gaussian(samples, m.C.rows(), 0.0, &rng);
  return MakeMimoLog(label, u, y, 1.0);
}

IdentifyOptions Discrete(int order) {
  IdentifyOptions o;
  o.order = order;
  o.time_domain = TimeDomain::kDiscrete;
  return o;
}

// A feedthrough on one path of four: the test finds it, the model gets D, D's elements are
// recovered (the estimate's std at 2000 samples and noise 0.05 is ~0.001: 0.02 is 20 of them),
// and the model validates above the D = 0 fit. The statistic's variance is taken under D = 0
// (uncentred), so a D that dominates the residual inflates it too and the statistic saturates
// near N / (3 + lags) = 71 here whatever D's size: twice the threshold (18.5) is what it can show.
TEST(IdentifyMimoFeedthrough, TwoByTwoWithAFeedthroughGetsIt) {
  const Eigen::MatrixXd D = (Eigen::MatrixXd(2, 2) << 0, 0, 0.3, 0).finished();
  const MimoLog est = Record(Plant(D), 2000, 0.05, 1, "est");
  const MimoLog val = Record(Plant(D), 1000, 0.05, 2, "val");
  const IdentifyResult r = IdentifyMimo({est}, Discrete(2), {val});
  SCOPED_TRACE(r.summary.FullReport());
  const FeedthroughDecision& f = r.summary.feedthrough;
  EXPECT_EQ(f.mode, "score test");
  ASSERT_TRUE(f.tested);
  EXPECT_EQ(f.degrees_of_freedom, 4);
  EXPECT_GT(f.score_statistic, 2 * f.threshold);
  EXPECT_TRUE(f.fitted);
  EXPECT_LT((r.model.D - D).cwiseAbs().maxCoeff(), 0.02);
  IdentifyOptions no_d = Discrete(2);
  no_d.test_feedthrough = false;
  const IdentifyResult r0 = IdentifyMimo({est}, no_d, {val});
  EXPECT_FALSE(r0.summary.feedthrough.tested);
  EXPECT_GT(r.summary.validation_percent, r0.summary.validation_percent + 5.0);
}

// Without a feedthrough the D = 0 model stays (its statistic below the threshold), and the
// brief report says so with the evidence.
TEST(IdentifyMimoFeedthrough, TwoByTwoWithoutFeedthroughKeepsDZero) {
  const Eigen::MatrixXd D = Eigen::MatrixXd::Zero(2, 2);
  const MimoLog est = Record(Plant(D), 1000, 0.05, 3, "est");
  const IdentifyResult r = IdentifyMimo({est}, Discrete(2), {});
  SCOPED_TRACE(r.summary.FullReport());
  const FeedthroughDecision& f = r.summary.feedthrough;
  ASSERT_TRUE(f.tested);
  EXPECT_LT(f.score_statistic, f.threshold);
  EXPECT_FALSE(f.fitted);
  EXPECT_EQ(r.model.D.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NE(r.summary.BriefReport().find("feedthrough: D = 0 (score test"), std::string::npos);
}

// Two inputs, one output (MISO): the second input's feedthrough is found and fitted.
TEST(IdentifyMimoFeedthrough, MisoRecordGetsItsFeedthrough) {
  const Eigen::MatrixXd D = (Eigen::MatrixXd(1, 2) << 0, 0.5).finished();
  const MimoLog est = Record(Plant(D), 800, 0.05, 4, "est");
  const IdentifyResult r = IdentifyMimo({est}, Discrete(2), {});
  SCOPED_TRACE(r.summary.FullReport());
  ASSERT_TRUE(r.summary.feedthrough.tested);
  EXPECT_EQ(r.summary.feedthrough.degrees_of_freedom, 2);
  EXPECT_TRUE(r.summary.feedthrough.fitted);
  EXPECT_NEAR(r.model.D(0, 1), 0.5, 0.02);
}

}  // namespace
}  // namespace vsds::identify
