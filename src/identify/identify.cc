#include "identify/identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>

#include "common/error.h"
#include "common/linear_systems.h"
#include "identify/internal/feedthrough.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/pipeline.h"
#include "identify/internal/prediction_error.h"
#include "identify/internal/refine.h"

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
  if (!(robust_scale_sigmas >= 0.0) || !std::isfinite(robust_scale_sigmas))
    return fail("robust_scale_sigmas must be a finite number >= 0 (0 = the loss's own tuning)");
  if (!(outlier_threshold_sigmas > 0.0)) return fail("outlier_threshold_sigmas must be > 0");
  if (noise_model == NoiseModel::kInnovations && !refine)
    return fail("--noise-model innovations needs the refinement (drop --no-refine)");
  if (noise_model == NoiseModel::kInnovations && refinement.robust_loss != RobustLoss::kNone)
    return fail("--noise-model innovations is least squares (drop --robust-loss)");
  std::string sub;
  if (!subspace.IsValid(&sub)) return fail(sub);
  if (!refinement.IsValid(&sub)) return fail(sub);
  return true;
}

namespace {

std::vector<SubspaceExperiment> Refs(const std::vector<ingest::Log>& logs) {
  std::vector<SubspaceExperiment> r;
  for (const auto& l : logs) r.push_back({&l.u, &l.y});
  return r;
}

// The result for one order, with the fitted structure, parameters and initial states.
struct Candidate {
  StateSpaceModel model;
  IdentifySummary summary;
  double aic = std::numeric_limits<double>::quiet_NaN();
  ModelStructure structure;
  Eigen::VectorXd theta;
  Eigen::MatrixXd x0;
};

// The structure's matrices at θ and their derivatives with respect to θ (exact, by jets).
ModelSensitivity StructureMatrixDerivatives(const ModelStructure& s, const Eigen::VectorXd& theta) {
  const int p = s.num_params();
  std::vector<ParamJet> th(p);
  for (int i = 0; i < p; ++i) th[i] = ParamJet(theta[i], i);
  MatrixT<ParamJet> Aj, Bj, Cj, Dj;
  BuildStateSpace(s, th.data(), &Aj, &Bj, &Cj, &Dj);
  ModelSensitivity ms{JetValues(Aj), JetValues(Bj), JetValues(Cj), JetValues(Dj), {}, {}, {}, {}};
  for (int k = 0; k < p; ++k) {
    ms.dA.push_back(JetDerivatives(Aj, k));
    ms.dB.push_back(JetDerivatives(Bj, k));
    ms.dC.push_back(JetDerivatives(Cj, k));
    ms.dD.push_back(JetDerivatives(Dj, k));
  }
  return ms;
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

// ---- The steps of IdentifyOrder ----

// The parameterization for one order and delay (model_structure.h).
ModelStructure MakeStructure(const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                             int order, const DelaySetting& delay) {
  ModelStructure s;
  s.time_domain = o.time_domain;
  s.order = order;
  s.fit_d = o.fit_d;
  s.sample_time_s = logs.front().sample_time_s;
  s.delay_samples = delay.samples;
  s.delay_fraction = delay.fraction;
  s.fit_delay = delay.fit;
  if (o.allow_unstable) {
    int longest = 0;
    for (const auto& l : logs) longest = std::max(longest, l.num_samples());
    s.max_pole_radius = UnstablePoleRadiusBound(longest);
  }
  return s;
}

// The records as the subspace step sees them: the input shifted by the whole samples of the
// delay (the fraction is left to the refinement), decimated for a continuous fit. `refs` points
// into the vectors, so the struct is filled in place and never copied.
struct SubspaceData {
  int decimation = 1;
  std::vector<Eigen::VectorXd> du, dy, su;
  std::vector<SubspaceExperiment> refs;
  // Shared by the starts (the same records at up to three block-row counts); a cache.
  mutable SubspaceFactorCache factors;
  SubspaceData() = default;
  SubspaceData(const SubspaceData&) = delete;
  SubspaceData& operator=(const SubspaceData&) = delete;
};

void PrepareSubspaceData(const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                         const DelaySetting& delay, const ExcitedBand& band, SubspaceData* d) {
  d->decimation =
      SubspaceDecimation(o, logs.front().sample_time_s, ShortestRecord(logs), band.hi_hz);
  d->du.resize(logs.size());
  d->dy.resize(logs.size());
  d->su.resize(logs.size());
  for (size_t e = 0; e < logs.size(); ++e) {
    const Eigen::VectorXd* ue = &logs[e].u;
    if (delay.samples > 0) {
      d->su[e] = ShiftInput(logs[e].u, delay.samples);
      ue = &d->su[e];
    }
    if (d->decimation > 1) {
      d->du[e] = ingest::Decimate(*ue, d->decimation);
      d->dy[e] = ingest::Decimate(logs[e].y, d->decimation);
      d->refs.push_back({&d->du[e], &d->dy[e]});
    } else {
      d->refs.push_back({ue, &logs[e].y});
    }
  }
}

// The subspace options of the fit: the user's, with D and unstable poles as the fit wants.
SubspaceOptions FitSubspaceOptions(const IdentifyOptions& o) {
  SubspaceOptions so = o.subspace;
  so.estimate_d = o.fit_d;
  so.keep_unstable = o.allow_unstable;
  return so;
}

// Ranking of a whole-sample delay candidate: the subspace model's simulation fit on the data it
// was estimated from (decimated), from its own least-squares initial state; the full-rate
// conversion and fit are not needed to compare candidates.
void RankBySubspaceFit(const SubspaceData& d, int order, const SubspaceOptions& so,
                       IdentifySummary* sum) {
  const SubspaceResult sr = SubspaceIdentify(d.refs, order, so);
  sum->subspace_block_rows = sr.block_rows;
  sum->subspace_singular_values = sr.singular_values;
  PooledFit fit;
  for (size_t e = 0; e < d.refs.size(); ++e) {
    const Eigen::VectorXd yhat =
        SimulateDiscrete(sr.A, sr.B, sr.C, sr.D, sr.x0.col(e), *d.refs[e].u).col(0);
    fit.Add(*d.refs[e].y, yhat);
  }
  sum->subspace_estimation_percent = fit.PooledPercent();
}

// One start: the structured parameters of a subspace model and its initial states.
struct Start {
  ModelStructure structure;
  Eigen::VectorXd theta;
  Eigen::MatrixXd x0;
  bool stabilized = false;
};

// Residuals y − ŷ of the structure at θ on each record, from the initial states x0 (columns).
std::vector<Eigen::VectorXd> StructureResiduals(const ModelStructure& s,
                                                const Eigen::VectorXd& theta,
                                                const Eigen::MatrixXd& x0,
                                                const std::vector<ingest::Log>& logs) {
  std::vector<Eigen::VectorXd> r;
  for (size_t e = 0; e < logs.size(); ++e) {
    r.push_back(logs[e].y -
                SimulateStructure(s, theta, x0.col(static_cast<Eigen::Index>(e)), logs[e].u));
  }
  return r;
}

// The start of one spec (unstable subspace models reflected into the stable region, the label
// then says so), with its cost ½Σr² from least-squares initial states.
Start ComputeStart(const StartSpec& spec, const SubspaceData& d, const ModelStructure& s, int order,
                   const std::vector<ingest::Log>& logs, bool first, StartCandidate* sc,
                   IdentifySummary* sum) {
  Start st;
  const SubspaceResult sr = SubspaceIdentify(d.refs, order, spec.options, &d.factors);
  if (first) {
    sum->subspace_block_rows = sr.block_rows;
    sum->subspace_singular_values = sr.singular_values;
  }
  StateSpaceModel init;
  init.time_domain = TimeDomain::kDiscrete;
  init.sample_time_s = s.sample_time_s * d.decimation;
  init.A = sr.A;
  init.B = sr.B;
  init.C = sr.C;
  init.D = sr.D;
  if (s.time_domain == TimeDomain::kContinuous) init = DiscreteToContinuous(init);
  st.structure = s;
  st.theta = ParametersFromModel(&st.structure, init, &st.stabilized);
  if (st.stabilized) sc->label += " (reflected)";
  st.x0.resize(order, static_cast<Eigen::Index>(logs.size()));
  double cost = 0;
  for (size_t e = 0; e < logs.size(); ++e) {
    st.x0.col(e) = EstimateStructureInitialState(st.structure, st.theta, logs[e].u, logs[e].y);
    const Eigen::VectorXd yhat = SimulateStructure(st.structure, st.theta, st.x0.col(e), logs[e].u);
    cost += 0.5 * (logs[e].y - yhat).squaredNorm();
  }
  sc->start_cost = cost;
  return st;
}

// 1.4826·MAD of the structure's residuals on all estimation records.
double ResidualSigma(const ModelStructure& s, const Eigen::VectorXd& theta,
                     const Eigen::MatrixXd& x0, const std::vector<ingest::Log>& logs) {
  const auto res = StructureResiduals(s, theta, x0, logs);
  Eigen::Index total = 0;
  for (const auto& r : res) total += r.size();
  Eigen::VectorXd all(total);
  Eigen::Index k = 0;
  for (const auto& r : res) {
    all.segment(k, r.size()) = r;
    k += r.size();
  }
  return RobustSigma(all);
}

// The scale of the robust loss for the residual noise σ: the loss's 95 %-efficiency tuning
// constant (Huber 1.345 σ, Cauchy 2.385 σ; Holland & Welsch 1977) or robust_scale_sigmas · σ.
double RobustScale(const IdentifyOptions& o, double sigma) {
  const double c = o.robust_scale_sigmas > 0                        ? o.robust_scale_sigmas
                   : o.refinement.robust_loss == RobustLoss::kHuber ? 1.345
                                                                    : 2.385;
  // A noise-free record has σ = 0; the scale then is a tiny fraction of the output's spread
  // (the loss is quadratic for every residual the noise-free fit leaves).
  return c * std::max(sigma, 1e-12);
}

// The refinement options of the fit, with the robust loss's scale from the start's residuals.
RefineOptions FitRefineOptions(const IdentifyOptions& o, const Start& start,
                               const std::vector<ingest::Log>& logs, IdentifySummary* sum) {
  RefineOptions ro = o.refinement;
  if (ro.robust_loss == RobustLoss::kNone || !o.refine) return ro;
  sum->robust.loss = ro.robust_loss;
  if (ro.robust_scale > 0) {
    sum->robust.scale = ro.robust_scale;
    sum->robust.scale_source = "given";
    return ro;
  }
  sum->robust.noise_sigma = ResidualSigma(start.structure, start.theta, start.x0, logs);
  if (!std::isfinite(sum->robust.noise_sigma)) {
    throw ComputationError("the subspace start's residuals are not finite: no robust scale");
  }
  ro.robust_scale = RobustScale(o, sum->robust.noise_sigma);
  sum->robust.scale = ro.robust_scale;
  sum->robust.scale_source = "1.4826*MAD of the subspace start's residuals";
  return ro;
}

// The full refinement from the selected start. With a robust loss whose scale came from the
// data, the scale is re-estimated from the refined model's residuals and the fit repeated until
// it has settled (pipeline.h RefineUntilScaleSettles: the start's residuals overstate the noise
// when the start is poor; the refined ones are the estimate the loss should use).
RefineResult FullRefinement(const ModelStructure& s, const Eigen::VectorXd& theta_start,
                            const Eigen::MatrixXd& x0_start,
                            const std::vector<SubspaceExperiment>& refs,
                            const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                            RefineOptions ro, IdentifySummary* sum) {
  RefineResult r;
  if (ro.robust_loss == RobustLoss::kNone || o.refinement.robust_scale > 0) {
    r = Refine(s, theta_start, refs, x0_start, ro);
    sum->robust.loop = {1, 0.0, true, false};
    return r;
  }
  double sigma = 0, scale = 0;
  const auto refine = [&](int round) {
    const double initial_cost = r.initial_cost;
    r = round == 1 ? Refine(s, theta_start, refs, x0_start, ro)
                   : Refine(s, r.theta, refs, r.x0, ro);
    if (round > 1) r.initial_cost = initial_cost;
  };
  const auto moved = [&] {
    sigma = ResidualSigma(s, r.theta, r.x0, logs);
    scale = RobustScale(o, sigma);
    return std::abs(scale - ro.robust_scale) / ro.robust_scale;
  };
  const auto take = [&] {
    ro.robust_scale = scale;
    sum->robust.noise_sigma = sigma;
    sum->robust.scale = scale;
    sum->robust.scale_source = "1.4826*MAD of the refined model's residuals";
  };
  sum->robust.loop = RefineUntilScaleSettles(refine, moved, take);
  return r;
}

// Outliers of the structure's residuals on the estimation (and validation) records.
OutlierReport StructureOutliers(const ModelStructure& s, const Eigen::VectorXd& theta,
                                const Eigen::MatrixXd& x0, const std::vector<ingest::Log>& logs,
                                double threshold) {
  std::vector<ResidualRecord> records;
  const auto res = StructureResiduals(s, theta, x0, logs);
  for (size_t e = 0; e < logs.size(); ++e) {
    records.push_back({logs[e].source, logs[e].start_time_s, logs[e].sample_time_s, res[e]});
  }
  return FindOutliers(records, threshold);
}

// Step 3b (--noise-model innovations): the prediction-error fit from the output-error optimum
// (prediction_error.h). θ becomes the innovations model's, the covariance its; *x0 the
// simulation initial states of the new θ (least squares per record, as every simulation fit),
// so that the fits below are simulation fits as for output error; the one-step-ahead fits and the
// innovations' whiteness are added.
void PredictionErrorStep(const ModelStructure& s, const std::vector<ingest::Log>& logs,
                         const std::vector<ingest::Log>& validation, const IdentifyOptions& o,
                         Eigen::VectorXd* theta, Eigen::MatrixXd* x0, IdentifySummary* sum) {
  const auto t_pe = std::chrono::steady_clock::now();
  auto& pe = sum->prediction;
  pe.run = true;
  PooledFit output_error;
  for (size_t e = 0; e < logs.size(); ++e)
    output_error.Add(logs[e].y, SimulateStructure(s, *theta, x0->col(e), logs[e].u));
  pe.output_error_estimation_percent = output_error.PooledPercent();
  pe.fit = RefinePredictionError(s, *theta, Refs(logs), o.refinement);
  *theta = pe.fit.theta;
  sum->refinement.theta_covariance = pe.fit.theta_covariance;
  sum->refinement.covariance_ok = pe.fit.covariance_ok;
  sum->refinement.covariance_message = pe.fit.covariance_message;
  if (!pe.fit.converged) {
    sum->warnings.push_back("prediction-error refinement stopped before convergence: " +
                            pe.fit.termination);
  }
  PooledFit one_step;
  Eigen::VectorXd innovations(sum->estimation_samples);
  Eigen::Index at = 0;
  for (size_t e = 0; e < logs.size(); ++e) {
    x0->col(e) = EstimateStructureInitialState(s, *theta, logs[e].u, logs[e].y);
    const Eigen::VectorXd yhat =
        PredictStructure(s, *theta, pe.fit.K, pe.fit.x0.col(e), logs[e].u, logs[e].y);
    one_step.Add(logs[e].y, yhat);
    innovations.segment(at, yhat.size()) = logs[e].y - yhat;
    at += yhat.size();
  }
  pe.estimation_one_step_percent = one_step.PooledPercent();
  pe.innovation_std = std::sqrt(one_step.SquaredError() / static_cast<double>(at));
  pe.whiteness = ResidualWhitenessTest(innovations, o.correlation_lags);
  for (const auto& v : validation) {
    const Eigen::VectorXd xv = EstimatePredictorInitialState(s, *theta, pe.fit.K, v.u, v.y);
    const double f = FitPercent(v.y, PredictStructure(s, *theta, pe.fit.K, xv, v.u, v.y));
    pe.validation_one_step_percents.push_back(f);
    if (std::isnan(pe.validation_one_step_percent) || f < pe.validation_one_step_percent)
      pe.validation_one_step_percent = f;
  }
  sum->refinement_seconds += SecondsSince(t_pe);
}

void ReportDelay(const ModelStructure& s, const Eigen::VectorXd& theta, IdentifySummary* sum) {
  sum->input_delay_s = s.DelaySeconds(theta.data());
  sum->input_delay_estimated = s.fit_delay;
  sum->input_delay_samples = s.delay_samples;
  sum->input_delay_fraction = s.fit_delay ? theta[s.delay_param_index()] : s.delay_fraction;
  if (s.fit_delay && sum->refinement.covariance_ok) {
    const int k = s.delay_param_index();
    sum->input_delay_std_s =
        std::sqrt(std::max(sum->refinement.theta_covariance(k, k), 0.0)) * s.sample_time_s;
  }
}

// Step 4a (pipeline.h EvaluateFits): the estimation records from the refined initial states x0,
// the validation records from least-squares ones. Returns the AIC (θ and the initial states
// counted).
double EvaluateStructureFits(const ModelStructure& s, const Eigen::VectorXd& theta,
                             const Eigen::MatrixXd& x0, const std::vector<ingest::Log>& logs,
                             const std::vector<ingest::Log>& validation, const IdentifyOptions& o,
                             IdentifySummary* sum) {
  const auto estimation_yhat = [&](size_t e) {
    return SimulateStructure(s, theta, x0.col(static_cast<Eigen::Index>(e)), logs[e].u);
  };
  const auto validation_yhat = [&](const ingest::Log& v) {
    return SimulateStructure(s, theta, EstimateStructureInitialState(s, theta, v.u, v.y), v.u);
  };
  const int parameters = s.num_params() + s.order * static_cast<int>(logs.size());
  return EvaluateFits(logs, validation, parameters, o, estimation_yhat, validation_yhat, sum);
}

// The SISO side of every step of the order driver (pipeline.h IdentifyOrderSteps): the
// structure's parameters θ (model_structure.h) refined by refine.cc, with the steps only this
// structure has: the robust loss's scale, the input delay, the prediction-error fit and the
// frequency response.
struct SisoPath {
  using Candidate = identify::Candidate;
  using Start = identify::Start;
  // One start's structure and parameters as refined so far (not, shortly or fully).
  struct Fitted {
    ModelStructure structure;
    Eigen::VectorXd theta;
    Eigen::MatrixXd x0;
    bool stabilized = false;
  };
  // The best start after its short refinement is the one refined fully. Refining the best two
  // (as MIMO does), compared by ln of the residual noise σ, was measured on every DaISy SISO row
  // of run_peers.py and data/logs' pitch chirp: no fit moved by more than 2e-6 points except
  // flutter order 8, where the runner-up reaches a lower estimation cost (8.03 against 8.53, both
  // at the 100-iteration cap) that validates 13.4 points lower (41.8 % against 55.3 %: that
  // validation input lies 92 % outside the estimation band); a second full refinement pays
  // nowhere on SISO records.
  static constexpr int kFullyRefinedStarts = 1;

  const std::vector<ingest::Log>& logs;
  const std::vector<ingest::Log>& validation;
  const IdentifyOptions& o;
  const int order;
  const DelaySetting delay;
  const std::vector<std::string> input_names;
  const bool stable_structure;
  const ModelStructure s;
  const std::vector<SubspaceExperiment> refs;
  SubspaceData d;
  RefineOptions ro;

  SisoPath(const std::vector<ingest::Log>& l, const std::vector<ingest::Log>& v,
           const IdentifyOptions& opt, int n, const DelaySetting& ds)
      : logs(l),
        validation(v),
        o(opt),
        order(n),
        delay(ds),
        input_names{opt.input.name},
        stable_structure(!opt.allow_unstable),
        s(MakeStructure(l, opt, n, ds)),
        refs(Refs(l)),
        ro(opt.refinement) {}

  std::vector<Start> Starts(const ExcitedBand& band, IdentifySummary* sum) {
    PrepareSubspaceData(logs, o, delay, band, &d);
    sum->subspace_decimation = d.decimation;
    std::vector<Start> starts;
    const auto compute = [&](const StartSpec& spec, StartCandidate* sc) {
      // The report's block rows and singular values: of the first start that computes.
      return ComputeStart(spec, d, s, order, logs, sum->subspace_singular_values.size() == 0, sc,
                          sum);
    };
    ComputeStarts(StartSpecs(FitSubspaceOptions(o), o, order, 1, sum->estimation_samples, true), "",
                  compute, &starts, &sum->starts);
    return starts;
  }

  // The default start's fit and stabilization (the report's "subspace" line).
  void ReportDefaultStart(const Start& st, IdentifySummary* sum) const {
    sum->initial_model_stabilized = st.stabilized;
    PooledFit fit;
    for (size_t e = 0; e < logs.size(); ++e) {
      fit.Add(logs[e].y, SimulateStructure(st.structure, st.theta, st.x0.col(e), logs[e].u));
    }
    sum->subspace_estimation_percent = fit.PooledPercent();
  }

  // The robust loss's scale, from the default start's residuals.
  void PrepareRefinement(const std::vector<Start>& starts, IdentifySummary* sum) {
    ro = FitRefineOptions(o, starts[FirstUsableStart(sum->starts)], logs, sum);
  }

  double ShortRefine(const Start& st, Fitted* f, bool* converged) const {
    const RefineResult r = Refine(st.structure, st.theta, refs, st.x0, ShortRefineOptions(ro, o));
    *f = {st.structure, r.theta, r.x0, st.stabilized};
    *converged = r.converged;
    return r.final_cost;
  }

  Fitted Unrefined(const Start& st) const { return {st.structure, st.theta, st.x0, st.stabilized}; }

  // The full refinement (FullRefinement) from `from`. A refinement that fails (diverges: every
  // step refused) is a ComputationError naming, when the start's residuals have outliers, where
  // they are. The report's "cost a -> b" runs from the subspace model, not from its short
  // refinement (with a robust loss both ends are of the robust cost, from the full solve).
  std::pair<Fitted, double> RefineFully(const Start& st, const StartCandidate& sc, Fitted from,
                                        IdentifySummary* trial) const {
    try {
      trial->refinement =
          FullRefinement(from.structure, from.theta, from.x0, refs, logs, o, ro, trial);
    } catch (const ComputationError& e) {
      const OutlierReport out =
          StructureOutliers(st.structure, st.theta, st.x0, logs, o.outlier_threshold_sigmas);
      std::string why = OneLine(e.what());
      if (out.count > 0)
        why += "; the start model's residuals show " + OutlierWarning(out, ro.robust_loss);
      throw ComputationError(why);
    }
    if (ro.robust_loss == RobustLoss::kNone) trial->refinement.initial_cost = sc.start_cost;
    from.theta = trial->refinement.theta;
    from.x0 = trial->refinement.x0;
    return {from, std::numeric_limits<double>::quiet_NaN()};
  }

  void AfterRefinement(Fitted* f, IdentifySummary* sum) const {
    if (o.noise_model == NoiseModel::kInnovations)
      PredictionErrorStep(f->structure, logs, validation, o, &f->theta, &f->x0, sum);
    ReportDelay(f->structure, f->theta, sum);
  }

  StateSpaceModel Model(const Fitted& f) const {
    StateSpaceModel m = ModelFor(f.structure, f.theta);
    m.name = o.name;
    m.input = o.input;
    m.output = o.output;
    return m;
  }

  double EvaluateFits(const Fitted& f, IdentifySummary* sum) const {
    return EvaluateStructureFits(f.structure, f.theta, f.x0, logs, validation, o, sum);
  }

  void Statistics(const Fitted& f, const StateSpaceModel& model, IdentifySummary* sum) const {
    const double ts = s.sample_time_s;
    PoleAndGainStatistics(StructureMatrixDerivatives(f.structure, f.theta), s.time_domain,
                          s.time_domain, ts, sum->refinement.theta_covariance,
                          sum->refinement.covariance_ok, sum);
    sum->frequency =
        CompareFrequencyResponse(logs.front().u, logs.front().y, ts, model, o.frequency_points);
  }

  std::string StartWarning(const Fitted& f) const {
    return f.stabilized ? "the subspace model was unstable; its unstable poles were reflected "
                          "into the stable region before refinement"
                        : "";
  }

  void Keep(const Fitted& f, Candidate* c) const {
    c->structure = f.structure;
    c->theta = f.theta;
    c->x0 = f.x0;
  }
};

// One order with one delay setting (pipeline.h IdentifyOrderSteps); with delay.subspace_only
// only the subspace fit that ranks a delay candidate.
Candidate IdentifyOrder(const std::vector<ingest::Log>& logs, const IdentifyOptions& o, int order,
                        const std::vector<ingest::Log>& validation,
                        const DelaySetting& delay = DelaySetting()) {
  if (delay.subspace_only) {
    Candidate c;
    SubspaceData d;
    PrepareSubspaceData(logs, o, delay,
                        InputsExcitedBand(logs.front().u, logs.front().sample_time_s), &d);
    RankBySubspaceFit(d, order, FitSubspaceOptions(o), &c.summary);
    return c;
  }
  SisoPath path(logs, validation, o, order, delay);
  return IdentifyOrderSteps(path);
}

// ---- The input delay search ----

// A fraction within this of 0 or 1 sits on the bound: the optimum lies in the neighbouring
// sample interval (the fraction's resolution in a converged fit is ~1e-6 or better).
constexpr double kOnBound = 1e-4;

// Whole-sample candidates 0..max_d ranked by their subspace fit; the index of the best (-1: none).
int RankDelayCandidates(const std::vector<ingest::Log>& logs, const IdentifyOptions& o, int order,
                        const std::vector<ingest::Log>& validation,
                        std::vector<DelayCandidate>* table) {
  int start = -1;
  for (int d = 0; d < static_cast<int>(table->size()); ++d) {
    DelayCandidate& t = (*table)[d];
    t.delay_samples = d;
    DelaySetting rank;
    rank.samples = d;
    rank.subspace_only = true;
    try {
      t.subspace_percent =
          IdentifyOrder(logs, o, order, validation, rank).summary.subspace_estimation_percent;
    } catch (const ComputationError&) {
      continue;  // NaN: this shift gave no subspace model
    }
    if (std::isfinite(t.subspace_percent) &&
        (start < 0 || t.subspace_percent > (*table)[start].subspace_percent)) {
      start = d;
    }
  }
  return start;
}

Candidate FitDelayFraction(const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                           int order, const std::vector<ingest::Log>& validation, int samples) {
  DelaySetting fit;
  fit.samples = samples;
  fit.fraction = 0.5;  // the middle of the sample interval: no side preferred
  fit.fit = true;
  return IdentifyOrder(logs, o, order, validation, fit);
}

// From the best-ranked candidate, refine the fraction and walk one sample at a time while the
// fraction ends on a bound and the cost falls; the best candidate's index in *best_d.
Candidate WalkDelay(const std::vector<ingest::Log>& logs, const IdentifyOptions& o, int order,
                    const std::vector<ingest::Log>& validation, int start,
                    std::vector<DelayCandidate>* table, int* best_d) {
  // While walking, a candidate whose fraction runs into a bound converges slowly (the projected
  // steps shrink against it): 6 iterations tell the direction (2-4 suffice for an interior
  // optimum from the subspace start); the selected candidate is re-run to convergence if needed.
  constexpr int kWalkMaxIterations = 6;
  IdentifyOptions walk = o;
  walk.refinement.max_iterations = std::min(o.refinement.max_iterations, kWalkMaxIterations);
  walk.refinement.polish_max_iterations =
      std::min(o.refinement.polish_max_iterations, kWalkMaxIterations);
  const int max_d = static_cast<int>(table->size()) - 1;
  Candidate best;
  *best_d = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int d = start;;) {
    Candidate c = FitDelayFraction(logs, walk, order, validation, d);
    const double f = c.summary.input_delay_fraction;
    const double cost = c.summary.refinement.final_cost;
    DelayCandidate& t = (*table)[d];
    t.refined = true;
    t.fraction = f;
    t.final_cost = cost;
    if (!(cost < best_cost)) break;
    best_cost = cost;
    best = std::move(c);
    *best_d = d;
    const int step = f < kOnBound && d > 0 ? -1 : (f > 1.0 - kOnBound && d < max_d ? 1 : 0);
    if (step == 0 || (*table)[d + step].refined) break;
    d += step;
  }
  return best;
}

// The input delay of the options for one order: fixed, or searched (IdentifyOptions explains how).
Candidate IdentifyOrderWithDelay(const std::vector<ingest::Log>& logs, const IdentifyOptions& o,
                                 int order, const std::vector<ingest::Log>& validation) {
  const double ts = logs.front().sample_time_s;
  if (!o.estimate_input_delay) {
    DelaySetting fixed;
    SplitDelay(o.input_delay_s, ts, &fixed.samples, &fixed.fraction);
    if (o.time_domain == TimeDomain::kDiscrete && fixed.fraction != 0.0) {
      throw InputError("identify: --input-delay " + Fmt("%.9g", o.input_delay_s) +
                       " s: a discrete model's delay must be a whole number of samples of " +
                       Fmt("%.9g", ts) + " s");
    }
    return IdentifyOrder(logs, o, order, validation, fixed);
  }
  const int max_d = static_cast<int>(std::floor(o.max_input_delay_s / ts + 1e-9));
  std::vector<DelayCandidate> table(max_d + 1);
  const int start = RankDelayCandidates(logs, o, order, validation, &table);
  if (start < 0) {
    throw ComputationError("identify: no whole-sample delay candidate 0.." + std::to_string(max_d) +
                           " gave a subspace model");
  }
  int best_d = -1;
  Candidate best = WalkDelay(logs, o, order, validation, start, &table, &best_d);
  if (!best.summary.refinement.converged) {
    best = FitDelayFraction(logs, o, order, validation, best_d);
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

// ---- The feedthrough decided by the data (internal/feedthrough.h) ----

// The D = 0 fit's sensitivities for the score test: X = [∂ŷ/∂θ | every record's ∂ŷ/∂x0], and
// J_D = u delayed as the model delays it.
FeedthroughScore SisoFeedthroughScore(const Candidate& c, const std::vector<ingest::Log>& logs,
                                      int lags) {
  const ModelStructure& s = c.structure;
  const int P = s.num_params(), n = s.order, E = static_cast<int>(logs.size());
  std::vector<FeedthroughRecord> records(E);
  for (int e = 0; e < E; ++e) {
    const StructureSensitivity sens =
        SimulateStructureSensitivity(s, c.theta, c.x0.col(e), logs[e].u);
    FeedthroughRecord& rec = records[e];
    rec.residuals = logs[e].y - sens.y;
    rec.fitted = Eigen::MatrixXd::Zero(rec.residuals.size(), P + n * E);
    rec.fitted.leftCols(P) = sens.d_theta;
    rec.fitted.middleCols(P + n * e, n) = sens.d_x0;
    rec.d_columns = ShiftInput(logs[e].u, s.delay_samples);
  }
  return ScoreTestOfFeedthrough(records, 1, lags);
}

// The order's fit with the feedthrough as the options say (DecideFeedthrough).
Candidate IdentifyOrderWithFeedthrough(const std::vector<ingest::Log>& logs,
                                       const IdentifyOptions& o, int order,
                                       const std::vector<ingest::Log>& validation) {
  const auto fit = [&](bool with_d) {
    IdentifyOptions fo = o;
    fo.fit_d = with_d;
    return IdentifyOrderWithDelay(logs, fo, order, validation);
  };
  // A fractional delay holds the input across the sample: a feedthrough's held input would jump
  // with the delay fraction.
  const auto reason = [](const Candidate& c) {
    return c.structure.delay_fraction > 0.0 ? std::string("fractional input delay") : std::string();
  };
  const auto score = [&](const Candidate& c) {
    return SisoFeedthroughScore(c, logs, o.correlation_lags);
  };
  return DecideFeedthrough<Candidate>(o, fit, reason, score);
}

}  // namespace

IdentifyResult Identify(const std::vector<ingest::Log>& logs, const IdentifyOptions& options,
                        const std::vector<ingest::Log>& validation) {
  CheckRecordsAgainstOptions(options, logs, validation);
  return IdentifyRecords<Candidate>(logs, options, validation, [&](int n) {
    return IdentifyOrderWithFeedthrough(logs, options, n, validation);
  });
}

}  // namespace vsds::identify
