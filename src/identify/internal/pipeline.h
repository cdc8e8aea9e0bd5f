#pragma once
// Steps the SISO (identify.cc) and MIMO (identify_mimo.cc) pipelines share: the driver (order,
// errors, result), the one order's sequence of steps (IdentifyOrderSteps, at the end), timing and
// number formatting for the reports, one-line library messages, the data checks against the model,
// the bounds of the options against the data, the subspace starts and the failed-start policy, the
// robust noise scale and the outlier report.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/state_space.h"
#include "identify/identify.h"
#include "identify/internal/order_selection.h"
#include "identify/refine_types.h"

namespace vsds::identify {

double SecondsSince(std::chrono::steady_clock::time_point t0);
// printf-style formatting of one number (the reports' figures): FormatNumber (common/text.h), so a
// huge or non-finite figure prints short, never 309 digits of %f.
std::string Fmt(const char* format, double v);
// A library's multi-line diagnostic (Ceres' solver messages) as one line: newlines and runs of
// blanks become one space, so an error stays the one line the error policy promises.
std::string OneLine(const std::string& message);

// Fills each validation record's coverage (CompareExcitation against all estimation inputs) and
// adds the report's warning where too much of its input power is uncovered. est_u / val_u: the
// records' input matrices (N×m), in the order of sum->validation.
void CheckValidationCoverage(const std::vector<Eigen::MatrixXd>& est_u,
                             const std::vector<Eigen::MatrixXd>& val_u, double sample_time_s,
                             const std::vector<std::string>& input_names, IdentifySummary* sum);

// The data checks of both paths: each validation record's coverage (CheckValidationCoverage) and
// the slow-pole / unstable-model warning of `model` against the longest estimation record
// (validation.h SlowPoleWarning).
template <typename LogT>
void CheckDataAgainstModel(const std::vector<LogT>& logs, const std::vector<LogT>& validation,
                           double sample_time_s, const std::vector<std::string>& input_names,
                           const StateSpaceModel& model, bool stable_structure,
                           IdentifySummary* sum) {
  std::vector<Eigen::MatrixXd> est_u, val_u;
  double longest_s = 0;
  for (const auto& l : logs) {
    est_u.emplace_back(l.u);
    longest_s = std::max(longest_s, l.num_samples() * sample_time_s);
  }
  for (const auto& v : validation) val_u.emplace_back(v.u);
  CheckValidationCoverage(est_u, val_u, sample_time_s, input_names, sum);
  const std::string w = SlowPoleWarning(model, longest_s, stable_structure);
  if (!w.empty()) sum->warnings.push_back(w);
}

// The record's entry of the model file's "data" block.
RecordInfo RecordOf(const ingest::Log& l);
RecordInfo RecordOf(const MimoLog& l);

// The result of both paths from the chosen order's model and summary: the time since t0, the
// options and the records in the summary, the report attached to the model file (report_json.h),
// the model validated (ComputationError if it is not).
IdentifyResult FinishResult(StateSpaceModel model, IdentifySummary summary,
                            const IdentifyOptions& o, std::vector<RecordInfo> estimation,
                            std::vector<RecordInfo> validation,
                            std::chrono::steady_clock::time_point t0);

// The driver of both paths, for options checked against the records: the options' order, or
// --order auto's choice among 1..max_auto_order (order_selection.h), by identify_order(n) (a
// Candidate of order n, or ComputationError); a failure becomes a ComputationError naming the
// estimation records; then FinishResult.
template <typename Candidate, typename LogT, typename IdentifyOrder>
IdentifyResult IdentifyRecords(const std::vector<LogT>& logs, const IdentifyOptions& o,
                               const std::vector<LogT>& validation, IdentifyOrder identify_order) {
  const auto t0 = std::chrono::steady_clock::now();
  Candidate c;
  try {
    if (!o.auto_order) {
      c = identify_order(o.order);
    } else {
      std::vector<OrderCandidate> table;
      c = SelectOrder<Candidate>(o.max_auto_order, !validation.empty(), identify_order, &table);
      c.summary.order_candidates = table;
    }
  } catch (const ComputationError& e) {
    throw ComputationError(
        "identify " + logs.front().source +
        (logs.size() > 1 ? " (+" + std::to_string(logs.size() - 1) + " logs)" : std::string()) +
        ": " + OneLine(e.what()));
  }
  std::vector<RecordInfo> est, val;
  for (const auto& l : logs) est.push_back(RecordOf(l));
  for (const auto& l : validation) val.push_back(RecordOf(l));
  return FinishResult(std::move(c.model), std::move(c.summary), o, std::move(est), std::move(val),
                      t0);
}

// The samples of the shortest record (what every size the options ask of the data is bounded by).
template <typename LogT>
int ShortestRecord(const std::vector<LogT>& logs) {
  int shortest = logs.front().num_samples();
  for (const auto& l : logs) shortest = std::min(shortest, l.num_samples());
  return shortest;
}

// One record against the first estimation record: the same sample time (relative 1e-6) and the
// same numbers of inputs and outputs, InputError naming the record otherwise.
void CheckRecordMatches(const std::string& source, double sample_time_s, Eigen::Index inputs,
                        Eigen::Index outputs, double first_sample_time_s, Eigen::Index first_inputs,
                        Eigen::Index first_outputs);

// Every size, delay and count of the options bounded against the data (the shortest estimation
// record, its channels and sample time) before any of them sizes an allocation or a loop:
// InputError naming the option's flag and the bound. Options valid on their own (IsValid) can
// still ask for more than the records hold.
void CheckOptionsAgainstData(const IdentifyOptions& options, int shortest_samples, int inputs,
                             int outputs, double sample_time_s);

// The options and the records of both paths (ingest::Log: one column each): the options valid
// (IdentifyOptions::IsValid), at least one estimation record, every record (estimation, then
// validation) matching the first (CheckRecordMatches), and the options bounded by the data
// (CheckOptionsAgainstData).
template <typename LogT>
void CheckRecordsAgainstOptions(const IdentifyOptions& o, const std::vector<LogT>& logs,
                                const std::vector<LogT>& validation) {
  std::string err;
  if (!o.IsValid(&err)) throw InputError("identify: " + err);
  if (logs.empty()) throw InputError("identify: at least one estimation log is needed");
  const LogT& first = logs.front();
  for (const auto* set : {&logs, &validation}) {
    for (const auto& l : *set) {
      CheckRecordMatches(l.source, l.sample_time_s, l.u.cols(), l.y.cols(), first.sample_time_s,
                         first.u.cols(), first.y.cols());
    }
  }
  CheckOptionsAgainstData(o, ShortestRecord(logs), static_cast<int>(first.u.cols()),
                          static_cast<int>(first.y.cols()), first.sample_time_s);
}

// The band holding 99 % of the input power of a record's inputs (validation.h InputExcitedBand of
// each column): from the lowest low edge to the highest high edge.
struct ExcitedBand {
  double lo_hz = 0, hi_hz = 0;
};
ExcitedBand InputsExcitedBand(const Eigen::Ref<const Eigen::MatrixXd>& u, double sample_time_s);

// The warning that a pole of `model` lies more than an octave outside `band` (an octave beyond
// the excited band still shapes the response inside it measurably; further out its location is
// extrapolation); empty otherwise. `inputs`: how many inputs the band is of.
std::string ExcitationWarning(const StateSpaceModel& model, const ExcitedBand& band, int inputs);

// Decimation of the data for the subspace step only: continuous fits of heavily oversampled data
// are decimated (their poles crowd at z = 1 and make the subspace problem ill-conditioned): the
// option, or (0 = automatic) the largest factor <= 10 keeping the decimated Nyquist frequency
// >= 10x `band_hi_hz` (the top of the first record's excited band), reduced while fewer than 400
// samples of the shortest record would be left. Discrete models use the records' rate (1).
int SubspaceDecimation(const IdentifyOptions& o, double sample_time_s, int shortest_samples,
                       double band_hi_hz);

// Whether the multi-start initialization runs: asked for, and (unless forced) the estimation
// records together no longer than options.multi_start_max_samples.
bool UseMultiStart(const IdentifyOptions& o, int estimation_samples);

// One subspace start: the subspace options it is computed with and the label the report shows.
struct StartSpec {
  SubspaceOptions options;
  std::string label;
};

// The starts of both paths, from the subspace options `so` of the fit: PO-MOESP at the default
// block rows s0 = max(10, ceil((2n + 2) / p)) first (the single start); with the multi-start
// (UseMultiStart) also PO-MOESP at 1.5 s0 and 0.6 s0 (at least n/p + 2; each block-row count
// once), N4SID-weighted at s0 and, when `bd_regression`, the N4SID B, D regression at s0 (a SISO
// subspace option). The single start's label says why when the multi-start was asked for but not
// used.
std::vector<StartSpec> StartSpecs(const SubspaceOptions& so, const IdentifyOptions& o, int order,
                                  int outputs, int estimation_samples, bool bd_regression);

// The one failed-start policy of the SISO and MIMO paths: a start that cannot be computed, or
// whose cost is not finite, is recorded with its failure (StartCandidate::failure) and skipped,
// unless it is the only start (its own error is then the identification's); the first usable
// start is the default (the report's subspace fit, the single start, the --no-refine model, and
// the fallback when every short refinement fails). This returns its index; ComputationError
// naming the first failure when no start is usable.
int FirstUsableStart(const std::vector<StartCandidate>& starts);

// Every start of `specs` by compute(spec, &candidate) (a Start; it sets the candidate's
// start_cost and may extend its label, which is the spec's plus `suffix`), appended to *starts
// and *candidates in the same order under the policy of FirstUsableStart: a failed start is an
// empty Start and a candidate with its failure.
template <typename Start, typename Compute>
void ComputeStarts(const std::vector<StartSpec>& specs, const std::string& suffix, Compute compute,
                   std::vector<Start>* starts, std::vector<StartCandidate>* candidates) {
  for (const StartSpec& spec : specs) {
    StartCandidate sc;
    sc.label = spec.label + suffix;
    Start st{};
    try {
      st = compute(spec, &sc);
      if (!std::isfinite(sc.start_cost)) sc.failure = "non-finite cost";
    } catch (const std::exception& e) {
      if (specs.size() == 1) throw;  // the only start: its error is the identification's
      sc.failure = e.what();
    }
    starts->push_back(std::move(st));
    candidates->push_back(sc);
  }
}

// The refinement options of a start's short refinement: options.multi_start_iterations (the
// multiple-shooting polish too), no covariance.
RefineOptions ShortRefineOptions(const RefineOptions& ro, const IdentifyOptions& o);

// The one start-selection policy of both paths. With `refine` and more than one usable start, a
// short refinement of each: short_refine(i) returns start i's estimation cost after it (its
// refined_cost; a ComputationError becomes the start's failure); the returned indices are the
// starts with a finite cost, least first (ties in their order). Otherwise, or when every short
// refinement fails, the default start alone (FirstUsableStart): its refined_cost stays NaN when it
// was not refined, so a caller tells a short-refined start by a finite refined_cost.
template <typename ShortRefine>
std::vector<int> RankStarts(bool refine, ShortRefine short_refine,
                            std::vector<StartCandidate>* starts) {
  const int first = FirstUsableStart(*starts);
  std::vector<int> usable;
  for (size_t i = 0; i < starts->size(); ++i) {
    if ((*starts)[i].failure.empty()) usable.push_back(static_cast<int>(i));
  }
  if (!refine || usable.size() <= 1) return {first};
  std::vector<int> ranked;
  for (int i : usable) {
    StartCandidate& sc = (*starts)[i];
    try {
      sc.refined_cost = short_refine(i);
    } catch (const ComputationError& e) {
      sc.failure = e.what();
      continue;
    }
    if (std::isfinite(sc.refined_cost)) ranked.push_back(i);
  }
  if (ranked.empty()) return {first};
  std::stable_sort(ranked.begin(), ranked.end(), [&](int a, int b) {
    return (*starts)[a].refined_cost < (*starts)[b].refined_cost;
  });
  return ranked;
}

// The warning that the poles' relative standard deviations exceed
// options.poorly_determined_relative_std, or that the covariance is missing (empty otherwise).
std::string PoorlyDeterminedWarning(const IdentifySummary& sum, const IdentifyOptions& options);

// Fits and residual tests of one record (u N x m, y and the model's yhat N x p): per output the
// fit, the residual whiteness and the residual's correlation with each input (index o*m + k); the
// scalar fields hold the worst output's (a SISO record's only one).
ExperimentFit EvaluateRecord(const std::string& source, double sample_time_s,
                             const Eigen::Ref<const Eigen::MatrixXd>& u,
                             const Eigen::Ref<const Eigen::MatrixXd>& y,
                             const Eigen::Ref<const Eigen::MatrixXd>& yhat, int lags);
template <typename LogT>
ExperimentFit EvaluateRecord(const LogT& l, const Eigen::Ref<const Eigen::MatrixXd>& yhat,
                             int lags) {
  return EvaluateRecord(l.source, l.sample_time_s, l.u, l.y, yhat, lags);
}

// A model's matrices and their derivatives with respect to the parameters its covariance is of
// (SISO: the structure's θ; MIMO: the DDLC tangent coordinates), one matrix per parameter (none
// when there is no covariance).
struct ModelSensitivity {
  Eigen::MatrixXd A, B, C, D;
  std::vector<Eigen::MatrixXd> dA, dB, dC, dD;
};

// The poles of `ms` and its DC-gain matrix, with their standard deviations from the parameters'
// covariance `cov` (when cov_ok; the poles' also need A diagonalizable): dλ_i/dθ_k =
// (V⁻¹ ∂A/∂θ_k V)_ii, dG = dC X + W dB + W dA X + dD (X = M⁻¹B, W = C M⁻¹, M = −A or I − A). A is
// of `a_domain`; a discrete A is shown as the continuous poles s = ln z / Ts when `shown` is
// continuous (the ZOH model has the continuous one's DC gain either way).
void PoleAndGainStatistics(const ModelSensitivity& ms, TimeDomain a_domain, TimeDomain shown,
                           double sample_time_s, const Eigen::MatrixXd& cov, bool cov_ok,
                           IdentifySummary* sum);

// The output names of a record (ingest::Log: its one output).
inline std::vector<std::string> OutputNames(const ingest::Log& l) { return {l.output_name}; }
inline const std::vector<std::string>& OutputNames(const MimoLog& l) { return l.output_names; }

// The warning when output j of a record looks clipped (validation.h LooksClipped); empty
// otherwise. The output is named when the record has several.
std::string ClippingWarning(const std::string& source, const Eigen::Ref<const Eigen::MatrixXd>& y,
                            int j, const std::vector<std::string>& output_names);
// A warning for every output of every record (estimation, then validation) that looks clipped.
template <typename LogT>
void ClippingWarnings(const std::vector<LogT>& logs, const std::vector<LogT>& validation,
                      IdentifySummary* sum) {
  for (const auto* set : {&logs, &validation}) {
    for (const auto& l : *set) {
      for (int j = 0; j < static_cast<int>(l.y.cols()); ++j) {
        const std::string w = ClippingWarning(l.source, l.y, j, OutputNames(l));
        if (!w.empty()) sum->warnings.push_back(w);
      }
    }
  }
}

// The warning that the output-error refinement stopped before convergence (empty when it
// converged or did not run). With --noise-model innovations the output-error fit is the
// prediction-error fit's start, whose own convergence is reported where it runs.
std::string ConvergenceWarning(const IdentifyOptions& o, const IdentifySummary& sum);

// The scale a full refinement depends on (the robust loss's scale, the output weights' noise σ)
// is estimated from the start's residuals and re-estimated from the refined model's: a new scale
// is taken while it moved by more than kScaleSettled from the one in use (10 %: the scale then
// changes the optimum by far less than the noise does), for at most kMaxScaleRounds refinements
// (the start's residuals overstate the noise of a poor start; one re-estimate from the refined
// model is normally the last).
constexpr double kScaleSettled = 0.10;
constexpr int kMaxScaleRounds = 3;
// That loop, for both paths: refine(round) runs refinement round = 1, 2, ... with the scale in
// use; moved() re-estimates the scale from its result and returns the largest relative change;
// take() makes the estimate the scale in use. Returns the refinements run and why it stopped.
template <typename Refine, typename Moved, typename Take>
ScaleLoopReport RefineUntilScaleSettles(Refine refine, Moved moved, Take take) {
  for (int round = 1;; ++round) {
    refine(round);
    const double change = moved();
    const bool settled = !(change > kScaleSettled);
    if (settled || round >= kMaxScaleRounds) return {round, change, settled};
    take();
  }
}

// Largest number of whole-sample candidates the delay search ranks (each is one subspace
// identification). 200: 20 ms at 10 kHz, two orders of magnitude above the drives' latencies,
// and a search of at most a few seconds on the records of this rig.
constexpr int kMaxDelayCandidates = 200;

// 1.4826·MAD (the noise σ a Gaussian sample's MAD estimates, unaffected by a few outliers) of
// the values; 0 when there are none.
double RobustSigma(const Eigen::Ref<const Eigen::VectorXd>& values);

// One record's residuals y − ŷ (N × outputs) with where its samples lie in time.
struct ResidualRecord {
  std::string source;
  double start_time_s = 0, sample_time_s = 0;
  Eigen::MatrixXd residual;
};
// Samples whose residual is more than threshold_sigmas robust σ (per output, pooled over the
// records) from the median. The noise σ reported is the first output's.
// A few glitches are at most this share of the samples (0.5 %); beyond it the excursions are the
// residuals' own heavy tails (DaISy flutter, order 5: 9.5 % beyond 6 σ), not glitches.
constexpr double kMaxGlitchFraction = 0.005;
OutlierReport FindOutliers(const std::vector<ResidualRecord>& records, double threshold_sigmas);
// The report's warning (empty when there are none).
std::string OutlierWarning(const OutlierReport& outliers, RobustLoss loss);

// The fit 100·(1 − ‖y − ŷ‖ / ‖y − ȳ‖) of records added one by one (each about its own mean), per
// output and pooled over the outputs: the one definition behind every fit percent of a pipeline
// (the subspace start's, the estimation fit, the prediction-error fits).
class PooledFit {
 public:
  void Add(const Eigen::Ref<const Eigen::MatrixXd>& y,
           const Eigen::Ref<const Eigen::MatrixXd>& yhat);
  double Percent(Eigen::Index output) const;
  double PooledPercent() const;
  double SquaredError() const;  // Σ‖y − ŷ‖² over the records and outputs
  Eigen::Index outputs() const { return sse_.size(); }

