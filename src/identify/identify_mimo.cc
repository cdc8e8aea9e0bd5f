// MIMO identification (m inputs, p outputs): loading several channels, multi-start PO-MOESP,
// DDLC output-error refinement (identify/mimo_refine.h), validation per output, reports.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <set>
#include <sstream>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/identify.h"
#include "identify/internal/mimo_refine.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/order_selection.h"
#include "identify/internal/pipeline.h"
#include "identify/internal/report_json.h"

namespace vsds::identify {

namespace {

std::vector<MimoExperiment> Experiments(const std::vector<MimoLog>& logs) {
  std::vector<MimoExperiment> r;
  for (const auto& l : logs) r.emplace_back(l.u, l.y);
  return r;
}

// Σ over experiments of ½‖y − ŷ‖² with x0 estimated by least squares (a start's cost).
double SimulationCost(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                      const Eigen::MatrixXd& D, const std::vector<MimoExperiment>& ex,
                      Eigen::MatrixXd* x0) {
  double cost = 0;
  x0->resize(A.rows(), static_cast<Eigen::Index>(ex.size()));
  for (size_t e = 0; e < ex.size(); ++e) {
    x0->col(e) = EstimateInitialStateMimo(A, B, C, D, ex[e]);
    cost += 0.5 * (SimulateMimo(A, B, C, D, x0->col(e), ex[e].u) - ex[e].y).squaredNorm();
  }
  return cost;
}

struct MimoStart {
  std::string label;
  Eigen::MatrixXd A, B, C, D;  // discrete at the data's sample time
};

struct MimoCandidate {
  StateSpaceModel model;
  IdentifySummary summary;
  double aic = std::numeric_limits<double>::quiet_NaN();
};

// Pole (and its standard deviation from the tangent covariance) of the discrete A, reported in
// the model's time domain (continuous: s = ln z / Ts, dλ_s = dz / (z Ts)).
void MimoPoleStatistics(const MimoStructure& s, const MimoRefineResult& r, TimeDomain domain,
                        double ts, IdentifySummary* sum) {
  const int n = s.n, m = s.m, p = s.p, P = s.ambient_size();
  Eigen::EigenSolver<Eigen::MatrixXd> es(r.A);
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  const bool have_cov = r.covariance_ok && lu.isInvertible();
  Eigen::MatrixXcd Vinv;
  if (have_cov) Vinv = lu.inverse();
  sum->poles.clear();
  for (int i = 0; i < n; ++i) {
    std::complex<double> z = lam[i];
    std::complex<double> sc = std::log(std::abs(z) > 0 ? z : std::complex<double>(1e-300)) / ts;
    const std::complex<double> shown = domain == TimeDomain::kContinuous ? sc : z;
    PoleEstimate pe;
    pe.real = shown.real();
    pe.imag = shown.imag();
    pe.natural_frequency_hz = std::abs(sc) / (2 * M_PI);
    pe.damping_ratio = std::abs(sc) > 0 ? -sc.real() / std::abs(sc) : 1.0;
    if (have_cov) {
      // dλ/dA(j, k) = Vinv(i, j) V(k, i); A(j, k) sits at ambient index k·n + j.
      const std::complex<double> scale =
          domain == TimeDomain::kContinuous ? 1.0 / (z * ts) : std::complex<double>(1.0);
      Eigen::VectorXcd g = Eigen::VectorXcd::Zero(P);
      for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j) g[k * n + j] = scale * Vinv(i, j) * V(k, i);
      const Eigen::RowVectorXcd gt = g.transpose() * r.tangent_basis.cast<std::complex<double>>();
      const Eigen::RowVectorXd gr = gt.real(), gi = gt.imag();
      const double vr = (gr * r.tangent_covariance * gr.transpose())(0, 0);
      const double vi = (gi * r.tangent_covariance * gi.transpose())(0, 0);
      pe.std_real = std::sqrt(std::max(vr, 0.0));
      pe.std_imag = std::sqrt(std::max(vi, 0.0));
      pe.relative_std = std::sqrt(std::max(vr + vi, 0.0)) / std::max(std::abs(shown), 1e-300);
    }
    sum->poles.push_back(pe);
  }
  // DC gain G = C (I − A)⁻¹ B + D (the ZOH equivalent has the continuous model's DC gain).
  const Eigen::MatrixXd M = Eigen::MatrixXd::Identity(n, n) - r.A;
  Eigen::FullPivLU<Eigen::MatrixXd> mlu(M);
  if (!mlu.isInvertible()) return;
  const Eigen::MatrixXd X = mlu.solve(r.B);                                                // n x m
  const Eigen::MatrixXd W = M.transpose().fullPivLu().solve(r.C.transpose()).transpose();  // p x n
  sum->dc_gain_matrix = r.C * X + r.D;
  sum->dc_gain = sum->dc_gain_matrix(0, 0);
  if (!have_cov) return;
  sum->dc_gain_matrix_std.resize(p, m);
  const int cB = n * n, cC = cB + n * m, cD = cC + p * n;
  for (int o = 0; o < p; ++o) {
    for (int k = 0; k < m; ++k) {
      Eigen::VectorXd g = Eigen::VectorXd::Zero(P);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) g[j * n + i] = W(o, i) * X(j, k);
      for (int i = 0; i < n; ++i) g[cB + k * n + i] = W(o, i);
      for (int j = 0; j < n; ++j) g[cC + j * p + o] = X(j, k);
      if (s.fit_d) g[cD + k * p + o] = 1.0;
      const Eigen::RowVectorXd gt = g.transpose() * r.tangent_basis;
      sum->dc_gain_matrix_std(o, k) =
          std::sqrt(std::max((gt * r.tangent_covariance * gt.transpose())(0, 0), 0.0));
    }
  }
  sum->dc_gain_std = sum->dc_gain_matrix_std(0, 0);
}

