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
//
// This header, identify/types.h, identify/refine_types.h, identify/subspace.h and
// identify/validation.h are the stage's public API (no Ceres, no JSON of their own); the
// parameterization, the Ceres refinement and the report's JSON writer are internal
// (identify/internal/).
#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "common/state_space.h"
#include "identify/refine_types.h"
#include "identify/subspace.h"
#include "identify/types.h"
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
  // Fit a feedthrough D (forced: --fit-d).
  bool fit_d = false;
  // Without fit_d, let the data decide (SISO and MIMO): the D = 0 fit is tested for a
  // feedthrough by the score (Lagrange-multiplier) test at its optimum, and refitted with D when
  // the statistic exceeds the 99.9 % quantile of its χ² distribution (FeedthroughDecision holds
  // the evidence). false
  // (--no-fit-d): D = 0 without a test. A drive cannot respond instantly to a voltage step, so
  // its models keep D = 0 unless the data demand it.
  bool test_feedthrough = true;
  // Discrete SISO models only: admit unstable poles (up to model_structure.h
  // UnstablePoleRadiusBound of the longest estimation record) for open-loop unstable or
  // integrating plants identified from closed-loop data. Off by default: drive models are stable,
  // and every structure then is stable by construction.
  bool allow_unstable = false;
  SubspaceOptions subspace;
  // Multi-start initialization: besides the subspace model of `subspace` (PO-MOESP, block rows as
  // given), start from PO-MOESP at other block-row counts, from the N4SID-weighted subspace
  // estimate and (SISO) from the N4SID B, D regression; each start gets a short refinement and
  // the lowest *estimation* cost decides which one is refined fully (validation data never
  // choose). false: only the first start, as before.
  bool multi_start = true;
  // Iterations of the short refinement of each start. 8: enough to tell a start in the basin of
  // the global minimum from one stuck in a local one (they separate within a few LM steps on the
  // DaISy sets), cheap beside the full refinement.
  int multi_start_iterations = 8;
  // Above this many estimation samples (all logs together) only the default start is used, unless
  // force_multi_start: on long records the subspace estimate is consistent and multiple shooting
  // smooths the lightly damped cost surface, while five short refinements of 2·10^5 samples cost
  // 4x the whole single-start identification (measured: 1.3 s vs 0.3 s end to end), beyond
  // issue 3's 1 s budget. The DaISy-size records (10^3 samples), where local minima bite, always
  // get the multi-start.
  int multi_start_max_samples = 20000;
  bool force_multi_start = false;
  // Decimation of the data for the subspace step of a continuous fit. 0 = automatic: the largest
  // factor ≤ 10 that keeps the decimated Nyquist frequency ≥ 10× the top of the excited band
  // (heavily oversampled data make the subspace problem ill-conditioned: all poles crowd at z=1).
  int subspace_decimation = 0;
  // Output-error refinement (skipping it leaves the subspace model, for comparison).
  bool refine = true;
  // Output error (default) or prediction error with an innovations noise model (types.h
  // NoiseModel): the latter refines the output-error optimum further with a jointly estimated
  // Kalman gain (SISO; needs the refinement; least squares only).
  NoiseModel noise_model = NoiseModel::kOutputError;
  // refinement.robust_loss: a robust loss (SISO), whose scale (refinement.robust_scale = 0:
  // automatic) is robust_scale_mads times the MAD-based noise estimate 1.4826·MAD of the start
  // model's residuals, re-estimated from the refined model's residuals until it settles.
  RefineOptions refinement;
  // 0: the tuning constant of the loss for 95 % efficiency at Gaussian noise (Huber 1.345,
  // Cauchy 2.385, in units of the robust noise σ); > 0: this many σ instead.
  double robust_scale_sigmas = 0.0;
  // Outliers reported: residuals of the identified model more than this many robust σ
  // (1.4826·MAD) from their median. 6: a Gaussian residual exceeds it with probability 2e-9, i.e.
  // once in 10^3 records of 2·10^5 samples, so a reported sample is a glitch, not noise.
  double outlier_threshold_sigmas = 6.0;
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
  // MIMO (IdentifyMimo): one entry per input / output channel (names and units).
  std::vector<SignalInfo> inputs, outputs;

  bool IsValid(std::string* error) const;
};

struct PoleEstimate {
  double real = 0, imag = 0;
  double std_real = std::numeric_limits<double>::quiet_NaN();
  double std_imag = std::numeric_limits<double>::quiet_NaN();
  double natural_frequency_hz = 0,
         damping_ratio = 0;  // of the continuous pole (discrete: via ln z/Ts)
  double relative_std = std::numeric_limits<double>::quiet_NaN();  // |δλ| / |λ|
};

