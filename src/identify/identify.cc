#include "identify/identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/order_selection.h"
#include "identify/report_json.h"

namespace vsds::identify {

bool IdentifyOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!auto_order && (order < 1 || order > kMaxOrder))
    return fail("order must be 1.." + std::to_string(kMaxOrder) + " (or auto)");
  if (auto_order && (max_auto_order < 1 || max_auto_order > kMaxOrder))
    return fail("max_auto_order must be 1.." + std::to_string(kMaxOrder));
  if (subspace_decimation < 0) return fail("subspace decimation must be >= 0 (0 = automatic)");
  if (correlation_lags < 1) return fail("correlation lags must be >= 1");
  if (multi_start_iterations < 1) return fail("multi_start_iterations must be >= 1");
  if (multi_start_max_samples < 0) return fail("multi_start_max_samples must be >= 0");
  if (frequency_points < 2) return fail("frequency points must be >= 2");
  if (!(poorly_determined_relative_std > 0))
    return fail("poorly_determined_relative_std must be > 0");
  if (!(input_delay_s >= 0.0) || !std::isfinite(input_delay_s))
    return fail("input delay must be a finite number of seconds >= 0");
  if (!(max_input_delay_s >= 0.0) || !std::isfinite(max_input_delay_s))
    return fail("maximum input delay must be a finite number of seconds >= 0");
  if (estimate_input_delay && time_domain == TimeDomain::kDiscrete)
    return fail(
        "input delay estimation needs a continuous model (give a discrete model's delay "
        "as a whole number of samples)");
  if (estimate_input_delay && fit_d)
    return fail(
        "input delay estimation with a fitted feedthrough D is not supported (the "
        "feedthrough's held input jumps with the delay fraction)");
  if (allow_unstable && time_domain != TimeDomain::kDiscrete)
    return fail(
        "unstable models need a discrete model (the continuous structure is stable by "
        "construction)");
  if (estimate_input_delay && !refine)
    return fail("input delay estimation needs the refinement (drop --no-refine)");
  std::string sub;
  if (!subspace.IsValid(&sub)) return fail(sub);
  if (!refinement.IsValid(&sub)) return fail(sub);
  return true;
}

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<SubspaceExperiment> Refs(const std::vector<ingest::Log>& logs) {
  std::vector<SubspaceExperiment> r;
  for (const auto& l : logs) r.push_back({&l.u, &l.y});
  return r;
}

void CheckSampleTimes(const std::vector<ingest::Log>& logs, double ts) {
  // Relative 1e-6: logs of one rig at one rate agree to the digits their time stamps carry.
  constexpr double kSampleTimeRelTol = 1e-6;
  for (const auto& l : logs) {
    if (std::abs(l.sample_time_s - ts) > kSampleTimeRelTol * ts) {
      throw InputError(l.source + ": sample time " + Fmt("%.9g", l.sample_time_s) +
                       " s differs from the first estimation log's " + Fmt("%.9g", ts) +
                       " s (one model needs one sample time; resample or decimate)");
    }
  }
}

// The result for one order.
struct Candidate {
  StateSpaceModel model;
  IdentifySummary summary;
  double aic = std::numeric_limits<double>::quiet_NaN();
};

// Pole derivatives dλ_i/dθ_k = (V⁻¹ ∂A/∂θ_k V)_ii and the covariance of (Re, Im).
void PoleStatistics(const ModelStructure& s, const Eigen::VectorXd& theta,
                    const Eigen::MatrixXd& cov, bool cov_ok, IdentifySummary* sum) {
  const int n = s.order, p = s.num_params();
  std::vector<ParamJet> th(p);
  for (int i = 0; i < p; ++i) th[i] = ParamJet(theta[i], i);
  MatrixT<ParamJet> Aj, Bj, Cj, Dj;
  BuildStateSpace(s, th.data(), &Aj, &Bj, &Cj, &Dj);
  const auto value = [](const MatrixT<ParamJet>& m) { return JetValues(m); };
  const auto deriv = [](const MatrixT<ParamJet>& m, int k) { return JetDerivatives(m, k); };
  const Eigen::MatrixXd A = value(Aj), B = value(Bj), C = value(Cj), D = value(Dj);
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  const bool have_cov = cov_ok && lu.isInvertible();
  Eigen::MatrixXcd Vinv;
  if (have_cov) Vinv = lu.inverse();
  sum->poles.clear();
  for (int i = 0; i < n; ++i) {
    PoleEstimate pe;
    pe.real = lam[i].real();
    pe.imag = lam[i].imag();
    std::complex<double> sc = lam[i];
    if (s.time_domain == TimeDomain::kDiscrete) {
      const std::complex<double> z = std::abs(lam[i]) > 0 ? lam[i] : std::complex<double>(1e-300);
      sc = std::log(z) / s.sample_time_s;
    }
    pe.natural_frequency_hz = std::abs(sc) / (2 * M_PI);
    pe.damping_ratio = std::abs(sc) > 0 ? -sc.real() / std::abs(sc) : 1.0;
    if (have_cov) {
      Eigen::RowVectorXd jr(p), ji(p);
      for (int k = 0; k < p; ++k) {
        const std::complex<double> d =
            (Vinv.row(i) * deriv(Aj, k).cast<std::complex<double>>() * V.col(i))(0, 0);
        jr[k] = d.real();
        ji[k] = d.imag();
      }
      const double vr = (jr * cov * jr.transpose())(0, 0);
      const double vi = (ji * cov * ji.transpose())(0, 0);
      pe.std_real = std::sqrt(std::max(vr, 0.0));
      pe.std_imag = std::sqrt(std::max(vi, 0.0));
      pe.relative_std = std::sqrt(std::max(vr + vi, 0.0)) / std::max(std::abs(lam[i]), 1e-300);
    }
    sum->poles.push_back(pe);
  }
  // DC gain G = C M⁻¹ B + D, M = −A or I − A; dG = dC x + w dB + w dA x + dD, x = M⁻¹B, w = C M⁻¹.
  const Eigen::MatrixXd M = s.time_domain == TimeDomain::kContinuous
                                ? Eigen::MatrixXd(-A)
                                : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) - A);
  Eigen::FullPivLU<Eigen::MatrixXd> mlu(M);
  if (!mlu.isInvertible()) return;
  const Eigen::VectorXd x = mlu.solve(B);
  const Eigen::RowVectorXd w = M.transpose().fullPivLu().solve(C.transpose()).transpose();
  sum->dc_gain = C.row(0).dot(x) + D(0, 0);
  if (have_cov || cov_ok) {
    Eigen::RowVectorXd j(p);
    for (int k = 0; k < p; ++k) {
      j[k] = deriv(Cj, k).row(0).dot(x) + w.dot(deriv(Bj, k).col(0)) +
             (w * deriv(Aj, k) * x)(0, 0) + deriv(Dj, k)(0, 0);
    }
    sum->dc_gain_std = std::sqrt(std::max((j * cov * j.transpose())(0, 0), 0.0));
  }
}

