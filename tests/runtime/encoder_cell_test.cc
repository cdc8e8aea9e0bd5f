// The sub-count estimate of runtime/encoder_cell.h: the truncated-Gaussian mean against a direct
// numerical integration, its two limits (clamp, centre), the cell of each quantization convention,
// and the rule's behaviour on a ramp, at rest, and for a non-finite prediction.
#include "runtime/encoder_cell.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace vsds::runtime {
namespace {

// E[x | lo <= x <= hi] for x ~ N(mean, sigma^2) by Simpson's rule on 20000 intervals: the
// integrands are smooth on the cell, so the error is O(h^4) ~ 1e-16 of the cell (independent of
// the closed form under test, which uses erfc).
double NumericTruncatedMean(double lo, double hi, double mean, double sigma) {
  const int n = 20000;
  const double h = (hi - lo) / n;
  double num = 0, den = 0;
  for (int i = 0; i <= n; ++i) {
    const double x = lo + i * h;
    const double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    const double z = (x - mean) / sigma;
    const double p = std::exp(-0.5 * z * z);
    num += w * x * p;
    den += w * p;
  }
  return num / den;
}

TEST(EncoderCell, TruncatedMeanMatchesNumericalIntegration) {
  const double lo = 3.0, hi = 4.0;  // one count wide (counts as the unit)
  // Inside, at the edges, just outside and far outside (where exp(-z^2/2) still resolves in double
  // over the cell: 8 sigma); narrow and wide priors.
  for (double sigma : {0.02, 0.1, 0.2887, 1.0, 5.0}) {
    for (double mean : {3.5, 3.0, 4.0, 3.9, 2.8, 4.3}) {
      const double expected = NumericTruncatedMean(lo, hi, mean, sigma);
      // 1e-9 count: far below anything the loop can see (the observer's input resolution).
      EXPECT_NEAR(TruncatedNormalMean(lo, hi, mean, sigma), expected, 1e-9)
          << "mean " << mean << " sigma " << sigma;
    }
  }
  // Far outside: 12 sigma below. The numerical reference still has density there.
  EXPECT_NEAR(TruncatedNormalMean(lo, hi, 3.0 - 12 * 0.05, 0.05),
              NumericTruncatedMean(lo, hi, 3.0 - 12 * 0.05, 0.05), 1e-9);
}

TEST(EncoderCell, TruncatedMeanLimitsAreTheClampAndTheCentre) {
  EXPECT_EQ(TruncatedNormalMean(0, 1, 0.3, 0), 0.3);
  EXPECT_EQ(TruncatedNormalMean(0, 1, 1.7, 0), 1.0);
  EXPECT_EQ(TruncatedNormalMean(0, 1, -2, 0), 0.0);
  // sigma >> cell: uniform in the cell, mean at the centre (offset O(cell^2 (m - c) / sigma^2)).
  EXPECT_NEAR(TruncatedNormalMean(0, 1, 0.9, 1e3), 0.5, 1e-6);
  // Far away (1e6 sigma): taken at 20 sigma, within sigma / 20 of the near edge, in the cell.
  const double far = TruncatedNormalMean(0, 1, 1e4, 1e-2);
  EXPECT_LE(far, 1.0);
  EXPECT_GT(far, 1.0 - 1e-2 / 20 - 1e-12);
}

TEST(EncoderCell, FirstSampleIsTheCellCentreOfItsConvention) {
  const double res = 1e-3;
  EncoderCellEstimate floor_cell, round_cell;
  floor_cell.Configure(res, EncoderQuantization::kFloor, 1e4);
  round_cell.Configure(res, EncoderQuantization::kRound, 1e4);
  // count 7: floor means q in [7, 8) res, round means q in [6.5, 7.5) res.
  EXPECT_NEAR(floor_cell.Position(7, 0, 0), 7.5 * res, 1e-15);
  EXPECT_NEAR(round_cell.Position(7, 0, 0), 7.0 * res, 1e-15);
  EncoderCellEstimate negative;
  negative.Configure(res, EncoderQuantization::kFloor, 1e4);
  EXPECT_NEAR(negative.Position(-3, 0, 0), -2.5 * res, 1e-15);
}

// A constant-speed ramp with the observer's estimate exact: right after every count change the
// estimate is the truth (the crossed edge is known, the prediction is exact and trusted), and it
// never leaves the count's cell.
TEST(EncoderCell, RampIsFollowedExactlyAfterACountChangeAndNeverLeavesTheCell) {
  const double res = 1e-3, rate = 1e4, v = 0.05;  // 0.05 m/s: a count every 200 samples
  EncoderCellEstimate cell;
  cell.Configure(res, EncoderQuantization::kFloor, rate);
  double q_prev = 0.1234 * res;
  int64_t last = 0;
  int checked = 0, since_change = 1000;
  for (int k = 1; k < 5000; ++k) {
    const double q = q_prev + v / rate;
    const int64_t count = QuantizeToCount(q, res, EncoderQuantization::kFloor);
    const double est = cell.Position(count, q_prev, v);
    ASSERT_GE(est, count * res);
    ASSERT_LE(est, (count + 1) * res);
    since_change = count != last ? 0 : since_change + 1;
    if (k > 300 && since_change < 20) {
      // The first tenth of a cell after a change: sigma <= s_q / 100, while the crossed edge is
      // 34 sigma or more away: the estimate is the truth (to rounding).
      EXPECT_NEAR(est, q, 1e-12 * res) << k;
      ++checked;
    }
    last = count;
    q_prev = q;
  }
  EXPECT_GT(checked, 10);
}

// At rest in one cell (no count change) the estimate settles at the cell's centre, the unbiased
// value of a position uniform in it, wherever the observer started.
TEST(EncoderCell, AtRestTheEstimateSettlesAtTheCellCentre) {
  const double res = 2e-4;
  EncoderCellEstimate cell;
  cell.Configure(res, EncoderQuantization::kFloor, 1e4);
  double q = cell.Position(10, 0, 0);
  q = 10.05 * res;  // an observer that starts near the lower edge
  for (int k = 0; k < 400; ++k) q = cell.Position(10, q, 0);
  EXPECT_NEAR(q, 10.5 * res, 1e-6 * res);
  EXPECT_NEAR(cell.sigma(), res / std::sqrt(12.0), 1e-15);
}

TEST(EncoderCell, NonFinitePredictionGivesTheCellCentre) {
  EncoderCellEstimate cell;
  cell.Configure(1e-3, EncoderQuantization::kFloor, 1e4);
  cell.Position(4, 0, 0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NEAR(cell.Position(5, nan, 1.0), 5.5e-3, 1e-15);
  EXPECT_NEAR(cell.Position(5, 5.2e-3, std::numeric_limits<double>::infinity()), 5.5e-3, 1e-15);
}

TEST(EncoderCell, NamesParseBothWays) {
  EncoderInterpolation e = EncoderInterpolation::kNone;
  EXPECT_TRUE(StringToEncoderInterpolation("cell", &e));
  EXPECT_EQ(e, EncoderInterpolation::kCell);
  EXPECT_FALSE(StringToEncoderInterpolation("linear", &e));
  EncoderQuantization q = EncoderQuantization::kFloor;
  EXPECT_TRUE(StringToEncoderQuantization("round", &q));
  EXPECT_EQ(q, EncoderQuantization::kRound);
  EXPECT_EQ(QuantizeToCount(-0.25e-3, 1e-3, EncoderQuantization::kFloor), -1);
  EXPECT_EQ(QuantizeToCount(-0.25e-3, 1e-3, EncoderQuantization::kRound), 0);
}

}  // namespace
}  // namespace vsds::runtime
