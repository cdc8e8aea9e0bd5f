#include "runtime/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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

// The streamed figures of a run far longer than the analysis window: the tail stays at its
// capacity, the ring's wrap keeps the samples in order, and every figure equals a direct two-pass
// computation on whole columns (the tracking over all samples after skip_s, the frequency and
// phases over the last max_analysis_s). Welford's update and the two-pass sums differ only by
// rounding: 1e-12 relative covers 1e6 samples many times over.
TEST(Metrics, StreamedFiguresOfALongRunEqualTheTwoPassOnesInABoundedTail) {
  constexpr double kRoundingRelTol = 1e-12;
  MetricsOptions o;
  o.skip_s = 1.0;
  o.max_analysis_s = 20;     // 40000 samples at 2 kHz
  const size_t n = 1000003;  // 500 s, 25 windows: the ring wraps many times
  const size_t capacity = StreamingFigures::TailCapacity(n, kRate, o);
  ASSERT_EQ(capacity, 40002u);
  StreamingFigures f;
  f.Reset(capacity, o.skip_s);
  std::vector<double> t(n), x(n), measured(n), target(n);
  for (size_t i = 0; i < n; ++i) {
    t[i] = double(i) / kRate;
    const double w = 2 * M_PI * 2.3;
    x[i] = 0.01 * std::cos(w * t[i]) + 1e-5 * t[i];  // a slow drift: the mean moves
    target[i] = 50 * x[i] + 3.0;
    measured[i] = target[i] + 0.2 * std::sin(2 * M_PI * 41 * t[i] + 0.3) + 0.01;
    TraceSample s;
    s.t_s = t[i];
    s.q[1] = x[i];
    s.measured[1] = measured[i];
    s.target[1] = target[i];
    f.Add(s);
  }
  EXPECT_EQ(f.samples(), n);
  EXPECT_EQ(f.tail_capacity(), capacity);
  EXPECT_EQ(f.tail_size(), capacity);
  const RunTrace tail = f.Tail(3);
  ASSERT_EQ(tail.size(), 3u);
  EXPECT_EQ(tail.t_s[0], t[n - 3]);
  EXPECT_EQ(tail.t_s[2], t[n - 1]);
  EXPECT_EQ(tail.q[1][1], x[n - 2]);
  const DofMetrics m = f.Dof(1, kRate, o);
  ASSERT_TRUE(m.valid);
  // Two-pass over every sample from t = skip_s on.
  const size_t first = size_t(o.skip_s * kRate);
  double mean_t = 0, se = 0, st = 0;
  for (size_t i = first; i < n; ++i) mean_t += target[i];
  mean_t /= double(n - first);
  for (size_t i = first; i < n; ++i) {
    se += (measured[i] - target[i]) * (measured[i] - target[i]);
    st += (target[i] - mean_t) * (target[i] - mean_t);
  }
  EXPECT_NEAR(m.tracking_rms, std::sqrt(se / double(n - first)), kRoundingRelTol * m.tracking_rms);
  EXPECT_NEAR(m.tracking_nrmse_percent, 100 * std::sqrt(se / st),
              kRoundingRelTol * m.tracking_nrmse_percent);
  // Closed form: 0.2 sin + 0.01 -> RMS sqrt(0.02 + 1e-4); the tone's own RMS 0.5/sqrt(2) and the
  // drift's (5e-3 over 499 s, a ramp: span/sqrt(12)) make the denominator.
  EXPECT_NEAR(m.tracking_rms, std::sqrt(0.02 + 1e-4), 1e-4);
  // The window: the last 40000 samples (a quarter would be 250000).
  const size_t begin = n - 40000;
  const double f0 = DominantFrequencyHz(x, begin, n, kRate, o.f_min_hz, o.f_max_hz);
  EXPECT_EQ(m.dominant_frequency_hz, f0);
  EXPECT_NEAR(f0, 2.3, kFrequencyRelTol * 2.3);
  EXPECT_EQ(m.phase_lag_deg, (PhaseAtFrequency(target, begin, n, kRate, f0) -
                              PhaseAtFrequency(measured, begin, n, kRate, f0)) *
                                 180 / M_PI);
  // DOF 0 got zeros: valid, nothing to track.
  EXPECT_EQ(f.Dof(0, kRate, o).tracking_rms, 0.0);
}

TEST(Metrics, TailCapacityIsTheRunWhenShorterThanTheWindow) {
  MetricsOptions o;
  EXPECT_EQ(StreamingFigures::TailCapacity(1000, kRate, o), 1000u);
  // A 24 h run at 10 kHz keeps 30 s + 2 samples, not 864 million.
  EXPECT_EQ(StreamingFigures::TailCapacity(864000001, 10000, o), 300002u);
  o.max_analysis_s = std::numeric_limits<double>::infinity();
  EXPECT_EQ(StreamingFigures::TailCapacity(77, kRate, o), 77u);
}

TEST(Metrics, TooShortIsNotValid) {
  std::vector<double> t(5, 0.0);
  EXPECT_FALSE(ComputeDofMetrics(t, t, t, t, kRate, MetricsOptions()).valid);
}

}  // namespace
}  // namespace vsds::runtime
