#pragma once
// Scoring velocity observers on quantized encoder readings of known motions.
//
// Every observer is reset from the first measurement, stepped once per sample, and its estimate
// after Step(y_k) is compared with the true state at t_k (the timing convention of
// velocity_observer.h). Measurements are generated once per EvaluationSet (fixed seed), so every
// candidate sees exactly the same encoder readings (common random numbers: the tuner compares
// observers, not noise draws).
#include <Eigen/Dense>
#include <complex>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/velocity_gain_correction.h"
#include "observer/filtered_derivative.h"
#include "observer/meso.h"
#include "observer_tuning/encoder.h"
#include "observer_tuning/motions.h"

namespace vsds::observer_tuning {

struct EvaluationOptions {
  double rate_hz = 10000;  // loop rate (system.md's default)
  EncoderOptions encoder;  // resolution, transmission, optional position noise
  // Frequencies of the phase-lag / gain-error sines (the source's flutter band).
  std::vector<double> frequencies_hz = {2.0, 3.0};
  // Sine amplitudes [m, rad]: mid-range LCO amplitudes (hundreds of counts).
  Eigen::Vector2d sine_amplitude{0.01, 0.08};
  // Standstill: the true position sits exactly on a count edge and vibration of this standard
  // deviation (counts) makes the count toggle, the worst case of an encoder at rest.
  double standstill_jitter_counts = 0.25;
  double standstill_duration_s = 1.0;
  uint64_t seed = 1;  // of the encoder noise
  // Cutoff (Hz) of the runtime loop's velocity gain correction (common/velocity_gain_correction.h,
  // the design key velocity_gain_correction_hz); 0: off. When set, every velocity the set scores
  // (motions, sines, standstill) is the corrected one, the velocity the loop renders the virtual
  // damper with (CorrectedVelocity below), so an observer is judged on what the loop really uses.
  double velocity_gain_correction_hz = 0.0;
  bool IsValid(std::string* error) const;
};

// Any observer followed by the runtime loop's velocity gain correction, per DOF: after each
// Step, the correction is fed the observer's position and velocity estimates of that sample, as
// runtime/loop.cc does after the MESO. Reset restarts the correction (no transient at the first
// sample). cutoff_hz = 0: velocity() is the observer's own.
class CorrectedVelocity final : public observer::VelocityObserver {
 public:
  CorrectedVelocity(observer::VelocityObserver& inner, double cutoff_hz, double rate_hz);
  void Reset(const Eigen::Vector2d& q_first_measurement) noexcept override;
  void Step(const Eigen::Vector2d& q_measured) noexcept override;
  Eigen::Vector2d position() const noexcept override { return inner_.position(); }
  Eigen::Vector2d velocity() const noexcept override { return velocity_; }

