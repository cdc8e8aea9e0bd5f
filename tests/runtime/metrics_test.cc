#include "runtime/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vsds::runtime {
namespace {

constexpr double kRate = 2000;
// The Hann-windowed DFT peak of a pure tone over ~10 cycles is found to well under 0.1 % of f;
// the phase of a tone at its exact frequency to 0.1 deg.
constexpr double kFrequencyRelTol = 1e-3;
constexpr double kPhaseTolDeg = 0.1;

std::vector<double> Tone(double f, double phase, double amp, size_t n) {
  std::vector<double> x(n);
  for (size_t i = 0; i < n; ++i)
    x[i] = amp * std::cos(2 * M_PI * f * double(i) / kRate + phase) + 0.3;
  return x;
}

TEST(Metrics, DominantFrequencyOfATone) {
  const auto x = Tone(2.37, 0.4, 1.0, 10000);
  EXPECT_NEAR(DominantFrequencyHz(x, 0, x.size(), kRate, 0.2, 50), 2.37, kFrequencyRelTol * 2.37);
}

TEST(Metrics, PhaseLagOfAShiftedForce) {
  // Ideal spring force leads the displacement by the damping; the measured force lags it by 3 deg.
  const size_t n = 40000;
  const double f = 2.5;
  std::vector<double> t(n), x(n), target(n), measured(n);
  const double c = 14, k = 50, w = 2 * M_PI * f;
  for (size_t i = 0; i < n; ++i) {
    t[i] = double(i) / kRate;
    x[i] = 0.01 * std::cos(w * t[i]);
    target[i] = k * x[i] - c * 0.01 * w * std::sin(w * t[i]);
    const double lead = std::atan2(c * w, k), amp = 0.01 * std::hypot(k, c * w);
    measured[i] =
        amp * std::cos(w * t[i] + lead - 3 * M_PI / 180) + 0.05 * std::sin(2 * M_PI * 37 * t[i]);
  }
  MetricsOptions o;
  o.skip_s = 0;
  const DofMetrics m = ComputeDofMetrics(t, x, measured, target, kRate, o);
  ASSERT_TRUE(m.valid);
  EXPECT_NEAR(m.dominant_frequency_hz, f, kFrequencyRelTol * f);
  EXPECT_NEAR(m.phase_lag_deg, 3.0, kPhaseTolDeg + 0.05);
  EXPECT_NEAR(m.displacement_to_force_phase_deg, -(std::atan2(c * w, k) * 180 / M_PI - 3), 0.2);
  EXPECT_NEAR(m.displacement_amplitude, 0.01, 1e-4);
  // Tracking: the error of a 3 deg shift of amplitude A is 2 A sin(1.5 deg)/sqrt(2) RMS, plus the
  // 37 Hz ripple 0.05/sqrt(2), independent.
  const double amp = 0.01 * std::hypot(k, c * w);
  const double e_shift = 2 * amp * std::sin(1.5 * M_PI / 180) / std::sqrt(2);
  const double expected_rms = std::hypot(e_shift, 0.05 / std::sqrt(2));
  EXPECT_NEAR(m.tracking_rms, expected_rms, 0.01 * expected_rms);
  EXPECT_NEAR(m.tracking_nrmse_percent, 100 * expected_rms / (amp / std::sqrt(2)), 0.1);
}

TEST(Metrics, TooShortIsNotValid) {
  std::vector<double> t(5, 0.0);
  EXPECT_FALSE(ComputeDofMetrics(t, t, t, t, kRate, MetricsOptions()).valid);
}

}  // namespace
}  // namespace vsds::runtime
