#pragma once
// vsds identification: chirp logs → a SISO state-space drive model one can trust, with the
// evidence of how much to trust it.
//
//   1. Subspace initialization (PO-MOESP, identify/subspace.h) on the estimation logs, decimated
//      for continuous models so that the subspace step sees the excited band at a sensible rate.
//   2. Continuous models: the discrete estimate mapped to continuous time (inverse ZOH).
//   3. Output-error refinement with Ceres (identify/refine.h) in a stable, non-redundant
//      parameterization (identify/model_structure.h), with exact ZOH at the log's sample time,
//      one initial state per experiment, single or multiple shooting.
//   4. Validation: fit percent on estimation and validation logs (initial state estimated by least
//      squares on each), residual whiteness and input-residual tests, Welch frequency response,
//      excitation and clipping warnings, pole and DC-gain standard deviations from the parameter
//      covariance.
//
// Usage without the CLI (the demo does this):
//   std::vector<ingest::Log> logs{ingest::LoadLog("chirp.csv", ingest::LogSelection())};
//   identify::IdentifyOptions options;           // order 2, continuous
//   identify::IdentifyResult r = identify::Identify(logs, options);
//   SaveModel("plunge.json", r.model);  std::cout << r.summary.BriefReport();
#include <Eigen/Dense>
#include <limits>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/state_space.h"
#include "identify/refine.h"
#include "identify/subspace.h"
#include "identify/validation.h"
#include "ingest/log.h"

namespace vsds::identify {

struct IdentifyOptions {
  // Model order (number of states).
  int order = 2;
  // Try orders 1..max_auto_order and keep the best by validation fit (or by AIC when there is no
  // validation log).
  bool auto_order = false;
  int max_auto_order = 4;
  // Continuous (the drive models of the rig) or discrete (data with unknown sample time or
  // dynamics up to Nyquist, like the DaISy sets).
  TimeDomain time_domain = TimeDomain::kContinuous;
  // Fit a feedthrough D (default D = 0: a drive cannot respond instantly to a voltage step).
  bool fit_d = false;
  SubspaceOptions subspace;
  // Decimation of the data for the subspace step of a continuous fit. 0 = automatic: the largest
  // factor ≤ 10 that keeps the decimated Nyquist frequency ≥ 10× the top of the excited band
  // (heavily oversampled data make the subspace problem ill-conditioned: all poles crowd at z=1).
  int subspace_decimation = 0;
  // Output-error refinement (skipping it leaves the subspace model, for comparison).
  bool refine = true;
  RefineOptions refinement;
  // Lags of the residual tests.
  int correlation_lags = 25;
  // Frequency points of the empirical-vs-model comparison.
  int frequency_points = 30;
  // A pole whose relative standard deviation exceeds this is reported as poorly determined.
  // 10 %: beyond it the controller design would rest on a pole location one cannot vouch for.
  double poorly_determined_relative_std = 0.10;
  // Input delay (dead time) of the model, seconds, honoured in the subspace step (input shifted by
  // its whole samples), the refinement (exact delayed ZOH) and every simulation and fit. A
  // discrete model's delay must be a whole number of samples.
  double input_delay_s = 0.0;
  // Estimate the delay instead (continuous models): whole-sample candidates 0..max_input_delay_s
  // are ranked by the fit of their subspace start model, then the best is refined with the
  // fraction as a bounded parameter (exact jet derivatives through the delayed ZOH); a fraction
  // that ends on a bound moves the integer part by one sample and refines again, until the
  // optimum is inside a sample interval (or no neighbour lowers the cost).
  bool estimate_input_delay = false;
  // Upper end of the candidates. 1 ms is 10 samples at 10 kHz: DAC, amplifier and current-loop
  // latencies of servo drives are 0.1-0.5 ms; a larger dead time needs this raised explicitly.
  double max_input_delay_s = 1e-3;
  // Model name and signal descriptions written into the model file.
  std::string name = "model";
  SignalInfo input{"u", "V"};
  SignalInfo output{"y", ""};