 private:
  Eigen::VectorXd sse_, sst_;
};

// Step 4a of both paths: the fits and residual tests of every estimation record (the model's
// output estimation_yhat(e) from the record's estimated initial state) and validation record
// (validation_yhat(v), initial state by least squares), the fit per output pooled over the
// estimation records and the worst validation record's per output (the scalar fields: the worst
// output), and the outliers of all residuals. Returns the AIC N·p·ln(SSE / (N·p)) + 2·parameters
// (the initial states counted among the parameters).
template <typename LogT, typename EstimationYhat, typename ValidationYhat>
double EvaluateFits(const std::vector<LogT>& logs, const std::vector<LogT>& validation,
                    int parameters, const IdentifyOptions& o, EstimationYhat estimation_yhat,
                    ValidationYhat validation_yhat, IdentifySummary* sum) {
  const Eigen::Index p = logs.front().y.cols();
  std::vector<ResidualRecord> records;
  PooledFit fit;
  for (size_t e = 0; e < logs.size(); ++e) {
    const LogT& l = logs[e];
    const auto yhat = estimation_yhat(e);
    sum->estimation.push_back(EvaluateRecord(l, yhat, o.correlation_lags));
    fit.Add(l.y, yhat);
    records.push_back({l.source, l.start_time_s, l.sample_time_s, l.y - yhat});
  }
  sum->estimation_output_percent.clear();
  for (Eigen::Index j = 0; j < p; ++j) sum->estimation_output_percent.push_back(fit.Percent(j));
  sum->estimation_percent = *std::min_element(sum->estimation_output_percent.begin(),
                                              sum->estimation_output_percent.end());
  for (const auto& v : validation) {
    const auto yhat = validation_yhat(v);
    const ExperimentFit f = EvaluateRecord(v, yhat, o.correlation_lags);
    if (sum->validation_output_percent.empty())
      sum->validation_output_percent = f.output_fit_percent;
    for (Eigen::Index j = 0; j < p; ++j) {
      sum->validation_output_percent[j] =
          std::min(sum->validation_output_percent[j], f.output_fit_percent[j]);
    }
    if (std::isnan(sum->validation_percent) || f.fit_percent < sum->validation_percent) {
      sum->validation_percent = f.fit_percent;
    }
    sum->validation.push_back(f);
    records.push_back({v.source, v.start_time_s, v.sample_time_s, v.y - yhat});
  }
  sum->outliers = FindOutliers(records, o.outlier_threshold_sigmas);
  const double Np = static_cast<double>(sum->estimation_samples) * static_cast<double>(p);
  return Np * std::log(std::max(fit.SquaredError(), 1e-300) / Np) + 2.0 * parameters;
}

// A start whose short refinement converged to the cost of an earlier-ranked converged one within
// this relative difference is at the same optimum (the refinement's function tolerance is 1e-10:
// one optimum's costs agree far closer, two optima's rarely do), and its full refinement, from
// the same model and the same noise estimates, would repeat the other's (identify_bench's 4x4
// order-6 case: all eight starts end at one cost).
constexpr double kSameOptimumRelativeCost = 1e-8;

// The one rule choosing the starts refined fully: the ranked starts (RankStarts) in order, up to
// max_starts of them, skipping a start whose short refinement converged (converged[k]) to the
// cost of one already chosen (kSameOptimumRelativeCost).
std::vector<int> FullRefinementStarts(const std::vector<int>& ranked,
                                      const std::vector<bool>& converged, int max_starts,
                                      const std::vector<StartCandidate>& starts);

// Start `index` is the identification's: marked selected and named in the summary.
void MarkSelected(int index, IdentifySummary* sum);

// The refinement's report when --no-refine skipped it.
void MarkRefinementSkipped(IdentifySummary* sum);

// The one comparison of fully refined starts: refine_fully(k, &trial) refines start k fully into
// a copy of the summary (its refinement fields) and returns {fitted, criterion}; a
// ComputationError becomes start k's failure. The least criterion wins (recorded per start as
// StartCandidate::full_criterion when finite; a lone start needs none: NaN); the winner's
// refinement fields become the summary's and it is marked selected. ComputationError (the last
// failure) when every full refinement fails.
template <typename Fitted, typename RefineFully>
Fitted RefineChosenStarts(const std::vector<int>& chosen, RefineFully refine_fully,
                          IdentifySummary* sum) {
  Fitted best{};
  IdentifySummary best_sum;
  int best_index = -1;
  double best_criterion = std::numeric_limits<double>::infinity();
  std::string failure;
  for (int k : chosen) {
    IdentifySummary trial = *sum;
    try {
      auto [fitted, criterion] = refine_fully(k, &trial);
      if (std::isfinite(criterion)) sum->starts[k].full_criterion = criterion;
      if (best_index < 0 || criterion < best_criterion) {
        best_criterion = criterion;
        best = std::move(fitted);
        best_sum = std::move(trial);
        best_index = k;
      }
    } catch (const ComputationError& e) {
      failure = e.what();
      sum->starts[k].failure = failure;
    }
  }
  if (best_index < 0) throw ComputationError(failure);
  best_sum.starts = std::move(sum->starts);
  *sum = std::move(best_sum);
  MarkSelected(best_index, sum);
  return best;
}

// One order's identification, the one sequence of both paths: the summary's sizes, the subspace
// starts (1-2), their short refinements, ranked (RankStarts), the starts refined fully chosen
// (FullRefinementStarts) and compared (RefineChosenStarts), or --no-refine's default start (3),
// the steps after the refinement (3b), then the model, its fits, the data checks, the statistics
// and the warnings (4), each step timed. The inputs' excited band (of the first record) sizes the
// subspace decimation and is what the excitation warning checks the poles against. `Path` is the
// model structure's side of every step: SisoPath (identify.cc: ModelStructure and refine.cc) and
// MimoPath (identify_mimo.cc: MimoStructure and mimo_refine.cc), each with
//   Candidate, Start, Fitted (types); kFullyRefinedStarts; logs, validation, o, input_names,
//   stable_structure (members);
//   Starts(band, sum) -> std::vector<Start>; ReportDefaultStart(start, sum);
//   PrepareRefinement(starts, sum); ShortRefine(start, &fitted, &converged) -> cost;
//   Unrefined(start) -> Fitted; RefineFully(start, candidate, from, trial) -> {Fitted, criterion};
//   AfterRefinement(&fitted, sum); Model(fitted) -> StateSpaceModel;
//   EvaluateFits(fitted, sum) -> AIC; Statistics(fitted, model, sum);
//   StartWarning(fitted) -> string; Keep(fitted, &candidate).
template <typename Path>
typename Path::Candidate IdentifyOrderSteps(Path& path) {
  using Fitted = typename Path::Fitted;
  const auto t_start = std::chrono::steady_clock::now();
  typename Path::Candidate c;
  IdentifySummary& sum = c.summary;
  const auto& logs = path.logs;
  sum.order = path.order;
  sum.time_domain = path.o.time_domain;
  sum.sample_time_s = logs.front().sample_time_s;
  sum.num_inputs = static_cast<int>(logs.front().u.cols());
  sum.num_outputs = static_cast<int>(logs.front().y.cols());
  for (const auto& l : logs) sum.estimation_samples += l.num_samples();

  // ---- 1-2. Subspace starts ----
  const auto t_sub = std::chrono::steady_clock::now();
  const ExcitedBand band = InputsExcitedBand(logs.front().u, sum.sample_time_s);
  const auto starts = path.Starts(band, &sum);
  path.ReportDefaultStart(starts[FirstUsableStart(sum.starts)], &sum);
  sum.subspace_seconds = SecondsSince(t_sub);

  // ---- 3. Refinement ----
  const auto t_ref = std::chrono::steady_clock::now();
  Fitted f;
  if (!path.o.refine) {
    const int k = FirstUsableStart(sum.starts);
    f = path.Unrefined(starts[k]);
    MarkSelected(k, &sum);
    MarkRefinementSkipped(&sum);
  } else {
    path.PrepareRefinement(starts, &sum);
    std::vector<Fitted> short_refined(starts.size());
    std::vector<bool> converged(starts.size(), false);
    const auto short_refine = [&](int i) {
      bool conv = false;
      const double cost = path.ShortRefine(starts[i], &short_refined[i], &conv);
      converged[i] = conv;
      return cost;
    };
    const std::vector<int> chosen =
        FullRefinementStarts(RankStarts(true, short_refine, &sum.starts), converged,
                             Path::kFullyRefinedStarts, sum.starts);
    const auto refine_fully = [&](int k, IdentifySummary* trial) {
      const bool was_short_refined = std::isfinite(sum.starts[k].refined_cost);
      return path.RefineFully(starts[k], sum.starts[k],
                              was_short_refined ? short_refined[k] : path.Unrefined(starts[k]),
                              trial);
    };
    f = RefineChosenStarts<Fitted>(chosen, refine_fully, &sum);
  }
  sum.refinement_seconds = SecondsSince(t_ref);
  path.AfterRefinement(&f, &sum);

  // ---- 4. Validation ----
  const auto t_val = std::chrono::steady_clock::now();
  c.model = path.Model(f);
  c.aic = path.EvaluateFits(f, &sum);
  CheckDataAgainstModel(logs, path.validation, sum.sample_time_s, path.input_names, c.model,
                        path.stable_structure, &sum);
  path.Statistics(f, c.model, &sum);
  const std::string excitation = ExcitationWarning(c.model, band, sum.num_inputs);
  if (!excitation.empty()) sum.warnings.push_back(excitation);
  const std::string poorly = PoorlyDeterminedWarning(sum, path.o);
  if (!poorly.empty()) sum.warnings.push_back(poorly);
  ClippingWarnings(logs, path.validation, &sum);
  const std::string outliers = OutlierWarning(sum.outliers, sum.robust.loss);
  if (!outliers.empty()) sum.warnings.push_back(outliers);
  const std::string start = path.StartWarning(f);
  if (!start.empty()) sum.warnings.push_back(start);
  const std::string unconverged = ConvergenceWarning(path.o, sum);
  if (!unconverged.empty()) sum.warnings.push_back(unconverged);
  sum.validation_seconds = SecondsSince(t_val);
  sum.total_seconds = SecondsSince(t_start);
  sum.run = true;
  path.Keep(f, &c);
  return c;
}

}  // namespace vsds::identify