// The input delay one IdentifyOrder call works with: τ = (samples + fraction)·Ts, the fraction
// fitted when `fit` (starting at `fraction`). `subspace_only` stops after the subspace step (the
// delay search ranks whole-sample candidates by its fit).
struct DelaySetting {
  int samples = 0;
  double fraction = 0.0;
  bool fit = false;
  bool subspace_only = false;
};

Candidate IdentifyOrder(const std::vector<ingest::Log>& logs, const IdentifyOptions& o, int order,
                        const std::vector<ingest::Log>& validation,
                        const DelaySetting& delay = DelaySetting()) {
  const auto t_start = std::chrono::steady_clock::now();
  Candidate c;
  IdentifySummary& sum = c.summary;
  const double ts = logs.front().sample_time_s;
  ModelStructure s;
  s.time_domain = o.time_domain;
  s.order = order;
  s.fit_d = o.fit_d;
  s.sample_time_s = ts;
  s.delay_samples = delay.samples;
  s.delay_fraction = delay.fraction;
  s.fit_delay = delay.fit;
  if (o.allow_unstable) {
    int longest = 0;
    for (const auto& l : logs) longest = std::max(longest, l.num_samples());
    s.max_pole_radius = UnstablePoleRadiusBound(longest);
  }
  sum.order = order;
  sum.time_domain = o.time_domain;
  sum.sample_time_s = ts;
  for (const auto& l : logs) sum.estimation_samples += l.num_samples();

  // ---- 1-2. Subspace initialization ----
  const auto t_sub = std::chrono::steady_clock::now();
  int decimation = 1;
  double band_lo = 0, band_hi = 0;
  InputExcitedBand(logs.front().u, ts, &band_lo, &band_hi);
  if (o.time_domain == TimeDomain::kContinuous) {
    if (o.subspace_decimation > 0) {
      decimation = o.subspace_decimation;
    } else {
      const double nyquist = 0.5 / ts;
      // Factor 10 between the decimated Nyquist frequency and the excited band keeps the plant's
      // response in the band (and the poles the band can reveal) well inside the decimated range.
      constexpr double kNyquistOverBand = 10.0;
      constexpr int kMaxAutoDecimation = 10;
      decimation = std::clamp(static_cast<int>(nyquist / (kNyquistOverBand * band_hi)), 1,
                              kMaxAutoDecimation);
    }
    // Keep enough decimated samples for the Hankel matrices.
    int shortest = logs.front().num_samples();
    for (const auto& l : logs) shortest = std::min(shortest, l.num_samples());
    while (decimation > 1 && shortest / decimation < 400) --decimation;
  }
  std::vector<Eigen::VectorXd> du(logs.size()), dy(logs.size()), su(logs.size());
  std::vector<SubspaceExperiment> sub_refs;
  for (size_t e = 0; e < logs.size(); ++e) {
    // With an input delay the subspace step sees the input shifted by its whole samples (the
    // fraction is left to the refinement).
    const Eigen::VectorXd* ue = &logs[e].u;
    if (delay.samples > 0) {
      su[e] = ShiftInput(logs[e].u, delay.samples);
      ue = &su[e];
    }
    if (decimation > 1) {
      du[e] = ingest::Decimate(*ue, decimation);
      dy[e] = ingest::Decimate(logs[e].y, decimation);
      sub_refs.push_back({&du[e], &dy[e]});
    } else {
      sub_refs.push_back({ue, &logs[e].y});
    }
  }
  SubspaceOptions so = o.subspace;
  so.estimate_d = o.fit_d;
  so.keep_unstable = o.allow_unstable;
  sum.subspace_decimation = decimation;
  if (delay.subspace_only) {
    const SubspaceResult sr = SubspaceIdentify(sub_refs, order, so);
    sum.subspace_block_rows = sr.block_rows;
    sum.subspace_singular_values = sr.singular_values;
    // Ranking of a whole-sample delay candidate: the subspace model's simulation fit on the data
    // it was estimated from (decimated), from its own least-squares initial state; the full-rate
    // conversion and fit are not needed to compare candidates.
    double num = 0, den = 0;
    for (size_t e = 0; e < sub_refs.size(); ++e) {
      const Eigen::VectorXd yhat =
          SimulateDiscrete(sr.A, sr.B, sr.C, sr.D, sr.x0.col(e), *sub_refs[e].u).col(0);
      num += (*sub_refs[e].y - yhat).squaredNorm();
      den += (sub_refs[e].y->array() - sub_refs[e].y->mean()).square().sum();
    }
    sum.subspace_estimation_percent = 100.0 * (1.0 - std::sqrt(num / den));
    return c;
  }
  // The starts: the subspace model of the options first (what a single-start run uses), then,
  // for the multi-start, PO-MOESP at 1.5x and 0.6x the block rows, the N4SID-weighted Γ, and the
  // N4SID B, D regression. Unstable subspace models are reflected into the stable region (every
  // start is a "stabilized-reflected" model when needed; the label says so).
  const int s0 = so.block_rows > 0 ? so.block_rows : std::max(10, 2 * order + 2);
  struct Spec {
    SubspaceOptions options;
    std::string label;
  };
  std::vector<Spec> specs;
  {
    SubspaceOptions first = so;
    first.block_rows = s0;
    specs.push_back({first, "PO-MOESP s=" + std::to_string(s0)});
  }
  const bool multi_start =
      o.multi_start && (o.force_multi_start || sum.estimation_samples <= o.multi_start_max_samples);
  if (o.multi_start && !multi_start) {
    specs.front().label += " (single start: " + std::to_string(sum.estimation_samples) +
                           " samples > " + std::to_string(o.multi_start_max_samples) + ")";
  }
  if (multi_start) {
    for (int sv : {static_cast<int>(std::lround(1.5 * s0)),
                   std::max(order + 2, static_cast<int>(std::lround(0.6 * s0)))}) {
      if (sv == s0) continue;
      SubspaceOptions v = so;
      v.block_rows = sv;
      specs.push_back({v, "PO-MOESP s=" + std::to_string(sv)});
    }
    SubspaceOptions w = so;
    w.block_rows = s0;
    w.ac_weighting = AcWeighting::kN4sid;
    specs.push_back({w, "N4SID-weighted s=" + std::to_string(s0)});
    SubspaceOptions bd = so;
    bd.block_rows = s0;
    bd.bd_method = BdMethod::kN4sid;
    specs.push_back({bd, "PO-MOESP s=" + std::to_string(s0) + ", N4SID B,D"});
  }
  struct Start {
    ModelStructure structure;
    Eigen::VectorXd theta;
    Eigen::MatrixXd x0;
    bool stabilized = false;
    bool ok = false;
  };
  const auto refs = Refs(logs);
  std::vector<Start> starts(specs.size());
  for (size_t i = 0; i < specs.size(); ++i) {
    StartCandidate sc;
    sc.label = specs[i].label;
    Start& st = starts[i];
    try {
      const SubspaceResult sr = SubspaceIdentify(sub_refs, order, specs[i].options);
      if (i == 0) {
        sum.subspace_block_rows = sr.block_rows;
        sum.subspace_singular_values = sr.singular_values;
      }
      StateSpaceModel init;
      init.time_domain = TimeDomain::kDiscrete;
      init.sample_time_s = ts * decimation;
      init.A = sr.A;
      init.B = sr.B;
      init.C = sr.C;
      init.D = sr.D;
      if (o.time_domain == TimeDomain::kContinuous) init = DiscreteToContinuous(init);
      st.structure = s;
      st.theta = ParametersFromModel(&st.structure, init, &st.stabilized);
      if (st.stabilized) sc.label += " (reflected)";
      // Initial states of the structured start model, by least squares on each record.
      st.x0.resize(order, static_cast<Eigen::Index>(logs.size()));
      double cost = 0;
      for (size_t e = 0; e < logs.size(); ++e) {
        st.x0.col(e) = EstimateStructureInitialState(st.structure, st.theta, logs[e].u, logs[e].y);
        const Eigen::VectorXd yhat =
            SimulateStructure(st.structure, st.theta, st.x0.col(e), logs[e].u);
        cost += 0.5 * (logs[e].y - yhat).squaredNorm();
      }
      sc.start_cost = cost;
      st.ok = std::isfinite(cost);
      if (!st.ok) sc.failure = "non-finite cost";
    } catch (const std::exception& e) {
      if (i == 0) throw;  // the default start must exist (as without multi-start)
      sc.failure = e.what();
    }
    sum.starts.push_back(sc);
  }
  {
    // The default start's fit and stabilization (the report's "subspace" line).
    const Start& st = starts.front();
    sum.initial_model_stabilized = st.stabilized;
    double num = 0, den = 0;
    for (size_t e = 0; e < logs.size(); ++e) {
      const Eigen::VectorXd yhat =
          SimulateStructure(st.structure, st.theta, st.x0.col(e), logs[e].u);
      num += (logs[e].y - yhat).squaredNorm();
      den += (logs[e].y.array() - logs[e].y.mean()).square().sum();
    }
    sum.subspace_estimation_percent = 100.0 * (1.0 - std::sqrt(num / den));
  }
  sum.subspace_seconds = Seconds(t_sub);

  // ---- 3. Refinement: a short refinement of every start, the lowest estimation cost in full ----
  const auto t_ref = std::chrono::steady_clock::now();
  int best = 0;
  Eigen::VectorXd theta_start = starts.front().theta;
  Eigen::MatrixXd x0 = starts.front().x0;
  int usable = 0;
  for (const auto& st : starts) usable += st.ok ? 1 : 0;
  if (o.refine && usable > 1) {
    RefineOptions short_opts = o.refinement;
    short_opts.max_iterations = o.multi_start_iterations;
    short_opts.polish_max_iterations = o.multi_start_iterations;
    short_opts.compute_covariance = false;
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < starts.size(); ++i) {
      if (!starts[i].ok) continue;
      try {
        const RefineResult rr =
            Refine(starts[i].structure, starts[i].theta, refs, starts[i].x0, short_opts);
        sum.starts[i].refined_cost = rr.final_cost;
        if (rr.final_cost < best_cost) {
          best_cost = rr.final_cost;
          best = static_cast<int>(i);
          theta_start = rr.theta;
          x0 = rr.x0;
        }
      } catch (const ComputationError& e) {
        sum.starts[i].failure = e.what();
      }
    }
  }
  s = starts[best].structure;
  sum.starts[best].selected = true;
  sum.winning_start = sum.starts[best].label;
  Eigen::VectorXd theta = theta_start;
  const bool stabilized = starts[best].stabilized;
  if (o.refine) {
    sum.refinement = Refine(s, theta_start, refs, x0, o.refinement);
    // The report's "cost a -> b" runs from the winning subspace model, not from its short
    // refinement.
    sum.refinement.initial_cost = sum.starts[best].start_cost;
    theta = sum.refinement.theta;
    x0 = sum.refinement.x0;
  } else {
    sum.refinement.termination = "refinement skipped";
    sum.refinement.covariance_message = "refinement skipped";
  }
  sum.refinement_seconds = Seconds(t_ref);
  sum.input_delay_s = s.DelaySeconds(theta.data());
  sum.input_delay_estimated = s.fit_delay;
  sum.input_delay_samples = s.delay_samples;
  sum.input_delay_fraction = s.fit_delay ? theta[s.delay_param_index()] : s.delay_fraction;
  if (s.fit_delay && sum.refinement.covariance_ok) {
    const int k = s.delay_param_index();
    sum.input_delay_std_s = std::sqrt(std::max(sum.refinement.theta_covariance(k, k), 0.0)) * ts;
  }

  // ---- 4. Validation ----
  const auto t_val = std::chrono::steady_clock::now();
  c.model = ModelFor(s, theta);
  c.model.name = o.name;
  c.model.input = o.input;
  c.model.output = o.output;
  double num = 0, den = 0;
  for (size_t e = 0; e < logs.size(); ++e) {
    const Eigen::VectorXd yhat = SimulateStructure(s, theta, x0.col(e), logs[e].u);
    const Eigen::VectorXd res = logs[e].y - yhat;
    ExperimentFit f;
    f.source = logs[e].source;
    f.samples = logs[e].num_samples();
    f.sample_time_s = logs[e].sample_time_s;
    f.fit_percent = FitPercent(logs[e].y, yhat);
    f.whiteness = ResidualWhitenessTest(res, o.correlation_lags);
    f.cross_correlation = InputResidualTest(logs[e].u, res, o.correlation_lags);
    sum.estimation.push_back(f);
    num += res.squaredNorm();
    den += (logs[e].y.array() - logs[e].y.mean()).square().sum();
  }
  sum.estimation_percent = 100.0 * (1.0 - std::sqrt(num / den));
  const int P = s.num_params() + order * static_cast<int>(logs.size());
  c.aic =
      sum.estimation_samples * std::log(std::max(num, 1e-300) / sum.estimation_samples) + 2.0 * P;
  for (const auto& v : validation) {
    const Eigen::VectorXd xv = EstimateStructureInitialState(s, theta, v.u, v.y);
    const Eigen::VectorXd yhat = SimulateStructure(s, theta, xv, v.u);
    const Eigen::VectorXd res = v.y - yhat;
    ExperimentFit f;
    f.source = v.source;
    f.samples = v.num_samples();
    f.sample_time_s = v.sample_time_s;
    f.fit_percent = FitPercent(v.y, yhat);
    f.whiteness = ResidualWhitenessTest(res, o.correlation_lags);
    f.cross_correlation = InputResidualTest(v.u, res, o.correlation_lags);
    sum.validation.push_back(f);
    if (std::isnan(sum.validation_percent) || f.fit_percent < sum.validation_percent) {
      sum.validation_percent = f.fit_percent;
    }
  }
  CheckDataAgainstModel(logs, validation, ts, {o.input.name}, c.model, !o.allow_unstable, &sum);
  PoleStatistics(s, theta, sum.refinement.theta_covariance, sum.refinement.covariance_ok, &sum);
  sum.frequency =
      CompareFrequencyResponse(logs.front().u, logs.front().y, ts, c.model, o.frequency_points);

  // Warnings: what the user must not overlook.
  const std::vector<double> pole_f = PoleFrequenciesHz(c.model);
  for (size_t i = 0; i < pole_f.size(); ++i) {
    // An octave of margin: a pole an octave beyond the excited band still shapes the response
    // inside it measurably; further out its location is extrapolation.
    if (pole_f[i] > 2.0 * band_hi || pole_f[i] < 0.5 * band_lo) {
      sum.warnings.push_back(
          "excitation: the input excites " + Fmt("%.3g", band_lo) + "-" + Fmt("%.3g", band_hi) +
          " Hz (99 % of its power) but the model has a pole at " + Fmt("%.3g", pole_f[i]) +
          " Hz outside that band: that pole is extrapolated, not measured");
      break;
    }
  }
  bool poorly = false;
  for (const auto& pe : sum.poles) {
    if (!(pe.relative_std <= o.poorly_determined_relative_std)) poorly = true;
  }
  if (poorly && o.refine) {
    sum.warnings.push_back(
        std::string("poles poorly determined: ") +
        (sum.refinement.covariance_ok
             ? "relative standard deviation above " +
                   Fmt("%.0f", 100 * o.poorly_determined_relative_std) + " %"
             : "parameter covariance unavailable (" + sum.refinement.covariance_message + ")") +
        "; do not design a controller on these pole locations without better excitation");
  }
  for (const auto* set : {&logs, &validation}) {
    for (const auto& l : *set) {
      double frac = 0;
      if (LooksClipped(l.y, &frac)) {
        sum.warnings.push_back(l.source + ": the output appears clipped (" +
                               Fmt("%.2g", 100 * frac) +
                               " % of samples at its extremes): saturation is not linear dynamics");
      }
    }
  }
  if (stabilized) {
    sum.warnings.push_back(
        "the subspace model was unstable; its unstable poles were reflected "
        "into the stable region before refinement");
  }
  if (o.refine && !sum.refinement.converged) {
    sum.warnings.push_back("refinement stopped before convergence: " + sum.refinement.termination);
  }
  sum.validation_seconds = Seconds(t_val);
  sum.total_seconds = Seconds(t_start);
  sum.run = true;
  return c;
}