  bool IsValid(std::string* error) const;
};

struct PoleEstimate {
  double real = 0, imag = 0;
  double std_real = std::numeric_limits<double>::quiet_NaN();
  double std_imag = std::numeric_limits<double>::quiet_NaN();
  double natural_frequency_hz = 0, damping_ratio = 0;  // of the continuous pole (discrete: via ln z/Ts)
  double relative_std = std::numeric_limits<double>::quiet_NaN();  // |δλ| / |λ|
};

struct ExperimentFit {
  std::string source;
  int samples = 0;
  double sample_time_s = 0;
  double fit_percent = std::numeric_limits<double>::quiet_NaN();
  CorrelationTest whiteness, cross_correlation;
};

struct OrderCandidate {
  int order = 0;
  double estimation_percent = std::numeric_limits<double>::quiet_NaN();
  double validation_percent = std::numeric_limits<double>::quiet_NaN();
  double aic = std::numeric_limits<double>::quiet_NaN();
  bool selected = false;
};

// One whole-sample candidate of the delay search.
struct DelayCandidate {
  int delay_samples = 0;
  double subspace_percent = std::numeric_limits<double>::quiet_NaN();  // ranking
  bool refined = false;
  double fraction = std::numeric_limits<double>::quiet_NaN();    // refined ε/Ts
  double final_cost = std::numeric_limits<double>::quiet_NaN();  // refined ½Σr²
  bool selected = false;
};

struct IdentifySummary {
  bool run = false;  // false: nothing below is meaningful ("not run")
  int order = 0;
  TimeDomain time_domain = TimeDomain::kContinuous;
  double sample_time_s = 0;
  int estimation_samples = 0;
  double estimation_percent = std::numeric_limits<double>::quiet_NaN();
  double validation_percent = std::numeric_limits<double>::quiet_NaN();  // worst validation log
  std::vector<ExperimentFit> estimation, validation;
  // Subspace step.
  double subspace_estimation_percent = std::numeric_limits<double>::quiet_NaN();
  int subspace_block_rows = 0, subspace_decimation = 1;
  Eigen::VectorXd subspace_singular_values;
  bool initial_model_stabilized = false;
  // Refinement.
  RefineResult refinement;
  // Input delay τ = (input_delay_samples + input_delay_fraction)·Ts, fixed or estimated; the
  // standard deviation (from the parameter covariance) only when estimated.
  double input_delay_s = 0;
  int input_delay_samples = 0;
  double input_delay_fraction = 0;
  bool input_delay_estimated = false;
  double input_delay_std_s = std::numeric_limits<double>::quiet_NaN();
  std::vector<DelayCandidate> delay_candidates;  // the search (estimated delay only)
  // Results.
  std::vector<PoleEstimate> poles;
  double dc_gain = std::numeric_limits<double>::quiet_NaN();
  double dc_gain_std = std::numeric_limits<double>::quiet_NaN();
  FrequencyComparison frequency;  // on the first estimation log
  std::vector<OrderCandidate> order_candidates;  // --order auto
  std::vector<std::string> warnings;
  double subspace_seconds = 0, refinement_seconds = 0, validation_seconds = 0, total_seconds = 0;

  std::string BriefReport() const;
  std::string FullReport() const;
  // The "identification" block of the model file (diagnostics), and "fit".
  Json DiagnosticsJson() const;
  Json FitJson() const;
};

struct IdentifyResult {
  StateSpaceModel model;
  IdentifySummary summary;
};

// Identifies one model from the estimation logs (several experiments of one plant, same sample
// time) and validates it on `validation` (may be empty). Throws InputError for inconsistent data
// or options, ComputationError when no usable model results.
IdentifyResult Identify(const std::vector<ingest::Log>& logs, const IdentifyOptions& options,
                        const std::vector<ingest::Log>& validation = {});

}  // namespace vsds::identify