struct ExperimentFit {
  std::string source;
  int samples = 0;
  double sample_time_s = 0;
  double fit_percent = std::numeric_limits<double>::quiet_NaN();
  CorrelationTest whiteness, cross_correlation;
  // MIMO: fit, residual whiteness per output, and the residual of output o against input k at
  // index o·m + k. (fit_percent, whiteness and cross_correlation then hold the worst output's.)
  std::vector<double> output_fit_percent;
  std::vector<CorrelationTest> output_whiteness, output_cross_correlation;
  // Validation records: how much of the input's power lies where the estimation data hardly
  // excite (validation.h CompareExcitation).
  bool coverage_checked = false;
  ExcitationCoverage coverage;
};

// One start of the multi-start initialization.
struct StartCandidate {
  std::string label;                                               // e.g. "PO-MOESP s=20"
  double start_cost = std::numeric_limits<double>::quiet_NaN();    // ½Σr² of the subspace model
  double refined_cost = std::numeric_limits<double>::quiet_NaN();  // after the short refinement
  // MIMO starts refined fully: Σ_o ln σ_o (noise std per output) at the end; least wins.
  double full_criterion = std::numeric_limits<double>::quiet_NaN();
  bool selected = false;
  std::string failure;  // non-empty: this start could not be computed (why)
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

// One record as identification used it (the model file's "data" block).
struct RecordInfo {
  std::string source, format;
  int samples = 0, raw_samples = 0;
  double sample_time_s = 0;
  double worst_sampling_deviation_samples = 0;  // SISO logs (time column) only
  ingest::Detrend detrend = ingest::Detrend::kNone;
  int decimation = 1;
  std::vector<std::string> inputs, outputs;
  std::vector<double> input_offsets, output_offsets;  // what detrending removed, per channel
};

// A sample whose residual lies far outside the residuals' robust spread (a sensor glitch, a
// dropped or corrupted sample).
struct Outlier {
  std::string source;
  int index = 0;        // 0-based sample of the record
  double time_s = 0;    // in the log's time
  double residual = 0;  // y − ŷ, output units (MIMO: the output with the largest excursion)
  double robust_sigmas = 0;
};
struct OutlierReport {
  bool checked = false;
  double threshold_sigmas = 0, noise_sigma = 0;  // noise σ = 1.4826·MAD of the residuals
  int count = 0;                                 // over all records
  // The first kMaxListedOutliers. Empty when count exceeds kMaxGlitchFraction of the samples:
  // the residuals are then heavy-tailed (model error, non-Gaussian noise) rather than a few
  // glitches, and no sample is singled out (the count stays, no warning is given).
  std::vector<Outlier> samples;
};
constexpr int kMaxListedOutliers = 20;

// A refinement repeated while a scale estimated from its residuals (the robust loss's scale, the
// MIMO output weights) moved by more than internal/pipeline.h kScaleSettled, for at most
// kMaxScaleRounds refinements: how many ran, and why the repetition stopped.
struct ScaleLoopReport {
  int rounds = 0;
  double last_change = 0;   // the largest relative change of the scale after the last refinement
  bool settled = true;      // false: it stopped at the round cap with the scale still moving
  bool estimated = true;    // false: the scale was given (one refinement, nothing re-estimated)
  std::string Why() const;  // "settled: ..." / "stopped at the cap of N rounds: ..."
};

// The robust loss as it was applied (loss kNone: least squares).
struct RobustFitReport {
  RobustLoss loss = RobustLoss::kNone;
  double scale = 0;        // the loss's scale a, output units
  double noise_sigma = 0;  // 1.4826·MAD of the residuals it was derived from
  std::string scale_source = "not run";
  ScaleLoopReport loop;  // refinements until the scale settled (1: the scale was given)
};

// How the feedthrough D was decided (IdentifyOptions::fit_d, test_feedthrough;
// identify/internal/feedthrough.h).
struct FeedthroughDecision {
  std::string mode = "not run";  // "forced (--fit-d)", "forced D = 0 (--no-fit-d)", "score test"
  bool tested = false;
  std::string not_tested_reason;  // when the test could not apply (D = 0 then)
  // Score (Lagrange-multiplier) statistic S'V⁺S at the D = 0 optimum: S the residuals' projection
  // on the D sensitivities made orthogonal to what the D = 0 fit adjusts, V its long-run
  // covariance; χ²(degrees_of_freedom) under D = 0, one degree per element of D (p·m) the inputs
  // excite.
  double score_statistic = std::numeric_limits<double>::quiet_NaN();
  int degrees_of_freedom = 0;
  // The 99.9 % quantile of χ²(degrees_of_freedom): a feedthrough is added to a model that has
  // none in one fit of a thousand; a D that matters to the fit gives statistics in the hundreds.
  double threshold = std::numeric_limits<double>::quiet_NaN();
  bool fitted = false;  // the model has a fitted D
  // Set when the test found D significant but D was kept 0: a continuous-time model is a drive
  // model for synthesis (UIE-LQG needs D = 0), and there a significant D is most often an
  // unmodelled input delay; the note says what to do (--input-delay auto, or --fit-d).
  std::string kept_zero_note;
  double estimation_percent_without_d = std::numeric_limits<double>::quiet_NaN();  // worst output
};

struct IdentifySummary {
  bool run = false;  // false: nothing below is meaningful ("not run")
  // The options identification ran with (the report's "options" block) and the records it used.
  IdentifyOptions options;
  std::vector<RecordInfo> estimation_data, validation_data;
  RobustFitReport robust;
  OutlierReport outliers;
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
  // Prediction error (options.noise_model = kInnovations; `run` false otherwise): the innovations
  // model fitted from the output-error optimum, its Kalman gain, and the one-step-ahead fits
  // (predictor initial state by least squares on each record) beside the simulation fits above.
  struct PredictionErrorReport {
    bool run = false;
    PredictionErrorResult fit;
    double estimation_one_step_percent = std::numeric_limits<double>::quiet_NaN();
    double validation_one_step_percent = std::numeric_limits<double>::quiet_NaN();  // worst log
    std::vector<double> validation_one_step_percents;  // per validation log
    // Innovations e = y − ŷ(k|k−1) on the estimation records: their standard deviation and
    // whiteness (a consistent innovations model leaves white innovations).
    double innovation_std = std::numeric_limits<double>::quiet_NaN();
    CorrelationTest whiteness;
    // The output-error fit it started from (simulation fit on the estimation records).
    double output_error_estimation_percent = std::numeric_limits<double>::quiet_NaN();
  } prediction;
  FeedthroughDecision feedthrough;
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
  FrequencyComparison frequency;                 // on the first estimation log
  std::vector<OrderCandidate> order_candidates;  // --order auto
  std::vector<std::string> warnings;
  double subspace_seconds = 0, refinement_seconds = 0, validation_seconds = 0, total_seconds = 0;
  // Multi-start initialization (empty when a single start was used).
  std::vector<StartCandidate> starts;
  std::string winning_start = "not run";
  // MIMO (IdentifyMimo). The scalar estimation/validation_percent are the worst output's there.
  int num_inputs = 1, num_outputs = 1;
  std::vector<double> estimation_output_percent;       // per output, all estimation logs together
  std::vector<double> validation_output_percent;       // per output, worst validation log
  Eigen::MatrixXd dc_gain_matrix, dc_gain_matrix_std;  // p x m
  MimoRefineResult mimo_refinement;
  // MIMO: the scale-invariant cost. The refinement minimizes ½ Σ_o w_o² ‖y_o − ŷ_o‖² with
  // w_o = 1/σ_o, σ_o the output's noise standard deviation estimated from the residuals (output
  // units); the subspace starts and their choice use the outputs divided by their standard
  // deviations. output_weighting says which weights the final refinement used.
  std::vector<double> output_std, output_noise_std, output_weights;
  std::string output_weighting = "not run";
  ScaleLoopReport weighting;  // full refinements until the noise estimates settled
  bool mimo() const { return num_inputs > 1 || num_outputs > 1; }