// The input delay of the options for one order: fixed, or searched (IdentifyOptions explains how).
Candidate IdentifyOrderWithDelay(const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                                 int order, const std::vector<ingest::Log>& validation) {
  const double ts = logs.front().sample_time_s;
  if (!o.estimate_input_delay) {
    DelaySetting fixed;
    SplitDelay(o.input_delay_s, ts, &fixed.samples, &fixed.fraction);
    if (o.time_domain == TimeDomain::kDiscrete && fixed.fraction != 0.0) {
      throw InputError("identify: input delay " + Fmt("%.9g", o.input_delay_s) +
                       " s: a discrete model's delay must be a whole number of samples of " +
                       Fmt("%.9g", ts) + " s");
    }
    return IdentifyOrder(logs, o, order, validation, fixed);
  }
  const int max_d = static_cast<int>(std::floor(o.max_input_delay_s / ts + 1e-9));
  std::vector<DelayCandidate> table(max_d + 1);
  int start = -1;
  for (int d = 0; d <= max_d; ++d) {
    table[d].delay_samples = d;
    DelaySetting rank;
    rank.samples = d;
    rank.subspace_only = true;
    try {
      table[d].subspace_percent =
          IdentifyOrder(logs, o, order, validation, rank).summary.subspace_estimation_percent;
    } catch (const ComputationError&) {
      continue;  // NaN: this shift gave no subspace model
    }
    if (std::isfinite(table[d].subspace_percent) &&
        (start < 0 || table[d].subspace_percent > table[start].subspace_percent)) {
      start = d;
    }
  }
  if (start < 0) {
    throw ComputationError("identify: no whole-sample delay candidate 0.." + std::to_string(max_d) +
                           " gave a subspace model");
  }
  // A fraction within this of 0 or 1 sits on the bound: the optimum lies in the neighbouring
  // sample interval (the fraction's resolution in a converged fit is ~1e-6 or better).
  constexpr double kOnBound = 1e-4;
  // While walking, a candidate whose fraction runs into a bound converges slowly (the projected
  // steps shrink against it): 6 iterations tell the direction (2-4 suffice for an interior
  // optimum from the subspace start); the selected candidate is re-run to convergence if needed.
  constexpr int kWalkMaxIterations = 6;
  IdentifyOptions walk = o;
  walk.refinement.max_iterations = std::min(o.refinement.max_iterations, kWalkMaxIterations);
  walk.refinement.polish_max_iterations =
      std::min(o.refinement.polish_max_iterations, kWalkMaxIterations);
  Candidate best;
  int best_d = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int d = start;;) {
    DelaySetting fit;
    fit.samples = d;
    fit.fraction = 0.5;  // the middle of the sample interval: no side preferred
    fit.fit = true;
    Candidate c = IdentifyOrder(logs, walk, order, validation, fit);
    const double f = c.summary.input_delay_fraction;
    const double cost = c.summary.refinement.final_cost;
    table[d].refined = true;
    table[d].fraction = f;
    table[d].final_cost = cost;
    if (!(cost < best_cost)) break;
    best_cost = cost;
    best = std::move(c);
    best_d = d;
    const int step = f < kOnBound && d > 0 ? -1 : (f > 1.0 - kOnBound && d < max_d ? 1 : 0);
    if (step == 0 || table[d + step].refined) break;
    d += step;
  }
  if (!best.summary.refinement.converged) {
    DelaySetting fit;
    fit.samples = best_d;
    fit.fraction = 0.5;
    fit.fit = true;
    best = IdentifyOrder(logs, o, order, validation, fit);
    table[best_d].fraction = best.summary.input_delay_fraction;
    table[best_d].final_cost = best.summary.refinement.final_cost;
  }
  table[best_d].selected = true;
  IdentifySummary& sum = best.summary;
  sum.delay_candidates = table;
  if (best_d == max_d && sum.input_delay_fraction > 1.0 - kOnBound) {
    sum.warnings.push_back("the estimated input delay " + Fmt("%.4g", 1e3 * sum.input_delay_s) +
                           " ms is at the top of the search range: raise --max-input-delay");
  }
  return best;
}

