#pragma once
// Steps the SISO (identify.cc) and MIMO (identify_mimo.cc) pipelines share: timing and number
// formatting for the reports, one-line library messages, the data checks against the model, the
// bounds of the options against the data, the robust noise scale and the outlier report.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "common/state_space.h"
#include "identify/identify.h"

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

// The fields of a record both log types share (ingest::Log, MimoLog); the caller adds the
// channel names and offsets.
template <typename LogT>
RecordInfo RecordCommon(const LogT& l) {
  RecordInfo r;
  r.source = l.source;
  r.format = l.format;
  r.samples = l.num_samples();
  r.raw_samples = l.raw_samples;
  r.sample_time_s = l.sample_time_s;
  r.detrend = l.detrend;
  r.decimation = l.decimation;
  return r;
}

// Every size, delay and count of the options bounded against the data (the shortest estimation
// record, its channels and sample time) before any of them sizes an allocation or a loop:
// InputError naming the option's flag and the bound. Options valid on their own (IsValid) can
// still ask for more than the records hold.
void CheckOptionsAgainstData(const IdentifyOptions& options, int shortest_samples, int inputs,
                             int outputs, double sample_time_s);

// The one failed-start policy of the SISO and MIMO paths: a start that cannot be computed, or
// whose cost is not finite, is recorded with its failure (StartCandidate::failure) and skipped,
// unless it is the only start (its own error is then the identification's); the first usable
// start is the default (the report's subspace fit, the single start, the --no-refine model, and
// the fallback when every short refinement fails). This returns its index; ComputationError
// naming the first failure when no start is usable.
int FirstUsableStart(const std::vector<StartCandidate>& starts);

// The warning that the poles' relative standard deviations exceed
// options.poorly_determined_relative_std, or that the covariance is missing (empty otherwise).
std::string PoorlyDeterminedWarning(const IdentifySummary& sum, const IdentifyOptions& options);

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

}  // namespace vsds::identify
