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
  double band = 0.0;   // 99 % band of the normalized correlation
  double worst = 0.0;  // largest |normalized correlation| over the tested lags
  int worst_lag = 0;
  int lags_outside = 0;  // lags outside the band
  int lags_tested = 0;
  bool pass = false;  // no lag outside the band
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

// Does a validation log test the model where the estimation data determined it? A validation
// input whose power lies at frequencies the estimation inputs hardly excite measures
// extrapolation: the estimation cost barely weighs the response there, so any model that fits
// the estimation data can be far off (DaISy flutter split 1:600 / 601:1024 is such a case: 92 %
// of the validation input's power is at 0.094-0.11 Hz, where the estimation input has < 0.1 % of
// its peak power).
struct ExcitationCoverage {
  // Share of the validation input's power (Welch, bins above DC) in bins where the estimation
  // inputs' power is below kPoorExcitationRelativePower of its peak; MIMO: the worst input.
  double uncovered_fraction = 0.0;
  // The poorly excited bins that carry at least 1 % of the validation input's peak power.
  double uncovered_low_hz = 0.0, uncovered_high_hz = 0.0;
  int input = 0;            // 0-based input channel of the worst case
  int segment_samples = 0;  // Welch segment (the same for both spectra)
};

// A bin whose estimation input power is below this fraction of the peak bin's is poorly excited.
// 1 % (−20 dB): its share of the estimation cost is then ~1 % of the peak bin's for the same model
// error, so the fit hardly constrains the response there. (The Hann window's leakage is below
// −31 dB beyond two bins of a peak, so leakage alone does not hide a gap.)
constexpr double kPoorExcitationRelativePower = 1e-2;
// Above this share of uncovered validation power the identification report warns.
constexpr double kUncoveredPowerWarning = 0.10;

// Coverage of one validation record's inputs (N×m) by the estimation records' inputs (each N_e×m).
// Both spectra use one Welch segment length: the largest power of two giving every record at
// least 4 half-overlapping segments (resolution matters more than variance here: the test is a
// 100× threshold on spectral shape, and the frequency response's 8-segment rule would blur a gap
// of a 424-sample record into its neighbours). The estimation spectrum is Σ_e N_e·P_e(f), the
// information each record carries at f.
ExcitationCoverage CompareExcitation(const std::vector<Eigen::MatrixXd>& estimation_inputs,
                                     const Eigen::MatrixXd& validation_input, double sample_time_s);

// The report's warning for a validation record (empty when uncovered_fraction is below
// kUncoveredPowerWarning).
std::string ExcitationCoverageWarning(const std::string& source, const ExcitationCoverage& c,
                                      const std::vector<std::string>& input_names);

// True when the signal sits at its extreme value in runs (saturation of the transducer or the
// amplifier), with the fraction of samples at the extremes.
bool LooksClipped(const Eigen::VectorXd& y, double* fraction_at_extremes);

// Natural frequencies in Hz of the model's poles (|s|/2π, or |ln z|/(2π Ts) for discrete models).
std::vector<double> PoleFrequenciesHz(const StateSpaceModel& model);

// A pole decaying this many times more slowly than the longest estimation record lasts cannot be
// told apart from an integrating or unstable one by those data: over the record its free response
// changes by less than 1 %. 100: e^(−1/100) = 0.99.
constexpr double kSlowPoleRecordMultiple = 100.0;

// The decay time constant of the model's slowest pole, in seconds (1/|Re λ| for continuous
// models, −Ts/ln|z| for discrete ones; +inf for a pole on the stability boundary).
double SlowestDecaySeconds(const StateSpaceModel& model);

// The report's warning when SlowestDecaySeconds exceeds kSlowPoleRecordMultiple times
// `record_s` (the longest estimation record); empty otherwise. With a stable structure an
// integrating or unstable plant comes out as its best stable approximation with a pole at the
// edge: this says so. Without (allow_unstable), an unstable model gets its own warning instead.
std::string SlowPoleWarning(const StateSpaceModel& model, double record_s, bool stable_structure);

}  // namespace vsds::identify