std::string PoleText(const PoleEstimate& p, TimeDomain d) {
  std::string s = Fmt("%.6g", p.real);
  if (p.imag != 0) s += (p.imag > 0 ? " + " : " - ") + Fmt("%.6g", std::abs(p.imag)) + "j";
  if (!std::isnan(p.std_real)) {
    s += "  (std " + Fmt("%.2g", p.std_real);
    if (p.imag != 0) s += ", " + Fmt("%.2g", p.std_imag) + "j";
    s += ")";
  }
  s += "  f_n " + Fmt("%.4g", p.natural_frequency_hz) + " Hz, zeta " + Fmt("%.3g", p.damping_ratio);
  (void)d;
  return s;
}

}  // namespace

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

IdentifyResult Identify(const std::vector<ingest::Log>& logs, const IdentifyOptions& options,
                        const std::vector<ingest::Log>& validation) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError("identify: " + err);
  if (logs.empty()) throw InputError("identify: at least one estimation log is needed");
  const double ts = logs.front().sample_time_s;
  CheckSampleTimes(logs, ts);
  CheckSampleTimes(validation, ts);
  const auto t0 = std::chrono::steady_clock::now();
  IdentifyResult result;
  if (!options.auto_order) {
    Candidate c = IdentifyOrderWithDelay(logs, options, options.order, validation);
    result.model = std::move(c.model);
    result.summary = std::move(c.summary);
  } else {
    std::vector<OrderCandidate> table;
    Candidate c = SelectOrder<Candidate>(
        options.max_auto_order, !validation.empty(),
        [&](int n) { return IdentifyOrderWithDelay(logs, options, n, validation); }, &table);
    result.model = std::move(c.model);
    result.summary = std::move(c.summary);
    result.summary.order_candidates = table;
  }
  result.summary.total_seconds = Seconds(t0);
  result.model.fit = result.summary.FitJson();
  result.model.identification = result.summary.DiagnosticsJson();
  for (const auto& l : logs) {
    result.model.identification["data"]["estimation"].push_back(
        {{"source", l.source},
         {"format", l.format},
         {"samples", l.num_samples()},
         {"raw_samples", l.raw_samples},
         {"sample_time_s", l.sample_time_s},
         {"worst_sampling_deviation_samples", l.worst_sampling_deviation},
         {"detrend", ingest::DetrendName(l.detrend)},
         {"decimation", l.decimation},
         {"input_offset", l.input_offset},
         {"output_offset", l.output_offset}});
  }
  for (const auto& l : validation) {
    result.model.identification["data"]["validation"].push_back(
        {{"source", l.source}, {"samples", l.num_samples()}, {"sample_time_s", l.sample_time_s}});
  }
  result.model.identification["options"] = {
      {"order", options.auto_order ? Json("auto") : Json(options.order)},
      {"time_domain", TimeDomainName(options.time_domain)},
      {"fit_d", options.fit_d},
      {"shooting", ShootingName(options.refinement.shooting)},
      {"segment_samples", options.refinement.segment_samples},
      {"refine", options.refine}};
  if (options.estimate_input_delay) {
    result.model.identification["options"]["input_delay"] = "auto";
    result.model.identification["options"]["max_input_delay_s"] = options.max_input_delay_s;
  } else if (options.input_delay_s != 0.0) {
    result.model.identification["options"]["input_delay_s"] = options.input_delay_s;
  }
  const std::string problem = result.model.Validate();
  if (!problem.empty()) throw ComputationError("identify produced an invalid model: " + problem);
  return result;
}