// Fits, residual tests per output for one record.
ExperimentFit EvaluateRecord(const MimoLog& log, const Eigen::MatrixXd& yhat, int lags) {
  ExperimentFit f;
  f.source = log.source;
  f.samples = log.num_samples();
  f.sample_time_s = log.sample_time_s;
  const Eigen::MatrixXd res = log.y - yhat;
  const int p = static_cast<int>(log.y.cols()), m = static_cast<int>(log.u.cols());
  for (int o = 0; o < p; ++o) {
    f.output_fit_percent.push_back(FitPercent(log.y.col(o), yhat.col(o)));
    f.output_whiteness.push_back(ResidualWhitenessTest(res.col(o), lags));
    for (int k = 0; k < m; ++k) {
      f.output_cross_correlation.push_back(InputResidualTest(log.u.col(k), res.col(o), lags));
    }
  }
  // The scalar fields: the worst output (and the worst tests).
  f.fit_percent = *std::min_element(f.output_fit_percent.begin(), f.output_fit_percent.end());
  f.whiteness = *std::max_element(f.output_whiteness.begin(), f.output_whiteness.end(),
                                  [](const auto& a, const auto& b) { return a.worst < b.worst; });
  f.cross_correlation = *std::max_element(
      f.output_cross_correlation.begin(), f.output_cross_correlation.end(),
      [](const auto& a, const auto& b) { return a.worst / a.band < b.worst / b.band; });
  return f;
}