 private:
  observer::VelocityObserver& inner_;
  double cutoff_hz_, rate_hz_;
  VelocityGainCorrection correction_[2];
  Eigen::Vector2d velocity_ = Eigen::Vector2d::Zero();
};

struct DofErrors {
  double rms_velocity_error = NAN;  // over the scored part, m/s or rad/s
  double peak_velocity_error = NAN;
  double rms_true_velocity = NAN;
  double rms_position_error = NAN;  // m or rad
  double relative_rms_percent() const { return 100.0 * rms_velocity_error / rms_true_velocity; }
};

struct MotionScore {
  std::string motion;
  bool tuning = false;
  DofErrors dof[2];
};

struct FrequencyScore {
  double frequency_hz = NAN;
  double phase_lag_deg[2] = {NAN, NAN};       // > 0: the estimate lags the true velocity
  double gain_error_percent[2] = {NAN, NAN};  // 100 (|gain| − 1)
};

struct ObserverScore {
  std::string observer;     // short name for tables
  std::string description;  // parameters
  std::vector<MotionScore> motions;
  std::vector<FrequencyScore> frequencies;
  double standstill_noise[2] = {NAN, NAN};               // RMS velocity at rest, m/s and rad/s
  double standstill_noise_counts_per_s[2] = {NAN, NAN};  // the same in counts/s
  double mean_position_error_counts[2] = {NAN, NAN};     // RMS position error, mean over motions
  double tuning_objective = NAN;      // mean relative RMS error (%) over tuning motions and DOFs
  double validation_objective = NAN;  // the same over the validation motions
  double max_phase_lag_deg = NAN;     // over frequencies and DOFs
};

// A motion with its encoder readings.
struct PreparedMotion {
  TestMotion motion;
  Eigen::Matrix2Xd measured;
  int first_scored_sample = 0;
};

// Scores one observer on one prepared motion.
DofErrors ScoreDof(observer::VelocityObserver& obs, const PreparedMotion& m, int dof);
void ScoreMotion(observer::VelocityObserver& obs, const PreparedMotion& m, DofErrors out[2]);

// Least-squares fit of a sine at `frequency_hz` (plus offset) to `x` over whole periods at the end
// of the record: returns the complex amplitude a with x ≈ Re(a e^{jωt}) (phasor).
std::complex<double> FitPhasor(const Eigen::VectorXd& x, double frequency_hz, double rate_hz,
                               int first_sample);

// Analytic frequency response of the discrete observers relative to the true velocity, with the
// timing convention above: G = v̂ / q̇ at f (1 = perfect). For the MESO this is its linearization
// (n = 1), which is where it operates once the error is a few counts.
std::complex<double> MesoVelocityResponse(const observer::MesoParams& p, double rate_hz,
                                          double frequency_hz);
std::complex<double> FilteredDerivativeResponse(double tau_s, double rate_hz, double frequency_hz);
// The same for the MESO followed by the velocity gain correction at cutoff_hz (0:
// MesoVelocityResponse): the discrete correction v_c = v̂ + LP((1 − z⁻¹) q̂ / T − (1 + z⁻¹) v̂ / 2)
// applied to the linearized observer's q̂ and v̂.
std::complex<double> CorrectedMesoVelocityResponse(const observer::MesoParams& p, double rate_hz,
                                                   double frequency_hz, double cutoff_hz);

class EvaluationSet {
 public:
  // Builds the built-in motions, the sines and the standstill record. Throws InputError for
  // invalid options.
  explicit EvaluationSet(const EvaluationOptions& options);
  // Adds a motion (e.g. from a log, scored as validation unless m.tuning).
  void AddMotion(const TestMotion& m);

  const EvaluationOptions& options() const { return options_; }
  const std::vector<PreparedMotion>& motions() const { return motions_; }

  // The full score of an observer: of its velocity through the loop's gain correction when
  // options().velocity_gain_correction_hz > 0 (here and in the two methods below).
  ObserverScore Score(observer::VelocityObserver& obs, const std::string& name,
                      const std::string& description) const;
  // Mean relative RMS velocity error (%) over the tuning motions and both DOFs.
  double TuningObjective(observer::VelocityObserver& obs) const;
  // The individual relative RMS errors (%) behind it: tuning motion by motion, plunge then pitch.
  std::vector<double> TuningErrors(observer::VelocityObserver& obs) const;
  // RMS velocity at standstill in counts/s, per DOF.
  Eigen::Vector2d StandstillNoiseCountsPerS(observer::VelocityObserver& obs) const;

 private:
  PreparedMotion Prepare(const TestMotion& m, uint64_t seed, double extra_noise_counts) const;
  // `observer` followed by the correction of options().velocity_gain_correction_hz.
  CorrectedVelocity LoopVelocity(observer::VelocityObserver& observer) const;

  EvaluationOptions options_;
  std::vector<PreparedMotion> motions_;
  std::vector<PreparedMotion> sines_;
  PreparedMotion standstill_;
};

// The best filtered derivative / linear ESO for this set: the τ (ω) minimizing the tuning
// objective, found by a log-spaced scan and golden-section refinement.
struct BestBaseline {
  double parameter = NAN;  // tau_s or bandwidth_rad_s
  double tuning_objective = NAN;
};
BestBaseline BestFilteredDerivative(const EvaluationSet& set);
BestBaseline BestLinearEso(const EvaluationSet& set);

// The comparison table of `vsds meso evaluate|tune`: the candidate MESO, the hand-tuned MESO, the
// best filtered derivative and the best linear ESO.
struct Comparison {
  std::vector<ObserverScore> observers;
  std::string Table() const;  // fixed-width text, validation and tuning motions marked
  Json ToJson() const;
};
Comparison CompareWithBaselines(const observer::MesoParams& candidate, const EvaluationSet& set);

// One observer's score as `vsds meso` and the demo's results.json hold it, with its reader (the
// same key names; InputError naming the key path). relative_rms_percent, written for readers of
// the file, is computed from the other figures and not read back. A non-finite figure is null.
Json ScoreToJson(const ObserverScore& s);
ObserverScore ScoreFromJson(const JsonReader& r);
// The comparison as an array of scores (Comparison::ToJson), from the array at `key` of `r`.
Comparison ComparisonFromJson(const JsonReader& r, const std::string& key);

}  // namespace vsds::observer_tuning