// ---- Reports ----

Json IdentifySummary::FitJson() const {
  Json j = Json::object();
  if (!run) return j;
  if (mimo()) return MimoFitJson();
  j["estimation_percent"] = estimation_percent;
  if (!validation.empty()) {
    j["validation_percent"] = validation_percent;
    Json per = Json::array();
    for (const auto& v : validation)
      per.push_back({{"source", v.source}, {"percent", v.fit_percent}});
    j["validation"] = per;
  }
  j["definition"] =
      "100*(1 - ||y - yhat|| / ||y - mean(y)||), yhat simulated from an initial "
      "state estimated by least squares on each record";
  return j;
}

Json IdentifySummary::DiagnosticsJson() const {
  Json j = Json::object();
  if (!run) {
    j["status"] = "not run";
    return j;
  }
  if (mimo()) return MimoDiagnosticsJson();
  j["method"] = "PO-MOESP subspace initialization + Ceres output-error refinement";
  j["parameterization"] =
      time_domain == TimeDomain::kContinuous
          ? "Schwarz form, b_k = exp(theta_k) (stable by construction), exact ZOH"
          : "companion form from reflection coefficients tanh(theta_k) (stable by construction)";
  j["subspace"] = {{"block_rows", subspace_block_rows},
                   {"decimation", subspace_decimation},
                   {"estimation_percent", subspace_estimation_percent},
                   {"singular_values", VectorToJson(subspace_singular_values)},
                   {"stabilized", initial_model_stabilized}};
  const RefineResult& r = refinement;
  j["refinement"] = {{"shooting", r.used_multiple_shooting ? "multiple + single polish" : "single"},
                     {"segments", r.segments},
                     {"multiple_shooting_iterations", r.multiple_shooting_iterations},
                     {"single_shooting_iterations", r.single_shooting_iterations},
                     {"initial_cost", r.initial_cost},
                     {"final_cost", r.final_cost},
                     {"converged", r.converged},
                     {"termination", r.termination},
                     {"covariance", r.covariance_message}};
  j["poles"] = PolesToJson(poles);
  if (input_delay_estimated || input_delay_s != 0.0) {
    Json d = {{"seconds", input_delay_s},
              {"samples", input_delay_samples + input_delay_fraction},
              {"estimated", input_delay_estimated}};
    if (std::isfinite(input_delay_std_s)) d["std_s"] = input_delay_std_s;
    if (!delay_candidates.empty()) {
      Json t = Json::array();
      for (const auto& c : delay_candidates) {
        Json cj = {{"delay_samples", c.delay_samples},
                   {"subspace_percent",
                    std::isfinite(c.subspace_percent) ? Json(c.subspace_percent) : Json(nullptr)},
                   {"refined", c.refined},
                   {"selected", c.selected}};
        if (c.refined) {
          cj["fraction"] = c.fraction;
          cj["final_cost"] = c.final_cost;
        }
        t.push_back(cj);
      }
      d["search"] = {{"method",
                      "whole samples ranked by subspace fit, fraction refined as a bounded "
                      "Ceres parameter (exact delayed ZOH, jet derivatives)"},
                     {"candidates", t}};
    }
    j["input_delay"] = d;
  }
  if (std::isfinite(dc_gain)) j["dc_gain"] = dc_gain;
  if (std::isfinite(dc_gain_std)) j["dc_gain_std"] = dc_gain_std;
  auto fits_json = [&](const std::vector<ExperimentFit>& fs) {
    Json a = Json::array();
    for (const auto& f : fs) {
      Json fj = {{"source", f.source},
                 {"samples", f.samples},
                 {"fit_percent", f.fit_percent},
                 {"residual_whiteness", CorrelationTestToJson(f.whiteness)},
                 {"input_residual_correlation", CorrelationTestToJson(f.cross_correlation)}};
      AddCoverageJson(f, &fj);
      a.push_back(fj);
    }
    return a;
  };
  j["estimation"] = fits_json(estimation);
  j["validation"] = fits_json(validation);
  Json fr = Json::array();
  for (const auto& p : frequency.points) {
    fr.push_back({p.frequency_hz, p.empirical_magnitude, p.empirical_phase_deg, p.coherence,
                  p.model_magnitude, p.model_phase_deg});
  }
  j["frequency_response"] = {
      {"columns",
       {"frequency_hz", "empirical_magnitude", "empirical_phase_deg", "coherence",
        "model_magnitude", "model_phase_deg"}},
      {"method", "Welch H1, Hann window, 50 % overlap"},
      {"segment_samples", frequency.segment_samples},
      {"segments", frequency.segments},
      {"excited_band_hz", {frequency.excited_low_hz, frequency.excited_high_hz}},
      {"median_relative_error", std::isfinite(frequency.median_relative_error)
                                    ? Json(frequency.median_relative_error)
                                    : Json(nullptr)},
      {"points", fr}};
  if (!order_candidates.empty()) j["order_selection"] = OrderSelectionToJson(order_candidates);
  j["warnings"] = warnings;
  j["seconds"] = {{"subspace", subspace_seconds},
                  {"refinement", refinement_seconds},
                  {"refinement_multiple_shooting", refinement.multiple_shooting_seconds},
                  {"refinement_single_shooting", refinement.single_shooting_seconds},
                  {"refinement_covariance", refinement.covariance_seconds},
                  {"validation", validation_seconds},
                  {"total", total_seconds}};
  return j;
}

