#include "identify/internal/pipeline.h"

#include <cmath>
#include <complex>
#include <cstdio>
#include <set>

#include "common/error.h"
#include "common/text.h"
#include "identify/internal/report_json.h"
#include "identify/validation.h"

namespace vsds::identify {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Fmt(const char* format, double v) { return FormatNumber(format, v); }

std::string OneLine(const std::string& message) {
  std::string s;
  bool blank = false;
  for (char c : message) {
    const bool space = c == '\n' || c == '\r' || c == '\t' || c == ' ';
    if (space) {
      blank = !s.empty();
      continue;
    }
    if (blank) s += ' ';
    blank = false;
    s += c;
  }
  return s;
}

void CheckValidationCoverage(const std::vector<Eigen::MatrixXd>& est_u,
                             const std::vector<Eigen::MatrixXd>& val_u, double ts,
                             const std::vector<std::string>& input_names, IdentifySummary* sum) {
  VSDS_CHECK(val_u.size() == sum->validation.size(), "CheckValidationCoverage: record count");
  for (size_t i = 0; i < val_u.size(); ++i) {
    ExperimentFit& f = sum->validation[i];
    f.coverage = CompareExcitation(est_u, val_u[i], ts);
    f.coverage_checked = true;
    const std::string w = ExcitationCoverageWarning(f.source, f.coverage, input_names);
    if (!w.empty()) sum->warnings.push_back(w);
  }
}

namespace {
// The fields of a record both log types share; the caller adds the channel names and offsets.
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
}  // namespace

RecordInfo RecordOf(const ingest::Log& l) {
  RecordInfo r = RecordCommon(l);
  r.worst_sampling_deviation_samples = l.worst_sampling_deviation;
  r.inputs = {l.input_name};
  r.outputs = {l.output_name};
  r.input_offsets = {l.input_offset};
  r.output_offsets = {l.output_offset};
  return r;
}

RecordInfo RecordOf(const MimoLog& l) {
  RecordInfo r = RecordCommon(l);
  r.inputs = l.input_names;
  r.outputs = l.output_names;
  r.input_offsets = l.input_offsets;
  r.output_offsets = l.output_offsets;
  return r;
}

IdentifyResult FinishResult(StateSpaceModel model, IdentifySummary summary,
                            const IdentifyOptions& o, std::vector<RecordInfo> estimation,
                            std::vector<RecordInfo> validation,
                            std::chrono::steady_clock::time_point t0) {
  IdentifyResult result;
  result.model = std::move(model);
  result.summary = std::move(summary);
  result.summary.total_seconds = SecondsSince(t0);
  result.summary.options = o;
  result.summary.estimation_data = std::move(estimation);
  result.summary.validation_data = std::move(validation);
  AttachReport(result.summary, &result.model);
  const std::string problem = result.model.Validate();
  if (!problem.empty()) throw ComputationError("identify produced an invalid model: " + problem);
  return result;
}

void CheckRecordMatches(const std::string& source, double ts, Eigen::Index inputs,
                        Eigen::Index outputs, double ts0, Eigen::Index inputs0,
                        Eigen::Index outputs0) {
  // Relative 1e-6: logs of one rig at one rate agree to the digits their time stamps carry.
  constexpr double kSampleTimeRelTol = 1e-6;
  if (std::abs(ts - ts0) > kSampleTimeRelTol * ts0) {
    throw InputError(source + ": sample time " + Fmt("%.9g", ts) +
                     " s differs from the first estimation log's " + Fmt("%.9g", ts0) +
                     " s (one model needs one sample time; resample or decimate)");
  }
  if (inputs != inputs0 || outputs != outputs0) {
    throw InputError(source + ": has " + std::to_string(inputs) + " inputs and " +
                     std::to_string(outputs) + " outputs, the first estimation log " +
                     std::to_string(inputs0) + " and " + std::to_string(outputs0));
  }
}

void CheckOptionsAgainstData(const IdentifyOptions& o, int shortest, int inputs, int outputs,
                             double ts) {
  const double record_s = shortest * ts;
  // Block rows s: the Hankel matrices need N − 2s + 1 columns for 2s(m + p) rows, so s can be at
  // most (N + 1) / (2(m + p + 1)) on the shortest record.
  const long long max_block_rows =
      (static_cast<long long>(shortest) + 1) / (2LL * (inputs + outputs + 1));
  if (o.subspace.block_rows > max_block_rows) {
    throw InputError("identify: --block-rows " + std::to_string(o.subspace.block_rows) +
                     ": the shortest estimation record (" + std::to_string(shortest) +
                     " samples) allows at most " + std::to_string(max_block_rows) +
                     " block rows (samples + 1 >= 2 * block rows * (inputs + outputs + 1))");
  }
  // A delay beyond half the record leaves less than half of it with any input response: no
  // model can be told from such data. The comparison is in seconds, before any conversion to a
  // sample count (1e300 s would overflow it).
  const double max_delay_s = 0.5 * record_s;
  if (!o.estimate_input_delay && o.input_delay_s > max_delay_s) {
    throw InputError("identify: --input-delay " + Fmt("%.6g", o.input_delay_s) +
                     " s: longer than half the shortest estimation record (" +
                     Fmt("%.6g", record_s) + " s), so the input would hardly reach the output");
  }
  if (o.estimate_input_delay) {
    if (o.max_input_delay_s > max_delay_s) {
      throw InputError("identify: --max-input-delay " + Fmt("%.6g", o.max_input_delay_s) +
                       " s: longer than half the shortest estimation record (" +
                       Fmt("%.6g", record_s) + " s)");
    }
    const double candidates = std::floor(o.max_input_delay_s / ts + 1e-9) + 1;
    if (candidates > kMaxDelayCandidates) {
      throw InputError("identify: --max-input-delay " + Fmt("%.6g", o.max_input_delay_s) +
                       " s is " + Fmt("%.0f", candidates) + " whole-sample candidates at Ts " +
                       Fmt("%.6g", ts) + " s; at most " + std::to_string(kMaxDelayCandidates) +
                       " are searched (give the delay with --input-delay, or decimate)");
    }
  }
  if (o.subspace_decimation > 0 && shortest / o.subspace_decimation < 2 * (inputs + outputs + 1)) {
    throw InputError("identify: subspace decimation " + std::to_string(o.subspace_decimation) +
                     " leaves too few samples of the shortest record (" + std::to_string(shortest) +
                     ")");
  }
}

ExcitedBand InputsExcitedBand(const Eigen::Ref<const Eigen::MatrixXd>& u, double sample_time_s) {
  ExcitedBand band;
  for (Eigen::Index k = 0; k < u.cols(); ++k) {
    double lo = 0, hi = 0;
    InputExcitedBand(u.col(k), sample_time_s, &lo, &hi);
    band.lo_hz = k == 0 ? lo : std::min(band.lo_hz, lo);
    band.hi_hz = k == 0 ? hi : std::max(band.hi_hz, hi);
  }
  return band;
}

std::string ExcitationWarning(const StateSpaceModel& model, const ExcitedBand& band, int inputs) {
  for (double f : PoleFrequenciesHz(model)) {
    if (f > 2.0 * band.hi_hz || f < 0.5 * band.lo_hz) {
      return std::string("excitation: ") +
             (inputs > 1 ? "the inputs excite " : "the input excites ") + Fmt("%.3g", band.lo_hz) +
             "-" + Fmt("%.3g", band.hi_hz) + " Hz (99 % of " + (inputs > 1 ? "their" : "its") +
             " power) but the model has a pole at " + Fmt("%.3g", f) +
             " Hz outside that band: that pole is extrapolated, not measured";
    }
  }
  return "";
}

int SubspaceDecimation(const IdentifyOptions& o, double ts, int shortest, double band_hi_hz) {
  if (o.time_domain != TimeDomain::kContinuous) return 1;
  int decimation = o.subspace_decimation;
  if (decimation <= 0) {
    const double nyquist = 0.5 / ts;
    // Factor 10 between the decimated Nyquist frequency and the excited band keeps the plant's
    // response in the band (and the poles the band can reveal) well inside the decimated range.
    constexpr double kNyquistOverBand = 10.0;
    constexpr int kMaxAutoDecimation = 10;
    decimation = std::clamp(static_cast<int>(nyquist / (kNyquistOverBand * band_hi_hz)), 1,
                            kMaxAutoDecimation);
  }
  // Keep enough decimated samples for the Hankel matrices.
  constexpr int kMinDecimatedSamples = 400;
  while (decimation > 1 && shortest / decimation < kMinDecimatedSamples) --decimation;
  return decimation;
}

bool UseMultiStart(const IdentifyOptions& o, int estimation_samples) {
  return o.multi_start && (o.force_multi_start || estimation_samples <= o.multi_start_max_samples);
}

std::vector<StartSpec> StartSpecs(const SubspaceOptions& so, const IdentifyOptions& o, int order,
                                  int p, int estimation_samples, bool bd_regression) {
  const int s0 = so.block_rows > 0 ? so.block_rows : std::max(10, (2 * order + 2 + p - 1) / p);
  const auto at = [&](int block_rows) {
    SubspaceOptions v = so;
    v.block_rows = block_rows;
    return v;
  };
  std::vector<StartSpec> specs{{at(s0), "PO-MOESP s=" + std::to_string(s0)}};
  const bool multi_start = UseMultiStart(o, estimation_samples);
  if (o.multi_start && !multi_start) {
    specs.front().label += " (single start: " + std::to_string(estimation_samples) + " samples > " +
                           std::to_string(o.multi_start_max_samples) + ")";
  }
  if (!multi_start) return specs;
  const int s_min = order / p + 2;
  std::set<int> seen{s0};
  for (int sv : {static_cast<int>(std::lround(1.5 * s0)),
                 std::max(s_min, static_cast<int>(std::lround(0.6 * s0)))}) {
    if (seen.insert(sv).second) specs.push_back({at(sv), "PO-MOESP s=" + std::to_string(sv)});
  }
  StartSpec weighted{at(s0), "N4SID-weighted s=" + std::to_string(s0)};
  weighted.options.ac_weighting = AcWeighting::kN4sid;
  specs.push_back(weighted);
  if (bd_regression) {
    StartSpec bd{at(s0), "PO-MOESP s=" + std::to_string(s0) + ", N4SID B,D"};
    bd.options.bd_method = BdMethod::kN4sid;
    specs.push_back(bd);
  }
  return specs;
}

int FirstUsableStart(const std::vector<StartCandidate>& starts) {
  for (size_t i = 0; i < starts.size(); ++i) {
    if (starts[i].failure.empty()) return static_cast<int>(i);
  }
  throw ComputationError("identify: no subspace start could be computed: " +
                         (starts.empty() ? std::string("no starts") : starts.front().failure));
}

std::vector<int> FullRefinementStarts(const std::vector<int>& ranked,
                                      const std::vector<bool>& converged, int max_starts,
                                      const std::vector<StartCandidate>& starts) {
  const auto repeats_an_optimum = [&](const std::vector<int>& chosen, int k) {
    if (!converged[k]) return false;
    for (int c : chosen) {
      const double a = starts[c].refined_cost, b = starts[k].refined_cost;
      if (converged[c] && std::abs(a - b) <= kSameOptimumRelativeCost * std::abs(a)) return true;
    }
    return false;
  };
  std::vector<int> chosen;
  for (size_t i = 0; i < ranked.size() && static_cast<int>(chosen.size()) < max_starts; ++i) {
    if (!repeats_an_optimum(chosen, ranked[i])) chosen.push_back(ranked[i]);
  }
  return chosen;
}

void MarkSelected(int index, IdentifySummary* sum) {
  sum->starts[index].selected = true;
  sum->winning_start = sum->starts[index].label;
}

void MarkRefinementSkipped(IdentifySummary* sum) {
  sum->refinement.termination = "refinement skipped";
  sum->refinement.covariance_message = "refinement skipped";
}

RefineOptions ShortRefineOptions(const RefineOptions& ro, const IdentifyOptions& o) {
  RefineOptions r = ro;
  r.max_iterations = o.multi_start_iterations;
  r.polish_max_iterations = o.multi_start_iterations;
  r.compute_covariance = false;
  return r;
}

std::string PoorlyDeterminedWarning(const IdentifySummary& sum, const IdentifyOptions& o) {
  bool poorly = false;
  for (const auto& pe : sum.poles) {
    if (!(pe.relative_std <= o.poorly_determined_relative_std)) poorly = true;
  }
  if (!poorly || !o.refine) return "";
  return std::string("poles poorly determined: ") +
         (sum.refinement.covariance_ok
              ? "relative standard deviation above " +
                    Fmt("%.0f", 100 * o.poorly_determined_relative_std) + " %"
              : "parameter covariance unavailable (" + sum.refinement.covariance_message + ")") +
         "; do not design a controller on these pole locations without better excitation";
}

ExperimentFit EvaluateRecord(const std::string& source, double ts,
                             const Eigen::Ref<const Eigen::MatrixXd>& u,
                             const Eigen::Ref<const Eigen::MatrixXd>& y,
                             const Eigen::Ref<const Eigen::MatrixXd>& yhat, int lags) {
  ExperimentFit f;
  f.source = source;
  f.samples = static_cast<int>(y.rows());
  f.sample_time_s = ts;
  const Eigen::MatrixXd res = y - yhat;
  const int p = static_cast<int>(y.cols()), m = static_cast<int>(u.cols());
  for (int o = 0; o < p; ++o) {
    f.output_fit_percent.push_back(FitPercent(y.col(o), yhat.col(o)));
    f.output_whiteness.push_back(ResidualWhitenessTest(res.col(o), lags));
    for (int k = 0; k < m; ++k) {
      f.output_cross_correlation.push_back(InputResidualTest(u.col(k), res.col(o), lags));
    }
  }
  f.fit_percent = *std::min_element(f.output_fit_percent.begin(), f.output_fit_percent.end());
  f.whiteness = *std::max_element(f.output_whiteness.begin(), f.output_whiteness.end(),
                                  [](const auto& a, const auto& b) { return a.worst < b.worst; });
  f.cross_correlation = *std::max_element(
      f.output_cross_correlation.begin(), f.output_cross_correlation.end(),
      [](const auto& a, const auto& b) { return a.worst / a.band < b.worst / b.band; });
  return f;
}

void PooledFit::Add(const Eigen::Ref<const Eigen::MatrixXd>& y,
                    const Eigen::Ref<const Eigen::MatrixXd>& yhat) {
  if (sse_.size() == 0) {
    sse_ = Eigen::VectorXd::Zero(y.cols());
    sst_ = Eigen::VectorXd::Zero(y.cols());
  }
  VSDS_CHECK(y.cols() == sse_.size() && yhat.cols() == y.cols() && yhat.rows() == y.rows(),
             "PooledFit: record shapes differ");
  for (Eigen::Index j = 0; j < y.cols(); ++j) {
    sse_[j] += (y.col(j) - yhat.col(j)).squaredNorm();
    sst_[j] += (y.col(j).array() - y.col(j).mean()).square().sum();
  }
}

double PooledFit::Percent(Eigen::Index j) const {
  return 100.0 * (1.0 - std::sqrt(sse_[j] / sst_[j]));
}

double PooledFit::SquaredError() const {
  double sse = 0;
  for (Eigen::Index j = 0; j < sse_.size(); ++j) sse += sse_[j];
  return sse;
}

double PooledFit::PooledPercent() const {
  double sst = 0;
  for (Eigen::Index j = 0; j < sst_.size(); ++j) sst += sst_[j];
  return 100.0 * (1.0 - std::sqrt(SquaredError() / sst));
}

namespace {

// The poles of A with their standard deviations (PoleAndGainStatistics).
void PoleStatistics(const ModelSensitivity& ms, TimeDomain a_domain, TimeDomain shown, double ts,
                    const Eigen::MatrixXd& cov, bool cov_ok, IdentifySummary* sum) {
  const int n = static_cast<int>(ms.A.rows()), P = static_cast<int>(ms.dA.size());
  Eigen::EigenSolver<Eigen::MatrixXd> es(ms.A);
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  const bool have_cov = cov_ok && lu.isInvertible();
  Eigen::MatrixXcd Vinv;
  if (have_cov) Vinv = lu.inverse();
  const bool to_continuous = a_domain == TimeDomain::kDiscrete && shown == TimeDomain::kContinuous;
  sum->poles.clear();
  for (int i = 0; i < n; ++i) {
    std::complex<double> sc = lam[i], pole = lam[i];
    if (a_domain == TimeDomain::kDiscrete) {
      const std::complex<double> z = std::abs(lam[i]) > 0 ? lam[i] : std::complex<double>(1e-300);
      sc = std::log(z) / ts;
      if (to_continuous) pole = sc;
    }
    PoleEstimate pe;
    pe.real = pole.real();
    pe.imag = pole.imag();
    pe.natural_frequency_hz = std::abs(sc) / (2 * M_PI);
    pe.damping_ratio = std::abs(sc) > 0 ? -sc.real() / std::abs(sc) : 1.0;
    if (have_cov) {
      Eigen::RowVectorXd jr(P), ji(P);
      for (int k = 0; k < P; ++k) {
        std::complex<double> d =
            (Vinv.row(i) * ms.dA[k].cast<std::complex<double>>() * V.col(i))(0, 0);
        if (to_continuous) d /= lam[i] * ts;  // ds = dz / (z Ts)
        jr[k] = d.real();
        ji[k] = d.imag();
      }
      const double vr = (jr * cov * jr.transpose())(0, 0);
      const double vi = (ji * cov * ji.transpose())(0, 0);
      pe.std_real = std::sqrt(std::max(vr, 0.0));
      pe.std_imag = std::sqrt(std::max(vi, 0.0));
      pe.relative_std = std::sqrt(std::max(vr + vi, 0.0)) / std::max(std::abs(pole), 1e-300);
    }
    sum->poles.push_back(pe);
  }
}

}  // namespace

void PoleAndGainStatistics(const ModelSensitivity& ms, TimeDomain a_domain, TimeDomain shown,
                           double ts, const Eigen::MatrixXd& cov, bool cov_ok,
                           IdentifySummary* sum) {
  PoleStatistics(ms, a_domain, shown, ts, cov, cov_ok, sum);
  const Eigen::Index n = ms.A.rows(), m = ms.B.cols(), p = ms.C.rows();
  const int P = static_cast<int>(ms.dA.size());
  const Eigen::MatrixXd M = a_domain == TimeDomain::kContinuous
                                ? Eigen::MatrixXd(-ms.A)
                                : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) - ms.A);
  Eigen::FullPivLU<Eigen::MatrixXd> mlu(M);
  if (!mlu.isInvertible()) return;
  const Eigen::MatrixXd W = M.transpose().fullPivLu().solve(ms.C.transpose()).transpose();
  sum->dc_gain_matrix.resize(p, m);
  if (cov_ok) sum->dc_gain_matrix_std.resize(p, m);
  for (Eigen::Index k = 0; k < m; ++k) {
    // A matrix right-hand side (FullPivLU solves in the right-hand side's type): the blocked
    // triangular solve every column of B went through when the SISO and MIMO paths had their own.
    const Eigen::MatrixXd b = ms.B.col(k);
    const Eigen::VectorXd x = mlu.solve(b);
    for (Eigen::Index o = 0; o < p; ++o) {
      const Eigen::RowVectorXd w = W.row(o);
      sum->dc_gain_matrix(o, k) = ms.C.row(o).dot(x) + ms.D(o, k);
      if (!cov_ok) continue;
      Eigen::RowVectorXd j(P);
      for (int q = 0; q < P; ++q) {
        j[q] = ms.dC[q].row(o).dot(x) + w.dot(ms.dB[q].col(k)) + (w * ms.dA[q] * x)(0, 0) +
               ms.dD[q](o, k);
      }
      sum->dc_gain_matrix_std(o, k) = std::sqrt(std::max((j * cov * j.transpose())(0, 0), 0.0));
    }
  }
  sum->dc_gain = sum->dc_gain_matrix(0, 0);
  if (cov_ok) sum->dc_gain_std = sum->dc_gain_matrix_std(0, 0);
}

