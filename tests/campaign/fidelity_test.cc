// The tracking NRMSE's split at a frequency (campaign::SplitAtFrequency) against closed forms.
#include "campaign/fidelity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace vsds::campaign {
namespace {

// A sum of a constant c, a 2 Hz sine of amplitude a and a 200 Hz one of amplitude b, sampled at
// 10 kHz over whole periods of both: the mean squares split exactly, c² + a²/2 below 20 Hz and
// b²/2 above (Parseval; each sine sits on one bin). 1e-12 relative: rounding of a 30 000-point
// transform.
TEST(SplitAtFrequency, SinesOnEitherSideOfTheBandSplitAsTheirPowers) {
  constexpr double kRate = 10000, kTol = 1e-12;
  const double a = 0.7, b = 0.3, c = -0.2;
  std::vector<double> e(30000);  // 3 s: 2^4 3 5^4, a fast length itself
  for (size_t k = 0; k < e.size(); ++k) {
    const double t = double(k) / kRate;
    e[k] = c + a * std::sin(2 * M_PI * 2 * t) + b * std::sin(2 * M_PI * 200 * t + 0.4);
  }
  const SpectralSplit s = SplitAtFrequency(e, kRate, 20.0);
  EXPECT_EQ(s.samples, e.size());
  EXPECT_NEAR(s.in_band_mean_square, c * c + a * a / 2, kTol);
  EXPECT_NEAR(s.above_mean_square, b * b / 2, kTol);
  // A band edge above both sines takes everything in; one below both leaves only DC.
  EXPECT_NEAR(SplitAtFrequency(e, kRate, 250.0).above_mean_square, 0.0, kTol);
  EXPECT_NEAR(SplitAtFrequency(e, kRate, 1.0).in_band_mean_square, c * c, kTol);
}

// A length with a large prime factor is cut to the largest 2^a 3^b 5^c below it, from the end
// (the steady part of a run): 30 011 (prime) -> 30 000, the first 11 samples left out.
TEST(SplitAtFrequency, UsesTheLastFastLengthOfSamples) {
  std::vector<double> e(30011, 1.0);
  for (size_t k = 0; k < 11; ++k) e[k] = 1e6;  // left out, or the mean square would show it
  const SpectralSplit s = SplitAtFrequency(e, 10000, 20.0);
  EXPECT_EQ(s.samples, 30000u);
  EXPECT_NEAR(s.in_band_mean_square, 1.0, 1e-12);
  EXPECT_NEAR(s.above_mean_square, 0.0, 1e-12);
  EXPECT_EQ(SplitAtFrequency({}, 10000, 20.0).samples, 0u);
}

}  // namespace
}  // namespace vsds::campaign