std::string IdentifySummary::BriefReport() const {
  if (!run) return "Identification: not run\n";
  if (mimo()) return MimoBriefReport();
  std::ostringstream os;
  os << "vsds identify: order " << order << ", " << TimeDomainName(time_domain) << ", Ts "
     << Fmt("%.6g", sample_time_s) << " s, " << estimation_samples << " samples in "
     << estimation.size() << " log" << (estimation.size() == 1 ? "" : "s") << "\n";
  os << "  fit (simulation, initial state estimated): estimation "
     << Fmt("%.2f", estimation_percent) << " %";
  for (const auto& v : validation)
    os << ", validation " << Fmt("%.2f", v.fit_percent) << " % (" << v.source << ")";
  os << "\n";
  os << "  subspace PO-MOESP (s = " << subspace_block_rows << ", decimation " << subspace_decimation
     << "): " << Fmt("%.2f", subspace_estimation_percent) << " %\n";
  if (starts.size() > 1) {
    os << "  start: " << winning_start << " (best of " << starts.size()
       << " by estimation cost after a short refinement; --verbose lists them)\n";
  }
  os << "  refinement: "
     << (refinement.used_multiple_shooting
             ? "multiple shooting (" + std::to_string(refinement.segments) + " segments, " +
                   std::to_string(refinement.multiple_shooting_iterations) + " it.) + single polish"
             : std::string("single shooting"))
     << ", " << refinement.single_shooting_iterations << " it., cost "
     << Fmt("%.4g", refinement.initial_cost) << " -> " << Fmt("%.4g", refinement.final_cost) << ", "
     << refinement.termination << "\n";
  os << "  poles" << (time_domain == TimeDomain::kContinuous ? " [rad/s]" : " [z]") << ":\n";
  for (const auto& p : poles) os << "    " << PoleText(p, time_domain) << "\n";
  if (input_delay_estimated || input_delay_s != 0.0) {
    os << "  input delay: " << Fmt("%.6g", 1e3 * input_delay_s) << " ms ("
       << Fmt("%.4f", input_delay_samples + input_delay_fraction) << " samples";
    if (input_delay_estimated) {
      os << ", estimated";
      if (std::isfinite(input_delay_std_s))
        os << ", std " << Fmt("%.2g", 1e3 * input_delay_std_s) << " ms";
      int refined = 0;
      for (const auto& c : delay_candidates) refined += c.refined ? 1 : 0;
      os << "; " << delay_candidates.size() << " whole-sample candidates ranked, " << refined
         << " refined";
    } else {
      os << ", fixed";
    }
    os << ")\n";
  }
  os << "  DC gain: " << Fmt("%.6g", dc_gain);
  if (std::isfinite(dc_gain_std)) os << " (std " << Fmt("%.2g", dc_gain_std) << ")";
  os << "\n";
  if (!estimation.empty()) {
    const auto& e = estimation.front();
    os << "  residual tests (99 %): whiteness " << (e.whiteness.pass ? "pass" : "FAIL") << " ("
       << e.whiteness.lags_outside << "/" << e.whiteness.lags_tested << " lags outside), "
       << "input-residual " << (e.cross_correlation.pass ? "pass" : "FAIL") << " ("
       << e.cross_correlation.lags_outside << "/" << e.cross_correlation.lags_tested << ")\n";
  }
  if (!order_candidates.empty()) {
    os << "  order selection (" << (validation.empty() ? "AIC" : "validation fit") << "):\n";
    os << "    order  estimation %  validation %         AIC\n";
    for (const auto& c : order_candidates) {
      os << "    " << Fmt("%5.0f", c.order) << "  " << Fmt("%12.2f", c.estimation_percent) << "  "
         << Fmt("%12.2f", c.validation_percent) << "  " << Fmt("%10.1f", c.aic)
         << (c.selected ? "  <- selected" : "") << "\n";
    }
  }
  for (const auto& w : warnings) os << "  WARNING: " << w << "\n";
  os << "  time: " << Fmt("%.3f", total_seconds) << " s (subspace " << Fmt("%.3f", subspace_seconds)
     << ", refinement " << Fmt("%.3f", refinement_seconds) << ", validation "
     << Fmt("%.3f", validation_seconds) << ")\n";
  return os.str();
}

