// Validation statistics against their defining properties: fit percent's definition, the 99 %
// correlation bands' false-alarm behaviour on white noise, detection of structure, the Welch
// estimate against a known system, and clipping detection.
#include "identify/validation.h"

#include <gtest/gtest.h>

#include <random>

#include "common/linear_systems.h"
#include "testing/drive_models.h"

namespace vsds::identify {
namespace {

TEST(Validation, FitPercentDefinition) {
  Eigen::VectorXd y(4), yhat(4);
  y << 1, 2, 3, 4;     // mean 2.5, ‖y − ȳ‖ = sqrt(5)
  yhat << 1, 2, 3, 5;  // ‖y − ŷ‖ = 1
  EXPECT_NEAR(FitPercent(y, yhat), 100.0 * (1.0 - 1.0 / std::sqrt(5.0)), 1e-12);
  EXPECT_DOUBLE_EQ(FitPercent(y, y), 100.0);
  EXPECT_TRUE(std::isnan(FitPercent(Eigen::VectorXd::Ones(4), y)));
}

TEST(Validation, WhiteNoisePassesAndStructureFails) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  // Over 200 independent white records the per-record pass rate of a 25-lag test at 99 % per lag
  // is about 0.99^25 = 78 %; require it to be between 60 and 95 % (binomial sd ~3 %).
  int passes = 0;
  for (int rep = 0; rep < 200; ++rep) {
    Eigen::VectorXd e(2000), u(2000);
    for (int k = 0; k < 2000; ++k) {
      e[k] = g(rng);
      u[k] = g(rng);
    }
    passes += ResidualWhitenessTest(e, 25).pass ? 1 : 0;
  }
  EXPECT_GT(passes, 120);
  EXPECT_LT(passes, 190);
  // An AR(1) residual with pole 0.5 fails clearly; a residual containing the input fails the
  // cross-correlation test.
  Eigen::VectorXd ar(5000), u(5000), e(5000);
  double prev = 0;
  for (int k = 0; k < 5000; ++k) {
    prev = 0.5 * prev + g(rng);
    ar[k] = prev;
    u[k] = g(rng);
  }
  for (int k = 0; k < 5000; ++k) e[k] = g(rng) + (k >= 3 ? 0.2 * u[k - 3] : 0.0);
  const CorrelationTest w = ResidualWhitenessTest(ar, 25);
  EXPECT_FALSE(w.pass);
  EXPECT_EQ(w.worst_lag, 1);
  EXPECT_NEAR(w.worst, 0.5, 0.05);
  const CorrelationTest x = InputResidualTest(u, e, 25);
  EXPECT_FALSE(x.pass);
  EXPECT_EQ(x.worst_lag, 3);
}

TEST(Validation, WelchMatchesKnownSystem) {
  const StateSpaceModel m = testing::SpecPlungeDrive();
  const double ts = 1e-3;
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(60000, 1);
  for (int k = 0; k < u.rows(); ++k) u(k, 0) = g(rng);
  const DiscretePair p = DiscretizeZoh(m.A, m.B, ts);
  const Eigen::VectorXd y =
      SimulateDiscrete(p.Ad, p.Bd, m.C, m.D, Eigen::VectorXd::Zero(2), u).col(0);
  const FrequencyComparison fc = CompareFrequencyResponse(u.col(0), y, ts, m, 20);
  // Noiseless white input: coherence ≈ 1 and the H1 estimate equals the ZOH response up to the
  // window's leakage on the resonance (a few %).
  EXPECT_LT(fc.median_relative_error, 0.03);
  EXPECT_GT(fc.points.front().coherence, 0.95);
  // White input excites the whole band up to Nyquist.
  EXPECT_GT(fc.excited_high_hz, 400.0);
}

TEST(Validation, ClippingDetection) {
  Eigen::VectorXd y(1000);
  for (int k = 0; k < 1000; ++k) y[k] = std::sin(0.05 * k);
  double frac = 0;
  EXPECT_FALSE(LooksClipped(y, &frac));
  const Eigen::VectorXd clipped = y.cwiseMin(0.8).cwiseMax(-0.8);
  EXPECT_TRUE(LooksClipped(clipped, &frac));
  EXPECT_GT(frac, 0.2);
}

// Excitation coverage against its definition: inputs made of equal-amplitude sinusoids with
// random phases, whose power per band is known exactly (amplitude²/2 each).
Eigen::MatrixXd Sinusoids(const std::vector<double>& freqs, int n, std::mt19937* rng) {
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(n, 1);
  for (double f : freqs) {
    const double ph = phase(*rng);
    for (int k = 0; k < n; ++k) u(k, 0) += std::sin(2 * M_PI * f * k + ph);
  }
  return u;
}

std::vector<double> Band(double lo, double hi, int count) {
  std::vector<double> f;
  for (int i = 0; i < count; ++i) f.push_back(lo + (hi - lo) * i / (count - 1));
  return f;
}

TEST(Validation, ExcitationCoverageDefinition) {
  std::mt19937 rng(3);
  const int n = 4096;
  const std::vector<double> band_a = Band(0.02, 0.05, 20), band_b = Band(0.2, 0.3, 20);
  const Eigen::MatrixXd est = Sinusoids(band_a, n, &rng);
  // Disjoint band: all of the validation power is uncovered (Hann leakage from band B into the
  // estimation band, 0.15 cycles/sample away, is below 1e-6 of it).
  const ExcitationCoverage off = CompareExcitation({est}, Sinusoids(band_b, 2000, &rng), 1.0);
  EXPECT_GT(off.uncovered_fraction, 0.999);
  EXPECT_NEAR(off.uncovered_low_hz, 0.2, 0.01);
  EXPECT_NEAR(off.uncovered_high_hz, 0.3, 0.01);
  EXPECT_FALSE(ExcitationCoverageWarning("v.csv", off, {"u"}).empty());
  // Same band, other phases: nothing uncovered, no warning.
  const ExcitationCoverage same = CompareExcitation({est}, Sinusoids(band_a, 2000, &rng), 1.0);
  EXPECT_LT(same.uncovered_fraction, 1e-3);
  EXPECT_TRUE(ExcitationCoverageWarning("v.csv", same, {"u"}).empty());
  // Half of the power in each: 0.5. Tolerance 0.05: band A's 20 tones are 0.8 bins apart in the
  // 512-sample segments, so their cross terms move each band's estimated power with the phases
  // (0.477 here; within 0.02 of 0.5 for the other draw order), plus the edge tones' leakage beyond
  // the estimation spectrum's own (a fraction of a bin). Drawn in sequence: the operands of + are
  // evaluated in an unspecified order (g++ and clang++ differ), which gave the two compilers
  // different phases.
  const Eigen::MatrixXd mixed_a = Sinusoids(band_a, 2000, &rng);
  const Eigen::MatrixXd mixed = mixed_a + Sinusoids(band_b, 2000, &rng);
  EXPECT_NEAR(CompareExcitation({est}, mixed, 1.0).uncovered_fraction, 0.5, 0.05);
  // Two estimation records, one per band, cover both; the segment follows the shortest record
  // (at least 4 half-overlapping segments: 512 samples of a 2000-sample record).
  const ExcitationCoverage both =
      CompareExcitation({est, Sinusoids(band_b, 3000, &rng)}, mixed, 1.0);
  EXPECT_LT(both.uncovered_fraction, 1e-3);
  EXPECT_EQ(both.segment_samples, 512);
  // MIMO: the worst input is reported.
  Eigen::MatrixXd est2(n, 2), val2(2000, 2);
  est2 << est, Sinusoids(band_b, n, &rng);
  val2 << Sinusoids(band_a, 2000, &rng), Sinusoids(band_a, 2000, &rng);
  const ExcitationCoverage mimo = CompareExcitation({est2}, val2, 1.0);
  EXPECT_EQ(mimo.input, 1);
  EXPECT_GT(mimo.uncovered_fraction, 0.999);
}

// The slow-pole warning against its definition: time constant vs 100 record lengths.
TEST(Validation, SlowPoleWarningAtOneHundredRecords) {
  StateSpaceModel c;
  c.A = (Eigen::MatrixXd(2, 2) << -1e-3, 0, 0, -50).finished();  // τ = 1000 s and 0.02 s
  c.B = Eigen::MatrixXd::Ones(2, 1);
  c.C = Eigen::MatrixXd::Ones(1, 2);
  c.D = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_NEAR(SlowestDecaySeconds(c), 1000.0, 1e-9);
  EXPECT_TRUE(SlowPoleWarning(c, 10.5, true).empty());  // 1000 s < 100 × 10.5 s
  EXPECT_NE(SlowPoleWarning(c, 9.9, true).find("integrating or unstable"),
            std::string::npos);  // > 990 s
  // Discrete: |z| = e^{-Ts/τ}; a pole on the unit circle never decays.
  StateSpaceModel d = c;
  d.time_domain = TimeDomain::kDiscrete;
  d.sample_time_s = 0.1;
  d.A = (Eigen::MatrixXd(2, 2) << std::exp(-0.1 / 250.0), 0, 0, 0.5).finished();
  EXPECT_NEAR(SlowestDecaySeconds(d), 250.0, 1e-9);
  EXPECT_FALSE(SlowPoleWarning(d, 2.0, true).empty());
  EXPECT_TRUE(SlowPoleWarning(d, 3.0, true).empty());
  d.A(0, 0) = 1.0;
  EXPECT_TRUE(std::isinf(SlowestDecaySeconds(d)));
  EXPECT_FALSE(SlowPoleWarning(d, 1e6, true).empty());
  // Unstable models allowed: a stable model gets no warning, an unstable one its growth.
  EXPECT_TRUE(SlowPoleWarning(d, 1e6, false).empty());
  d.A(0, 0) = std::exp(0.1 * 0.5);  // grows by e every 2 s
  const std::string w = SlowPoleWarning(d, 4.0, false);
  EXPECT_NE(w.find("unstable (a mode grows by e every 2 s, 7.39 times"), std::string::npos) << w;
}

}  // namespace
}  // namespace vsds::identify