MimoCandidate IdentifyMimoOrder(const std::vector<MimoLog>& logs, const IdentifyOptions& o,
                                int order, const std::vector<MimoLog>& validation) {
  const auto t_start = std::chrono::steady_clock::now();
  MimoCandidate c;
  IdentifySummary& sum = c.summary;
  const double ts = logs.front().sample_time_s;
  const int m = static_cast<int>(logs.front().u.cols()),
            p = static_cast<int>(logs.front().y.cols());
  MimoStructure s;
  s.n = order;
  s.m = m;
  s.p = p;
  s.fit_d = o.fit_d;
  sum.order = order;
  sum.time_domain = o.time_domain;
  sum.sample_time_s = ts;
  sum.num_inputs = m;
  sum.num_outputs = p;
  for (const auto& l : logs) sum.estimation_samples += l.num_samples();
  const std::vector<MimoExperiment> ex = Experiments(logs);

  // ---- Subspace starts ----
  const auto t_sub = std::chrono::steady_clock::now();
  int decimation = 1;
  if (o.time_domain == TimeDomain::kContinuous) {
    // As the SISO path: decimate heavily oversampled data for the subspace step only.
    double lo = 0, hi = 0;
    InputExcitedBand(logs.front().u.col(0), ts, &lo, &hi);
    constexpr double kNyquistOverBand = 10.0;
    constexpr int kMaxAutoDecimation = 10;
    decimation = o.subspace_decimation > 0
                     ? o.subspace_decimation
                     : std::clamp(static_cast<int>(0.5 / ts / (kNyquistOverBand * hi)), 1,
                                  kMaxAutoDecimation);
    int shortest = logs.front().num_samples();
    for (const auto& l : logs) shortest = std::min(shortest, l.num_samples());
    while (decimation > 1 && shortest / decimation < 400) --decimation;
  }
  std::vector<Eigen::MatrixXd> du(logs.size()), dy(logs.size());
  std::vector<MimoExperiment> sub_ex;
  for (size_t e = 0; e < logs.size(); ++e) {
    if (decimation > 1) {
      // Each channel through the same anti-aliasing decimator (equal output lengths).
      for (int k = 0; k < m; ++k) {
        const Eigen::VectorXd d = ingest::Decimate(logs[e].u.col(k), decimation);
        if (k == 0) du[e].resize(d.size(), m);
        du[e].col(k) = d;
      }
      for (int j = 0; j < p; ++j) {
        const Eigen::VectorXd d = ingest::Decimate(logs[e].y.col(j), decimation);
        if (j == 0) dy[e].resize(d.size(), p);
        dy[e].col(j) = d;
      }
      sub_ex.emplace_back(du[e], dy[e]);
    } else {
      sub_ex.emplace_back(logs[e].u, logs[e].y);
    }
  }
  SubspaceOptions so = o.subspace;
  so.estimate_d = o.fit_d;
  so.bd_method = BdMethod::kSimulation;
  const int s0 = so.block_rows > 0 ? so.block_rows : std::max(10, (2 * order + 2 + p - 1) / p);
  struct Spec {
    int s;
    AcWeighting w;
    std::string label;
  };
  std::vector<Spec> specs{{s0, AcWeighting::kMoesp, "PO-MOESP s=" + std::to_string(s0)}};
  // As the SISO path: long records get the default start only unless forced.
  const bool multi_start =
      o.multi_start && (o.force_multi_start || sum.estimation_samples <= o.multi_start_max_samples);
  if (o.multi_start && !multi_start) {
    specs.front().label += " (single start: " + std::to_string(sum.estimation_samples) +
                           " samples > " + std::to_string(o.multi_start_max_samples) + ")";
  }
  if (multi_start) {
    const int s_min = order / p + 2;
    std::set<int> seen{s0};
    for (int sv : {static_cast<int>(std::lround(1.5 * s0)),
                   std::max(s_min, static_cast<int>(std::lround(0.6 * s0)))}) {
      if (seen.insert(sv).second)
        specs.push_back({sv, AcWeighting::kMoesp, "PO-MOESP s=" + std::to_string(sv)});
    }
    specs.push_back({s0, AcWeighting::kN4sid, "N4SID-weighted s=" + std::to_string(s0)});
  }
  std::vector<MimoStart> starts;
  for (size_t i = 0; i < specs.size(); ++i) {
    StartCandidate sc;
    sc.label = specs[i].label;
    SubspaceOptions si = so;
    si.block_rows = specs[i].s;
    si.ac_weighting = specs[i].w;
    try {
      const SubspaceResult sr = SubspaceIdentifyMimo(sub_ex, order, si);
      if (i == 0) {
        sum.subspace_block_rows = sr.block_rows;
        sum.subspace_singular_values = sr.singular_values;
      }
      MimoStart st{sc.label, sr.A, sr.B, sr.C, sr.D};
      if (o.time_domain == TimeDomain::kContinuous && decimation > 1) {
        // The decimated-rate model → continuous → ZOH at the log's rate (the refinement's domain).
        StateSpaceModel dm;
        dm.time_domain = TimeDomain::kDiscrete;
        dm.sample_time_s = ts * decimation;
        dm.A = sr.A;
        dm.B = sr.B;
        dm.C = sr.C;
        dm.D = sr.D;
        const StateSpaceModel cm = DiscreteToContinuous(dm);
        const DiscretePair zoh = DiscretizeZoh(cm.A, cm.B, ts);
        st.A = zoh.Ad;
        st.B = zoh.Bd;
      }
      if (!(SpectralRadius(st.A) < kMaxMimoPoleRadius)) {
        throw ComputationError("start model not strictly stable after reflection");
      }
      Eigen::MatrixXd x0;
      sc.start_cost = SimulationCost(st.A, st.B, st.C, st.D, ex, &x0);
      starts.push_back(st);
    } catch (const std::exception& e) {
      if (i == 0 && !multi_start) throw;
      sc.failure = e.what();
      starts.push_back({sc.label, {}, {}, {}, {}});
    }
    sum.starts.push_back(sc);
  }
  sum.subspace_decimation = decimation;
  // The first start's fit (what the single-start path reports as the subspace fit).
  {
    int first = -1;
    for (size_t i = 0; i < starts.size() && first < 0; ++i)
      if (sum.starts[i].failure.empty()) first = static_cast<int>(i);
    if (first < 0)
      throw ComputationError("identify: no subspace start could be computed: " +
                             sum.starts[0].failure);
    const MimoStart& st = starts[first];
    Eigen::MatrixXd x0;
    SimulationCost(st.A, st.B, st.C, st.D, ex, &x0);
    double num = 0, den = 0;
    for (size_t e = 0; e < logs.size(); ++e) {
      num += (SimulateMimo(st.A, st.B, st.C, st.D, x0.col(e), logs[e].u) - logs[e].y).squaredNorm();
      den += (logs[e].y.rowwise() - logs[e].y.colwise().mean()).squaredNorm();
    }
    sum.subspace_estimation_percent = 100.0 * (1.0 - std::sqrt(num / den));
  }
  sum.subspace_seconds = SecondsSince(t_sub);

  // ---- Refinement: short refinement of every start, the best by estimation cost in full ----
  const auto t_ref = std::chrono::steady_clock::now();
  int best = -1;
  MimoRefineResult best_short;
  Eigen::MatrixXd A, B, C, D, x0;
  if (o.refine) {
    RefineOptions short_opts = o.refinement;
    short_opts.max_iterations = o.multi_start_iterations;
    short_opts.compute_covariance = false;
    const bool several = starts.size() > 1;
    for (size_t i = 0; i < starts.size(); ++i) {
      if (!sum.starts[i].failure.empty()) continue;
      const MimoStart& st = starts[i];
      Eigen::MatrixXd xs;
      SimulationCost(st.A, st.B, st.C, st.D, ex, &xs);
      if (!several) break;
      try {
        MimoRefineResult rr = RefineMimo(s, st.A, st.B, st.C, st.D, ex, xs, short_opts);
        sum.starts[i].refined_cost = rr.final_cost;
        if (best < 0 || rr.final_cost < best_short.final_cost) {
          best = static_cast<int>(i);
          best_short = std::move(rr);
        }
      } catch (const ComputationError& e) {
        sum.starts[i].failure = e.what();
      }
    }
    if (best < 0) {  // a single start: refine it directly
      for (size_t i = 0; i < starts.size() && best < 0; ++i)
        if (sum.starts[i].failure.empty()) best = static_cast<int>(i);
      const MimoStart& st = starts[best];
      SimulationCost(st.A, st.B, st.C, st.D, ex, &x0);
      A = st.A;
      B = st.B;
      C = st.C;
      D = st.D;
    } else {
      A = best_short.A;
      B = best_short.B;
      C = best_short.C;
      D = best_short.D;
      x0 = best_short.x0;
    }
    sum.starts[best].selected = true;
    sum.winning_start = sum.starts[best].label;
    sum.mimo_refinement = RefineMimo(s, A, B, C, D, ex, x0, o.refinement);
    const double initial = sum.starts[best].start_cost;
    sum.mimo_refinement.initial_cost = initial;
    A = sum.mimo_refinement.A;
    B = sum.mimo_refinement.B;
    C = sum.mimo_refinement.C;
    D = sum.mimo_refinement.D;
    x0 = sum.mimo_refinement.x0;
    sum.refinement.initial_cost = initial;
    sum.refinement.final_cost = sum.mimo_refinement.final_cost;
    sum.refinement.converged = sum.mimo_refinement.converged;
    sum.refinement.termination = sum.mimo_refinement.termination;
    sum.refinement.single_shooting_iterations = sum.mimo_refinement.iterations;
    sum.refinement.covariance_ok = sum.mimo_refinement.covariance_ok;
    sum.refinement.covariance_message = sum.mimo_refinement.covariance_message;
    sum.refinement.ceres_brief_report = sum.mimo_refinement.ceres_brief_report;
    sum.refinement.ceres_full_report = sum.mimo_refinement.ceres_full_report;
  } else {
    for (size_t i = 0; i < starts.size() && best < 0; ++i)
      if (sum.starts[i].failure.empty()) best = static_cast<int>(i);
    const MimoStart& st = starts[best];
    A = st.A;
    B = st.B;
    C = st.C;
    D = st.D;
    SimulationCost(A, B, C, D, ex, &x0);
    sum.starts[best].selected = true;
    sum.winning_start = sum.starts[best].label;
    sum.refinement.termination = "refinement skipped";
    sum.refinement.covariance_message = "refinement skipped";
    sum.mimo_refinement.A = A;
    sum.mimo_refinement.B = B;
    sum.mimo_refinement.C = C;
    sum.mimo_refinement.D = D;
  }
  sum.refinement_seconds = SecondsSince(t_ref);

  // ---- Validation ----
  const auto t_val = std::chrono::steady_clock::now();
  StateSpaceModel discrete;
  discrete.time_domain = TimeDomain::kDiscrete;
  discrete.sample_time_s = ts;
  discrete.A = A;
  discrete.B = B;
  discrete.C = C;
  discrete.D = D;
  c.model = o.time_domain == TimeDomain::kContinuous ? DiscreteToContinuous(discrete) : discrete;
  c.model.name = o.name;
  if (!o.inputs.empty()) c.model.input = o.inputs.front();
  if (!o.outputs.empty()) c.model.output = o.outputs.front();
  c.model.inputs = o.inputs;
  c.model.outputs = o.outputs;
  double num_total = 0;
  std::vector<double> num(p, 0.0), den(p, 0.0);
  std::vector<ResidualRecord> records;
  for (size_t e = 0; e < logs.size(); ++e) {
    const Eigen::MatrixXd yhat = SimulateMimo(A, B, C, D, x0.col(e), logs[e].u);
    sum.estimation.push_back(EvaluateRecord(logs[e], yhat, o.correlation_lags));
    records.push_back({logs[e].source, 0.0, ts, logs[e].y - yhat});
    for (int j = 0; j < p; ++j) {
      num[j] += (logs[e].y.col(j) - yhat.col(j)).squaredNorm();
      den[j] += (logs[e].y.col(j).array() - logs[e].y.col(j).mean()).square().sum();
    }
  }
  for (int j = 0; j < p; ++j) {
    sum.estimation_output_percent.push_back(100.0 * (1.0 - std::sqrt(num[j] / den[j])));
    num_total += num[j];
  }
  sum.estimation_percent =
      *std::min_element(sum.estimation_output_percent.begin(), sum.estimation_output_percent.end());
  const int P = s.tangent_size() + order * static_cast<int>(logs.size());
  const double Np = static_cast<double>(sum.estimation_samples) * p;
  c.aic = Np * std::log(std::max(num_total, 1e-300) / Np) + 2.0 * P;
  for (const auto& v : validation) {
    const MimoExperiment ve(v.u, v.y);
    const Eigen::VectorXd xv = EstimateInitialStateMimo(A, B, C, D, ve);
    const Eigen::MatrixXd yhat = SimulateMimo(A, B, C, D, xv, v.u);
    sum.validation.push_back(EvaluateRecord(v, yhat, o.correlation_lags));
    records.push_back({v.source, 0.0, ts, v.y - yhat});
    const ExperimentFit& f = sum.validation.back();
    if (sum.validation_output_percent.empty()) {
      sum.validation_output_percent = f.output_fit_percent;
    } else {
      for (int j = 0; j < p; ++j)
        sum.validation_output_percent[j] =
            std::min(sum.validation_output_percent[j], f.output_fit_percent[j]);
    }
    if (std::isnan(sum.validation_percent) || f.fit_percent < sum.validation_percent) {
      sum.validation_percent = f.fit_percent;
    }
  }
  CheckDataAgainstModel(logs, validation, ts, logs.front().input_names, c.model, true, &sum);
  MimoRefineResult stats = sum.mimo_refinement;
  stats.A = A;
  stats.B = B;
  stats.C = C;
  stats.D = D;
  MimoPoleStatistics(s, stats, o.time_domain, ts, &sum);
  const std::string poorly = PoorlyDeterminedWarning(sum, o);
  if (!poorly.empty()) sum.warnings.push_back(poorly);
  for (const auto* set : {&logs, &validation}) {
    for (const auto& l : *set) {
      for (int j = 0; j < p; ++j) {
        double frac = 0;
        if (LooksClipped(l.y.col(j), &frac)) {
          sum.warnings.push_back(l.source + ": output " + l.output_names[j] + " appears clipped (" +
                                 Fmt("%.2g", 100 * frac) + " % of samples at its extremes)");
        }
      }
    }
  }
  sum.outliers = FindOutliers(records, o.outlier_threshold_sigmas);
  const std::string outliers = OutlierWarning(sum.outliers, RobustLoss::kNone);
  if (!outliers.empty()) sum.warnings.push_back(outliers);
  if (o.refine && !sum.refinement.converged) {
    sum.warnings.push_back("refinement stopped before convergence: " + sum.refinement.termination);
  }
  sum.validation_seconds = SecondsSince(t_val);
  sum.total_seconds = SecondsSince(t_start);
  sum.run = true;
  return c;
}