std::string IdentifySummary::FullReport() const {
  if (!run) return "Identification: not run\n";
  std::ostringstream os;
  os << BriefReport() << "\n";
  if (!starts.empty()) {
    os << "Initialization starts (short refinement of " << (starts.size() > 1 ? "each" : "one")
       << ", the lowest estimation cost is refined fully):\n";
    os << "  start                                   cost at start   after short refinement\n";
    for (const auto& st : starts) {
      char line[256];
      std::snprintf(line, sizeof line, "  %-38s %14.6g %22.6g%s", st.label.c_str(), st.start_cost,
                    st.refined_cost, st.selected ? "  <- refined fully" : "");
      os << line << (st.failure.empty() ? "" : "  (failed: " + st.failure + ")") << "\n";
    }
  }
  os << "Experiments:\n";
  // Validation records: the share of the input's power where the estimation inputs are > 20 dB
  // below their peak.
  auto coverage = [](const ExperimentFit& f) {
    return f.coverage_checked ? "; input power where the estimation input is poor: " +
                                    Fmt("%.3g", 100 * f.coverage.uncovered_fraction) + " %"
                              : std::string();
  };
  auto row = [&](const char* kind, const ExperimentFit& f) {
    if (!f.output_fit_percent.empty()) {
      os << "  " << kind << " " << f.source << ": " << f.samples << " samples";
      for (size_t o = 0; o < f.output_fit_percent.size(); ++o) {
        os << "; y" << o + 1 << " fit " << Fmt("%.3f", f.output_fit_percent[o])
           << " %, whiteness worst |r| " << Fmt("%.3g", f.output_whiteness[o].worst) << " (band "
           << Fmt("%.3g", f.output_whiteness[o].band) << ")";
      }
      os << coverage(f) << "\n";
      return;
    }
    os << "  " << kind << " " << f.source << ": " << f.samples << " samples, fit "
       << Fmt("%.3f", f.fit_percent) << " %, whiteness worst |r| " << Fmt("%.3g", f.whiteness.worst)
       << " (band " << Fmt("%.3g", f.whiteness.band) << "), input-residual worst |r| "
       << Fmt("%.3g", f.cross_correlation.worst) << " at lag " << f.cross_correlation.worst_lag
       << " (band " << Fmt("%.3g", f.cross_correlation.band) << ")" << coverage(f) << "\n";
  };
  for (const auto& f : estimation) row("estimation", f);
  for (const auto& f : validation) row("validation", f);
  os << "Subspace singular values:";
  for (Eigen::Index i = 0; i < subspace_singular_values.size(); ++i)
    os << " " << Fmt("%.4g", subspace_singular_values[i]);
  os << "\nCovariance: " << refinement.covariance_message << "\n";
  if (mimo()) {
    os << "Frequency response: not computed for MIMO models (SISO only)\n";
    os << "\nCeres:\n" << refinement.ceres_full_report;
    return os.str();
  }
  if (!delay_candidates.empty()) {
    os << "Input delay search (whole samples ranked by subspace fit; fraction refined):\n";
    os << "    samples  subspace %   refined fraction     final cost\n";
    for (const auto& c : delay_candidates) {
      os << "    " << Fmt("%7.0f", c.delay_samples) << "  " << Fmt("%10.3f", c.subspace_percent);
      if (c.refined) {
        os << "  " << Fmt("%16.6f", c.fraction) << "  " << Fmt("%13.6g", c.final_cost);
      }
      os << (c.selected ? "  <- selected" : "") << "\n";
    }
  }
  os << "Frequency response (Welch, " << frequency.segments << " segments of "
     << frequency.segment_samples << "; excited band " << Fmt("%.3g", frequency.excited_low_hz)
     << "-" << Fmt("%.3g", frequency.excited_high_hz) << " Hz; median relative error "
     << Fmt("%.3g", frequency.median_relative_error) << "):\n";
  os << "     f [Hz]   |G| data  phase data  coherence  |G| model  phase model\n";
  for (const auto& p : frequency.points) {
    os << "  " << Fmt("%9.4g", p.frequency_hz) << "  " << Fmt("%9.4g", p.empirical_magnitude)
       << "  " << Fmt("%10.1f", p.empirical_phase_deg) << "  " << Fmt("%9.3f", p.coherence) << "  "
       << Fmt("%9.4g", p.model_magnitude) << "  " << Fmt("%11.1f", p.model_phase_deg) << "\n";
  }
  os << "\nCeres:\n" << refinement.ceres_full_report;
  return os.str();
}

}  // namespace vsds::identify
