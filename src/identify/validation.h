#pragma once
// Validation of an identified model against data: simulation fit percent, residual tests with
// 99 % confidence bands, a Welch empirical frequency response next to the model's, and the
// excitation / clipping checks that tell a user when the data cannot support the model.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/linear_systems.h"

#include "common/state_space.h"

namespace vsds::identify {

// 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖) (interfaces.md). −inf-free: a constant y gives −100·‖y−ŷ‖ >
// ... guarded: returns NaN when ‖y − mean(y)‖ = 0.
using vsds::FitPercent;  // common/linear_systems.h

// Two-sided 99 % quantile of the standard normal distribution: the band of a correlation test.
constexpr double kNormalQuantile99 = 2.5758293035489004;

struct CorrelationTest {
  std::string name = "not run";
  int max_lag = 0;
  double band = 0.0;         // 99 % band of the normalized correlation
  double worst = 0.0;        // largest |normalized correlation| over the tested lags
  int worst_lag = 0;
  int lags_outside = 0;      // lags outside the band
  int lags_tested = 0;
  bool pass = false;         // no lag outside the band
  // The normalized correlation at each tested lag (for plots of the test).
  std::vector<int> lags;
  std::vector<double> values;
};

// Normalized autocorrelation of the residual at lags 1..max_lag against ±z₀.₉₉₅/√N (whiteness).
CorrelationTest ResidualWhitenessTest(const Eigen::VectorXd& e, int max_lag);
// Normalized input-residual cross-correlation at lags −max_lag..max_lag against the 99 % band
// z₀.₉₉₅·√(Σ_k ρ_e(k) ρ_u(k) / N) (the variance of the cross-correlation of independent series,
// which accounts for a colored input and residual).
CorrelationTest InputResidualTest(const Eigen::VectorXd& u, const Eigen::VectorXd& e, int max_lag);

struct FrequencyPoint {
  double frequency_hz = 0;
  double empirical_magnitude = 0, empirical_phase_deg = 0, coherence = 0;
  double model_magnitude = 0, model_phase_deg = 0;
};

struct FrequencyComparison {
  std::vector<FrequencyPoint> points;  // log-spaced over the excited band
  int segment_samples = 0, segments = 0;
  // Band holding 99 % of the input power (0.5 % and 99.5 % of the cumulative input spectrum).
  double excited_low_hz = 0, excited_high_hz = 0;
  // Median of |G_emp − G_model| / |G_model| over points with coherence ≥ 0.9 (NaN when none).
  double median_relative_error = 0;
};

// Welch estimate (Hann window, 50 % overlap, H1 = P_yu / P_uu) compared with the model's
// response; a continuous model is compared through its ZOH equivalent at Ts, which is exactly
// what sampled data with a held input see.
FrequencyComparison CompareFrequencyResponse(const Eigen::VectorXd& u, const Eigen::VectorXd& y,
                                             double sample_time_s, const StateSpaceModel& model,
                                             int num_points);

// The band holding 99 % of the input power (Welch spectrum, as in CompareFrequencyResponse).
void InputExcitedBand(const Eigen::VectorXd& u, double sample_time_s, double* low_hz,
                      double* high_hz);

// True when the signal sits at its extreme value in runs (saturation of the transducer or the
// amplifier), with the fraction of samples at the extremes.
bool LooksClipped(const Eigen::VectorXd& y, double* fraction_at_extremes);

// Natural frequencies in Hz of the model's poles (|s|/2π, or |ln z|/(2π Ts) for discrete models).
std::vector<double> PoleFrequenciesHz(const StateSpaceModel& model);

}  // namespace vsds::identify