std::string ClippingWarning(const std::string& source, const Eigen::Ref<const Eigen::MatrixXd>& y,
                            int j, const std::vector<std::string>& names) {
  double frac = 0;
  if (!LooksClipped(y.col(j), &frac)) return "";
  const std::string which = y.cols() == 1 ? std::string("the output") : "output " + names[j];
  return source + ": " + which + " appears clipped (" + Fmt("%.2g", 100 * frac) +
         " % of samples at its extremes): saturation is not linear dynamics";
}

std::string ConvergenceWarning(const IdentifyOptions& o, const IdentifySummary& sum) {
  if (!o.refine || sum.refinement.converged || o.noise_model != NoiseModel::kOutputError) return "";
  return "refinement stopped before convergence: " + sum.refinement.termination;
}

double RobustSigma(const Eigen::Ref<const Eigen::VectorXd>& values) {
  if (values.size() == 0) return 0.0;
  std::vector<double> v(values.data(), values.data() + values.size());
  const auto median = [](std::vector<double>* x) {
    const size_t mid = x->size() / 2;
    std::nth_element(x->begin(), x->begin() + mid, x->end());
    double m = (*x)[mid];
    if (x->size() % 2 == 0) m = 0.5 * (m + *std::max_element(x->begin(), x->begin() + mid));
    return m;
  };
  const double med = median(&v);
  for (double& x : v) x = std::abs(x - med);
  // 1.4826 = 1/Φ⁻¹(3/4): the MAD of Gaussian noise times this is its standard deviation.
  constexpr double kMadToSigma = 1.482602218505602;
  return kMadToSigma * median(&v);
}