RecordInfo RecordOf(const MimoLog& l) {
  RecordInfo r = RecordCommon(l);
  r.inputs = l.input_names;
  r.outputs = l.output_names;
  r.input_offsets = l.input_offsets;
  r.output_offsets = l.output_offsets;
  return r;
}

}  // namespace

MimoLog LoadMimoLog(const std::string& path, const ingest::LogSelection& selection,
                    const std::vector<std::string>& inputs,
                    const std::vector<std::string>& outputs) {
  if (inputs.empty() || outputs.empty()) {
    throw InputError(path + ": at least one input and one output column are needed");
  }
  std::set<std::string> seen;
  for (const auto* names : {&inputs, &outputs}) {
    for (const auto& c : *names) {
      if (!seen.insert(c).second) {
        throw InputError(path + ": column '" + c + "' is named twice among the inputs and outputs");
      }
    }
  }
  MimoLog r;
  r.source = path;
  const size_t m = inputs.size(), p = outputs.size(), loads = std::max(m, p);
  // One ingest pass per (input, output) pair: every channel gets exactly the single-channel
  // preprocessing (detrend, decimation, window) and error messages.
  for (size_t i = 0; i < loads; ++i) {
    ingest::LogSelection sel = selection;
    sel.input = inputs[std::min(i, m - 1)];
    sel.output = outputs[std::min(i, p - 1)];
    const ingest::Log l = ingest::LoadLog(path, sel);
    if (i == 0) {
      r.format = l.format;
      r.sample_time_s = l.sample_time_s;
      r.u.resize(l.num_samples(), static_cast<Eigen::Index>(m));
      r.y.resize(l.num_samples(), static_cast<Eigen::Index>(p));
      r.input_offsets.assign(m, 0.0);
      r.output_offsets.assign(p, 0.0);
      r.detrend = l.detrend;
      r.decimation = l.decimation;
      r.raw_samples = l.raw_samples;
    }
    VSDS_CHECK(l.num_samples() == r.u.rows(), "LoadMimoLog: channel lengths differ");
    if (i < m) {
      r.u.col(i) = l.u;
      r.input_offsets[i] = l.input_offset;
    }
    if (i < p) {
      r.y.col(i) = l.y;
      r.output_offsets[i] = l.output_offset;
    }
  }
  r.input_names = inputs;
  r.output_names = outputs;
  return r;
}