  // Text reports (report.cc); the model file's JSON blocks come from the one writer of
  // identify/internal/report_json.h.
  std::string BriefReport() const;
  std::string FullReport() const;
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

// ---- MIMO (m inputs, p outputs; identify_mimo.cc) ----

// One experiment with several input and output channels, preprocessed per channel as `Log`.
struct MimoLog {
  std::string source, format;
  double sample_time_s = 0.0;
  double start_time_s = 0.0;  // of the first sample, in the log's time (outlier reports)
  Eigen::MatrixXd u, y;       // N x m, N x p
  std::vector<std::string> input_names, output_names;
  std::vector<double> input_offsets, output_offsets;
  ingest::Detrend detrend = ingest::Detrend::kNone;
  int decimation = 1;
  int raw_samples = 0;
  int num_samples() const { return static_cast<int>(u.rows()); }
};

// Loads the named input and output columns of one file (each channel preprocessed as
// `selection` says; selection.input/output are ignored). Unknown columns, a channel named twice
// and an empty list are InputErrors naming the file.
MimoLog LoadMimoLog(const std::string& path, const ingest::LogSelection& selection,
                    const std::vector<std::string>& inputs,
                    const std::vector<std::string>& outputs);

// A MIMO log from signals in memory, every channel preprocessed as `selection` says, exactly as
// ingest::MakeLog does for one channel (by default the means are removed; selection.input/output
// are ignored). InputError on mismatched lengths, non-finite or too few samples.
MimoLog MakeMimoLog(const std::string& label, const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                    double sample_time_s,
                    const ingest::LogSelection& selection = ingest::LogSelection());

// MIMO identification: multi-start PO-MOESP, output-error refinement in full (A, B, C, D) with
// data-driven local coordinates (identify/mimo_refine.h), validation per output. options.inputs /
// outputs name the channels (defaulting to the logs' names). SISO data should go through
// Identify (its structured parameterization, multiple shooting and frequency response).
IdentifyResult IdentifyMimo(const std::vector<MimoLog>& logs, const IdentifyOptions& options,
                            const std::vector<MimoLog>& validation = {});

}  // namespace vsds::identify