OutlierReport FindOutliers(const std::vector<ResidualRecord>& records, double threshold) {
  OutlierReport rep;
  rep.checked = true;
  rep.threshold_sigmas = threshold;
  if (records.empty()) return rep;
  const Eigen::Index p = records.front().residual.cols();
  Eigen::Index total = 0;
  for (const auto& r : records) total += r.residual.rows();
  std::vector<double> sigma(p), center(p);
  for (Eigen::Index o = 0; o < p; ++o) {
    Eigen::VectorXd all(total);
    Eigen::Index k = 0;
    for (const auto& r : records) {
      all.segment(k, r.residual.rows()) = r.residual.col(o);
      k += r.residual.rows();
    }
    std::vector<double> v(all.data(), all.data() + all.size());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    center[o] = v[v.size() / 2];
    sigma[o] = RobustSigma(all);
  }
  rep.noise_sigma = sigma[0];
  for (const auto& r : records) {
    for (Eigen::Index k = 0; k < r.residual.rows(); ++k) {
      double worst = 0, worst_residual = 0;
      for (Eigen::Index o = 0; o < p; ++o) {
        if (!(sigma[o] > 0)) continue;
        const double z = std::abs(r.residual(k, o) - center[o]) / sigma[o];
        if (z > worst) {
          worst = z;
          worst_residual = r.residual(k, o);
        }
      }
      if (!(worst > threshold)) continue;
      ++rep.count;
      if (static_cast<int>(rep.samples.size()) < kMaxListedOutliers) {
        rep.samples.push_back({r.source, static_cast<int>(k),
                               r.start_time_s + static_cast<double>(k) * r.sample_time_s,
                               worst_residual, worst});
      }
    }
  }
  if (rep.count > kMaxGlitchFraction * static_cast<double>(total)) rep.samples.clear();
  return rep;
}

std::string OutlierWarning(const OutlierReport& o, RobustLoss loss) {
  if (!o.checked || o.count == 0 || o.samples.empty()) return "";
  std::string s = std::to_string(o.count) + " sample" + (o.count == 1 ? "" : "s") +
                  " with a residual beyond " + Fmt("%.3g", o.threshold_sigmas) +
                  " robust sigma (outliers: glitches or corrupted samples) at";
  for (size_t i = 0; i < o.samples.size(); ++i) {
    s += (i ? ", " : " ") + o.samples[i].source + " t = " + Fmt("%.6g", o.samples[i].time_s) + " s";
  }
  if (o.count > static_cast<int>(o.samples.size())) s += ", ...";
  s += loss == RobustLoss::kNone
           ? "; they weigh on the least-squares fit: remove them or refit with --robust-loss "
             "huber"
           : std::string("; the ") + RobustLossToString(loss) + " loss down-weighted them";
  return s;
}

}  // namespace vsds::identify