MimoLog MakeMimoLog(const std::string& label, const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                    double sample_time_s) {
  if (u.rows() != y.rows() || u.cols() < 1 || y.cols() < 1) {
    throw InputError(label + ": inputs and outputs need the same number of samples (" +
                     std::to_string(u.rows()) + " vs " + std::to_string(y.rows()) + ")");
  }
  if (!u.allFinite() || !y.allFinite()) throw InputError(label + ": non-finite samples");
  MimoLog r;
  r.source = label;
  r.format = "memory";
  r.sample_time_s = sample_time_s;
  r.u = u;
  r.y = y;
  r.raw_samples = static_cast<int>(u.rows());
  for (Eigen::Index k = 0; k < u.cols(); ++k) r.input_names.push_back("u" + std::to_string(k + 1));
  for (Eigen::Index j = 0; j < y.cols(); ++j) r.output_names.push_back("y" + std::to_string(j + 1));
  r.input_offsets.assign(u.cols(), 0.0);
  r.output_offsets.assign(y.cols(), 0.0);
  return r;
}

IdentifyResult IdentifyMimo(const std::vector<MimoLog>& logs, const IdentifyOptions& options_in,
                            const std::vector<MimoLog>& validation) {
  std::string err;
  if (!options_in.IsValid(&err)) throw InputError("identify: " + err);
  if (logs.empty()) throw InputError("identify: at least one estimation log is needed");
  if (options_in.estimate_input_delay || options_in.input_delay_s != 0.0) {
    throw InputError(
        "identify: an input delay is supported for SISO models only (one --input, "
        "one --output)");
  }
  if (options_in.refinement.robust_loss != RobustLoss::kNone) {
    throw InputError(
        "identify: --robust-loss is supported for SISO models only (one --input, "
        "one --output); MIMO fits report outliers but use least squares");
  }
  const double ts = logs.front().sample_time_s;
  const Eigen::Index m = logs.front().u.cols(), p = logs.front().y.cols();
  int shortest = logs.front().num_samples();
  for (const auto& l : logs) shortest = std::min(shortest, l.num_samples());
  CheckOptionsAgainstData(options_in, shortest, static_cast<int>(m), static_cast<int>(p), ts);
  // Relative 1e-6, as CheckSampleTimes of the SISO path.
  constexpr double kSampleTimeRelTol = 1e-6;
  for (const auto* set : {&logs, &validation}) {
    for (const auto& l : *set) {
      if (std::abs(l.sample_time_s - ts) > kSampleTimeRelTol * ts) {
        throw InputError(l.source + ": sample time " + Fmt("%.9g", l.sample_time_s) +
                         " s differs from the first estimation log's " + Fmt("%.9g", ts) + " s");
      }
      if (l.u.cols() != m || l.y.cols() != p) {
        throw InputError(l.source + ": has " + std::to_string(l.u.cols()) + " inputs and " +
                         std::to_string(l.y.cols()) + " outputs, the first estimation log " +
                         std::to_string(m) + " and " + std::to_string(p));
      }
    }
  }
  IdentifyOptions options = options_in;
  if (options.inputs.empty()) {
    for (const auto& n : logs.front().input_names)
      options.inputs.push_back({n, options.input.unit});
  }
  if (options.outputs.empty()) {
    for (const auto& n : logs.front().output_names)
      options.outputs.push_back({n, options.output.unit});
  }
  if (static_cast<Eigen::Index>(options.inputs.size()) != m ||
      static_cast<Eigen::Index>(options.outputs.size()) != p) {
    throw InputError("identify: " + std::to_string(options.inputs.size()) + " input and " +
                     std::to_string(options.outputs.size()) + " output names for data with " +
                     std::to_string(m) + " inputs and " + std::to_string(p) + " outputs");
  }
  const auto t0 = std::chrono::steady_clock::now();
  IdentifyResult result;
  if (!options.auto_order) {
    MimoCandidate c = IdentifyMimoOrder(logs, options, options.order, validation);
    result.model = std::move(c.model);
    result.summary = std::move(c.summary);
  } else {
    std::vector<OrderCandidate> table;
    MimoCandidate c = SelectOrder<MimoCandidate>(
        options.max_auto_order, !validation.empty(),
        [&](int n) { return IdentifyMimoOrder(logs, options, n, validation); }, &table);
    result.model = std::move(c.model);
    result.summary = std::move(c.summary);
    result.summary.order_candidates = table;
  }
  result.summary.total_seconds = SecondsSince(t0);
  result.summary.options = options;
  for (const auto& l : logs) result.summary.estimation_data.push_back(RecordOf(l));
  for (const auto& l : validation) result.summary.validation_data.push_back(RecordOf(l));
  AttachReport(result.summary, &result.model);
  const std::string problem = result.model.Validate();
  if (!problem.empty()) throw ComputationError("identify produced an invalid model: " + problem);
  return result;
}

}  // namespace vsds::identify
