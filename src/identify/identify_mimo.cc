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
#include "identify/internal/feedthrough.h"
#include "identify/internal/mimo_refine.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/pipeline.h"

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
  Eigen::MatrixXd A, B, C, D;  // discrete at the data's sample time
};

// What every step of one order's identification reads: the records, the options, the model
// structure, the sample time and the estimation experiments (views of `logs`, which must outlive
// this).
struct OrderInputs {
  const std::vector<MimoLog>& logs;
  const std::vector<MimoLog>& validation;
  const IdentifyOptions& o;
  MimoStructure s;
  double ts;
  std::vector<MimoExperiment> ex;
};

// The structure of an order-`order` model of these logs (sizes from the first record, D fitted
// as the options say).
MimoStructure MakeMimoStructure(const std::vector<MimoLog>& logs, const IdentifyOptions& o,
                                int order) {
  MimoStructure s;
  s.n = order;
  s.m = static_cast<int>(logs.front().u.cols());
  s.p = static_cast<int>(logs.front().y.cols());
  s.fit_d = o.fit_d;
  return s;
}

// The subspace step's data: the records themselves, or each channel through the same
// anti-aliasing decimator (equal output lengths). `ex` views `u` / `y` or the records.
struct SubspaceData {
  std::vector<Eigen::MatrixXd> u, y;
  std::vector<MimoExperiment> ex;
  // Shared by the starts of these records (three block-row counts, two weightings); a cache.
  mutable SubspaceFactorCache factors;
};
void SubspaceExperiments(const std::vector<MimoLog>& logs, int decimation, SubspaceData* d) {
  d->u.resize(logs.size());
  d->y.resize(logs.size());
  for (size_t e = 0; e < logs.size(); ++e) {
    if (decimation <= 1) {
      d->ex.emplace_back(logs[e].u, logs[e].y);
      continue;
    }
    const int m = static_cast<int>(logs[e].u.cols()), p = static_cast<int>(logs[e].y.cols());
    for (int k = 0; k < m; ++k) {
      const Eigen::VectorXd c = ingest::Decimate(logs[e].u.col(k), decimation);
      if (k == 0) d->u[e].resize(c.size(), m);
      d->u[e].col(k) = c;
    }
    for (int j = 0; j < p; ++j) {
      const Eigen::VectorXd c = ingest::Decimate(logs[e].y.col(j), decimation);
      if (j == 0) d->y[e].resize(c.size(), p);
      d->y[e].col(j) = c;
    }
    d->ex.emplace_back(d->u[e], d->y[e]);
  }
}

// A subspace model as a start of the refinement, whose domain is discrete at the log's rate: a
// model of decimated data for a continuous fit goes decimated rate → continuous → ZOH at the
// log's rate. ComputationError unless strictly stable.
MimoStart StartAtLogRate(const SubspaceResult& sr, const IdentifyOptions& o, double ts,
                         int decimation) {
  MimoStart st{sr.A, sr.B, sr.C, sr.D};
  if (o.time_domain == TimeDomain::kContinuous && decimation > 1) {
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
  return st;
}

// The start of one spec computed from `sub`, with its simulation cost on the estimation data of
// `in` in *sc; `to_cost_units` scales the outputs of a model of `sub` into those of `in` (ones
// when `sub` holds in's records). The first start that computes gives the report's block rows and
// singular values.
MimoStart ComputeStart(const OrderInputs& in, const StartSpec& spec, const SubspaceData& sub,
                       int decimation, const Eigen::VectorXd& to_cost_units, StartCandidate* sc,
                       IdentifySummary* sum) {
  const SubspaceResult sr = SubspaceIdentifyMimo(sub.ex, in.s.n, spec.options, &sub.factors);
  if (sum->subspace_singular_values.size() == 0) {
    sum->subspace_block_rows = sr.block_rows;
    sum->subspace_singular_values = sr.singular_values;
  }
  MimoStart st = StartAtLogRate(sr, in.o, in.ts, decimation);
  st.C = to_cost_units.asDiagonal() * st.C;
  st.D = to_cost_units.asDiagonal() * st.D;
  Eigen::MatrixXd x0;
  sc->start_cost = SimulationCost(st.A, st.B, st.C, st.D, in.ex, &x0);
  return st;
}

// Every start of `specs` from `sub` (ComputeStart), appended to *starts and sum->starts under the
// failed-start policy of pipeline.h ComputeStarts; `suffix` is added to the labels.
void ComputeStartsFrom(const OrderInputs& in, const std::vector<StartSpec>& specs,
                       const SubspaceData& sub, int decimation,
                       const Eigen::VectorXd& to_cost_units, const std::string& suffix,
                       std::vector<MimoStart>* starts, IdentifySummary* sum) {
  const auto compute = [&](const StartSpec& spec, StartCandidate* sc) {
    return ComputeStart(in, spec, sub, decimation, to_cost_units, sc, sum);
  };
  ComputeStarts(specs, suffix, compute, starts, &sum->starts);
}

// The discrete model (at the log's rate) the validation step evaluates, with the estimation
// records' initial states (n × records).
struct MimoFitted {
  Eigen::MatrixXd A, B, C, D, x0;
};

// A start as it stands, its initial states by least squares.
MimoFitted FittedFromStart(const OrderInputs& in, const MimoStart& st) {
  MimoFitted f{st.A, st.B, st.C, st.D, {}};
  SimulationCost(f.A, f.B, f.C, f.D, in.ex, &f.x0);
  return f;
}

// The full refinement's figures in the report's generic refinement fields (shared with SISO);
// `initial` is the winning start's cost.
void CopyRefinementSummary(double initial, IdentifySummary* sum) {
  const MimoRefineResult& r = sum->mimo_refinement;
  sum->refinement.initial_cost = initial;
  sum->refinement.final_cost = r.final_cost;
  sum->refinement.converged = r.converged;
  sum->refinement.termination = r.termination;
  sum->refinement.single_shooting_iterations = r.iterations;
  sum->refinement.covariance_ok = r.covariance_ok;
  sum->refinement.covariance_message = r.covariance_message;
  sum->refinement.ceres_brief_report = r.ceres_brief_report;
  sum->refinement.ceres_full_report = r.ceres_full_report;
}

// ---- The scale-invariant cost ----
// Weighting the outputs by w (cost ½ Σ_o w_o² ‖y_o − ŷ_o‖²) is the raw cost of the scaled data
// y_o → w_o y_o fitted by the model with rows w_o C_o, w_o D_o (A, B and the states unchanged),
// so the starts' costs and the refinement run unchanged on scaled copies of the records, and the
// model is scaled back.

std::vector<MimoLog> ScaleOutputs(const std::vector<MimoLog>& logs, const Eigen::VectorXd& w) {
  std::vector<MimoLog> r = logs;
  for (auto& l : r) l.y = l.y * w.asDiagonal();
  return r;
}

// The model of outputs scaled by `ratio` (C and D rows times ratio_o).
MimoFitted ScaleModelOutputs(MimoFitted f, const Eigen::VectorXd& ratio) {
  f.C = ratio.asDiagonal() * f.C;
  f.D = ratio.asDiagonal() * f.D;
  return f;
}

// Standard deviation of each output pooled over the records (about each record's mean).
// InputError for an output constant on every record (no dynamics to identify, no scale).
Eigen::VectorXd OutputStd(const std::vector<MimoLog>& logs) {
  const Eigen::Index p = logs.front().y.cols();
  Eigen::VectorXd ss = Eigen::VectorXd::Zero(p);
  double n = 0;
  for (const auto& l : logs) {
    ss += (l.y.rowwise() - l.y.colwise().mean()).colwise().squaredNorm().transpose();
    n += static_cast<double>(l.num_samples());
  }
  Eigen::VectorXd sd = (ss / n).cwiseSqrt();
  for (Eigen::Index j = 0; j < p; ++j) {
    if (!(sd[j] > 0) || !std::isfinite(sd[j])) {
      throw InputError("identify: output " + logs.front().output_names[j] +
                       " is constant on every estimation record (" + logs.front().source +
                       "): it has no dynamics to identify");
    }
  }
  return sd;
}

// RMS residual of each output of f (initial states f.x0) on the records of `in`, their units.
Eigen::VectorXd ResidualRms(const OrderInputs& in, const MimoFitted& f) {
  Eigen::VectorXd ss = Eigen::VectorXd::Zero(in.s.p);
  double n = 0;
  for (size_t e = 0; e < in.logs.size(); ++e) {
    const Eigen::MatrixXd r =
        in.logs[e].y - SimulateMimo(f.A, f.B, f.C, f.D, f.x0.col(e), in.logs[e].u);
    ss += r.colwise().squaredNorm().transpose();
    n += static_cast<double>(r.rows());
  }
  return (ss / n).cwiseSqrt();
}

// A noise estimate below this fraction of its output's standard deviation (a fit above
// 99.9999 %) is rounding, not noise: it is raised to it, so that noise-free outputs keep finite,
// equal normalized weights instead of weights decided by rounding.
constexpr double kMinRelativeNoise = 1e-6;

// The result of the weighted refinement: the model (output units), the final weights and the
// noise std per output (output units) of the final model.
struct WeightedFit {
  MimoFitted model;
  Eigen::VectorXd w, sigma;
};

// The full refinement with the outputs weighted by 1/σ_o, σ_o the RMS residual per output of the
// current model (the maximum-likelihood weights of independent Gaussian output noise),
// re-estimated from the refined model and the fit repeated until no σ_o moves by more than
// pipeline.h kScaleSettled (RefineUntilScaleSettles). `f`: the start after its short refinement,
// output units; `start`: the start as computed (output units), whose cost under the final weights
// is the report's initial cost.
WeightedFit RefineWeighted(const OrderInputs& in, const Eigen::VectorXd& output_std, MimoFitted f,
                           const MimoFitted& start, IdentifySummary* sum) {
  WeightedFit wf;
  Eigen::VectorXd sigma = ResidualRms(in, f).cwiseMax(kMinRelativeNoise * output_std);
  const auto refine = [&](int /*round*/) {
    wf.w = sigma.cwiseInverse();
    const MimoFitted fw = ScaleModelOutputs(f, wf.w);
    const std::vector<MimoLog> wlogs = ScaleOutputs(in.logs, wf.w);
    sum->mimo_refinement =
        RefineMimo(in.s, fw.A, fw.B, fw.C, fw.D, Experiments(wlogs), fw.x0, in.o.refinement);
    const MimoRefineResult& r = sum->mimo_refinement;
    f = ScaleModelOutputs({r.A, r.B, r.C, r.D, r.x0}, sigma);
  };
  const auto moved = [&] {
    wf.sigma = ResidualRms(in, f).cwiseMax(kMinRelativeNoise * output_std);
    return ((wf.sigma - sigma).array().abs() / sigma.array()).maxCoeff();
  };
  sum->weighting = RefineUntilScaleSettles(refine, moved, [&] { sigma = wf.sigma; });
  const MimoFitted sw = ScaleModelOutputs(start, wf.w);
  const std::vector<MimoLog> wlogs = ScaleOutputs(in.logs, wf.w);
  Eigen::MatrixXd x0;
  const double initial = SimulationCost(sw.A, sw.B, sw.C, sw.D, Experiments(wlogs), &x0);
  sum->mimo_refinement.initial_cost = initial;
  CopyRefinementSummary(initial, sum);
  wf.model = f;
  return wf;
}

struct MimoCandidate {
  StateSpaceModel model;
  IdentifySummary summary;
  double aic = std::numeric_limits<double>::quiet_NaN();
  WeightedFit fit;  // the discrete model at the log's rate and its output weights
};

// The identified model in the options' time domain, named, with its channels.
StateSpaceModel MimoModel(const OrderInputs& in, const MimoFitted& f) {
  StateSpaceModel discrete;
  discrete.time_domain = TimeDomain::kDiscrete;
  discrete.sample_time_s = in.ts;
  discrete.A = f.A;
  discrete.B = f.B;
  discrete.C = f.C;
  discrete.D = f.D;
  StateSpaceModel model =
      in.o.time_domain == TimeDomain::kContinuous ? DiscreteToContinuous(discrete) : discrete;
  model.name = in.o.name;
  if (!in.o.inputs.empty()) model.input = in.o.inputs.front();
  if (!in.o.outputs.empty()) model.output = in.o.outputs.front();
  model.inputs = in.o.inputs;
  model.outputs = in.o.outputs;
  return model;
}

// Step 4a (pipeline.h EvaluateFits): the estimation records from the refinement's initial states,
// the validation records from the initial state by least squares under the output weights w, as
// in the refinement. Returns the AIC (the tangent coordinates and the initial states counted).
double EvaluateMimoFits(const OrderInputs& in, const MimoFitted& f, const Eigen::VectorXd& w,
                        IdentifySummary* sum) {
  const MimoFitted fw = ScaleModelOutputs(f, w);
  const auto estimation_yhat = [&](size_t e) {
    return SimulateMimo(f.A, f.B, f.C, f.D, f.x0.col(e), in.logs[e].u);
  };
  const auto validation_yhat = [&](const MimoLog& v) {
    const Eigen::MatrixXd yw = v.y * w.asDiagonal();
    const Eigen::VectorXd xv =
        EstimateInitialStateMimo(fw.A, fw.B, fw.C, fw.D, MimoExperiment(v.u, yw));
    return SimulateMimo(f.A, f.B, f.C, f.D, xv, v.u);
  };
  const int parameters = in.s.tangent_size() + in.s.n * static_cast<int>(in.logs.size());
  return EvaluateFits(in.logs, in.validation, parameters, in.o, estimation_yhat, validation_yhat,
                      sum);
}

// Poles, DC gains and their standard deviations of the fitted model (the refinement's
// covariance, when it has one, is of the model of the outputs weighted by w: its DC-gain rows and
// their standard deviations are scaled back by 1/w_o).
void ModelStatistics(const OrderInputs& in, const MimoFitted& f, const Eigen::VectorXd& w,
                     IdentifySummary* sum) {
  const MimoRefineResult& r = sum->mimo_refinement;
  const MimoFitted fw = ScaleModelOutputs(f, w);
  // The weighted model and its derivatives along the refinement's DDLC tangent basis, the
  // coordinates of its covariance.
  ModelSensitivity ms{fw.A, fw.B, fw.C, fw.D, {}, {}, {}, {}};
  for (Eigen::Index k = 0; r.covariance_ok && k < r.tangent_basis.cols(); ++k) {
    Eigen::MatrixXd dA, dB, dC, dD;
    UnpackMimo(in.s, r.tangent_basis.col(k).data(), &dA, &dB, &dC, &dD);
    ms.dA.push_back(dA);
    ms.dB.push_back(dB);
    ms.dC.push_back(dC);
    ms.dD.push_back(dD);
  }
  PoleAndGainStatistics(ms, TimeDomain::kDiscrete, in.o.time_domain, in.ts, r.tangent_covariance,
                        r.covariance_ok, sum);
  const Eigen::VectorXd unscale = w.cwiseInverse();
  if (sum->dc_gain_matrix.size() > 0) {
    sum->dc_gain_matrix = unscale.asDiagonal() * sum->dc_gain_matrix;
    sum->dc_gain = sum->dc_gain_matrix(0, 0);
  }
  if (sum->dc_gain_matrix_std.size() > 0) {
    sum->dc_gain_matrix_std = unscale.asDiagonal() * sum->dc_gain_matrix_std;
    sum->dc_gain_std = sum->dc_gain_matrix_std(0, 0);
  }
}

// The MIMO side of every step of the order driver (pipeline.h IdentifyOrderSteps): the model's
// matrices refined in DDLC tangent coordinates by mimo_refine.cc, with the outputs weighted (the
// scale-invariant cost above). The starts' costs and the choice among them see every output
// divided by its standard deviation (`scaled`): no output's units decide them.
struct MimoPath {
  using Candidate = MimoCandidate;
  using Start = MimoStart;
  using Fitted = WeightedFit;  // the model in output units and its weights
  // Eight iterations tell a start in a poor basin from a good one, but not always the better of
  // two good ones (CD-player arm, order 4: the runner-up after 8 iterations ends at Σ ln σ
  // -4.7302 against the leader's -4.7285, estimation fits 77.19/81.46 % against 77.19/81.43 %);
  // the full refinement of the best two, compared by one criterion, decides.
  static constexpr int kFullyRefinedStarts = 2;

  const std::vector<MimoLog>& logs;
  const std::vector<MimoLog>& validation;
  const IdentifyOptions& o;
  const int order;
  const std::vector<std::string>& input_names;
  const bool stable_structure = true;
  const double ts;
  const Eigen::VectorXd output_std, w_scale;
  const std::vector<MimoLog> scaled_logs;
  const OrderInputs in, scaled;

  MimoPath(const std::vector<MimoLog>& l, const std::vector<MimoLog>& v, const IdentifyOptions& opt,
           int n)
      : logs(l),
        validation(v),
        o(opt),
        order(n),
        input_names(l.front().input_names),
        ts(l.front().sample_time_s),
        output_std(OutputStd(l)),
        w_scale(output_std.cwiseInverse()),
        scaled_logs(ScaleOutputs(l, w_scale)),
        in{l, v, opt, MakeMimoStructure(l, opt, n), ts, Experiments(l)},
        scaled{scaled_logs, v, opt, in.s, ts, Experiments(scaled_logs)} {}

  std::vector<Start> Starts(const ExcitedBand& band, IdentifySummary* sum) const {
    const int decimation = SubspaceDecimation(o, ts, ShortestRecord(logs), band.hi_hz);
    SubspaceOptions so = o.subspace;
    so.estimate_d = o.fit_d;
    so.bd_method = BdMethod::kSimulation;  // the MIMO B, D step (subspace.h)
    const std::vector<StartSpec> specs =
        StartSpecs(so, o, order, in.s.p, sum->estimation_samples, false);
    std::vector<Start> starts;
    // The subspace step on the outputs divided by their std (the default and single start).
    SubspaceData sub;
    SubspaceExperiments(scaled_logs, decimation, &sub);
    ComputeStartsFrom(scaled, specs, sub, decimation, Eigen::VectorXd::Ones(in.s.p), "", &starts,
                      sum);
    if (UseMultiStart(o, sum->estimation_samples)) {
      // With several starts, the same specs on the outputs as recorded: PO-MOESP's weighting of
      // the outputs is part of each start's bias, and on some records the recorded units' start
      // is the better one (CD-player arm, order 4: its N4SID start ends 5 points of validation
      // fit higher on the second output). These starts depend on the units; their costs and the
      // choice among all starts do not. Their Hankel factors are the scaled records' with the
      // output rows times the std (SubspaceFactorCache::SeedWithScaledOutputs).
      SubspaceData recorded;
      SubspaceExperiments(logs, decimation, &recorded);
      recorded.factors.SeedWithScaledOutputs(sub.factors, output_std);
      ComputeStartsFrom(scaled, specs, recorded, decimation, w_scale, ", recorded units", &starts,
                        sum);
    }
    sum->subspace_decimation = decimation;
    return starts;
  }

  // The default start's estimation fit (the report's "subspace" line).
  void ReportDefaultStart(const Start& st, IdentifySummary* sum) const {
    const MimoFitted f = FittedFromStart(scaled, st);
    PooledFit fit;
    for (size_t e = 0; e < scaled_logs.size(); ++e) {
      fit.Add(scaled_logs[e].y, SimulateMimo(f.A, f.B, f.C, f.D, f.x0.col(e), scaled_logs[e].u));
    }
    sum->subspace_estimation_percent = fit.PooledPercent();
  }

  void PrepareRefinement(const std::vector<Start>& /*starts*/, IdentifySummary* /*sum*/) const {}

  double ShortRefine(const Start& st, Fitted* f, bool* converged) const {
    const MimoFitted fs = FittedFromStart(scaled, st);
    const MimoRefineResult rr = RefineMimo(in.s, fs.A, fs.B, fs.C, fs.D, scaled.ex, fs.x0,
                                           ShortRefineOptions(o.refinement, o));
    f->model = ScaleModelOutputs({rr.A, rr.B, rr.C, rr.D, rr.x0}, output_std);
    *converged = rr.converged;
    return rr.final_cost;
  }

  // A start as it stands (output units), weighted by 1/output std.
  Fitted Unrefined(const Start& st) const {
    return {ScaleModelOutputs(FittedFromStart(scaled, st), output_std), w_scale, {}};
  }

  // The weighted full refinement (RefineWeighted); its criterion is Σ_o ln σ_o, the negative
  // log-likelihood (per sample) of independent Gaussian output noise with its variances
  // estimated: the criterion the weights minimize, comparable across different weights and units.
  std::pair<Fitted, double> RefineFully(const Start& st, const StartCandidate& /*sc*/,
                                        const Fitted& from, IdentifySummary* trial) const {
    const WeightedFit wf = RefineWeighted(in, output_std, from.model, Unrefined(st).model, trial);
    return {wf, wf.sigma.array().log().sum()};
  }

  void AfterRefinement(Fitted* f, IdentifySummary* sum) const {
    sum->output_std.assign(output_std.data(), output_std.data() + output_std.size());
    if (o.refine) {
      sum->output_noise_std.assign(f->sigma.data(), f->sigma.data() + f->sigma.size());
      sum->output_weighting =
          "1/noise std per output (RMS residual of the refined model, re-estimated until it "
          "settled); starts compared on the outputs divided by their std, the two best refined "
          "fully and compared by the sum of ln(noise std)";
    } else {
      sum->output_weighting = "1/output std (no refinement: no noise estimate)";
    }
    sum->output_weights.assign(f->w.data(), f->w.data() + f->w.size());
  }

  StateSpaceModel Model(const Fitted& f) const { return MimoModel(in, f.model); }

  double EvaluateFits(const Fitted& f, IdentifySummary* sum) const {
    return EvaluateMimoFits(in, f.model, f.w, sum);
  }

  void Statistics(const Fitted& f, const StateSpaceModel& /*model*/, IdentifySummary* sum) const {
    ModelStatistics(in, f.model, f.w, sum);
  }

  std::string StartWarning(const Fitted& /*f*/) const { return ""; }
  void Keep(const Fitted& f, Candidate* c) const { c->fit = f; }
};

// The D = 0 fit's sensitivities for the score test (internal/feedthrough.h), in the units the
// refinement minimized (outputs divided by their noise std): X = [∂ŷ/∂δ | every record's ∂ŷ/∂x0]
// from the refinement's own cost at the optimum, J_D = u on each output.
FeedthroughScore MimoFeedthroughScore(const MimoCandidate& c, const std::vector<MimoLog>& logs,
                                      const IdentifyOptions& o, int order) {
  const MimoStructure s = MakeMimoStructure(logs, o, order);
  const MimoFitted fw = ScaleModelOutputs(c.fit.model, c.fit.w);
  const std::vector<MimoLog> wlogs = ScaleOutputs(logs, c.fit.w);
  const std::vector<MimoExperiment> ex = Experiments(wlogs);
  const std::vector<MimoLinearization> lin = LinearizeMimo(s, fw.A, fw.B, fw.C, fw.D, ex, fw.x0);
  const int T = s.tangent_size(), n = s.n, E = static_cast<int>(logs.size());
  std::vector<FeedthroughRecord> records(E);
  for (int e = 0; e < E; ++e) {
    FeedthroughRecord& rec = records[e];
    rec.residuals = lin[e].residuals;
    rec.fitted = Eigen::MatrixXd::Zero(rec.residuals.size(), T + n * E);
    rec.fitted.leftCols(T) = lin[e].d_delta;
    rec.fitted.middleCols(T + n * e, n) = lin[e].d_x0;
    rec.d_columns = FeedthroughColumns(logs[e].u, s.p);
  }
  return ScoreTestOfFeedthrough(records, s.p, o.correlation_lags);
}

// One order's identification (pipeline.h IdentifyOrderSteps), the feedthrough decided by the
// data as for SISO (DecideFeedthrough).
MimoCandidate IdentifyMimoOrder(const std::vector<MimoLog>& logs, const IdentifyOptions& o,
                                int order, const std::vector<MimoLog>& validation) {
  const auto fit = [&](bool with_d) {
    IdentifyOptions fo = o;
    fo.fit_d = with_d;
    MimoPath path(logs, validation, fo, order);
    return IdentifyOrderSteps(path);
  };
  const auto reason = [](const MimoCandidate& /*c*/) { return std::string(); };
  const auto score = [&](const MimoCandidate& c) {
    return MimoFeedthroughScore(c, logs, o, order);
  };
  return DecideFeedthrough<MimoCandidate>(o, fit, reason, score);
}

}  // namespace

namespace {

// A MIMO log assembled channel by channel: one_pair(input i, output j) is the single-channel
// log of that pair (ingest's preprocessing, checks and messages); i and j run over every channel,
// the shorter list repeating its last entry.
template <typename OnePair>
MimoLog AssembleMimoLog(const std::string& source, size_t m, size_t p, OnePair one_pair) {
  MimoLog r;
  r.source = source;
  const size_t loads = std::max(m, p);
  for (size_t i = 0; i < loads; ++i) {
    const ingest::Log l = one_pair(std::min(i, m - 1), std::min(i, p - 1));
    if (i == 0) {
      r.format = l.format;
      r.sample_time_s = l.sample_time_s;
      r.start_time_s = l.start_time_s;
      r.u.resize(l.num_samples(), static_cast<Eigen::Index>(m));
      r.y.resize(l.num_samples(), static_cast<Eigen::Index>(p));
      r.input_offsets.assign(m, 0.0);
      r.output_offsets.assign(p, 0.0);
      r.detrend = l.detrend;
      r.decimation = l.decimation;
      r.raw_samples = l.raw_samples;
    }
    VSDS_CHECK(l.num_samples() == r.u.rows(), "AssembleMimoLog: channel lengths differ");
    if (i < m) {
      r.u.col(i) = l.u;
      r.input_offsets[i] = l.input_offset;
    }
    if (i < p) {
      r.y.col(i) = l.y;
      r.output_offsets[i] = l.output_offset;
    }
  }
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
  // One ingest pass per (input, output) pair: every channel gets exactly the single-channel
  // preprocessing (detrend, decimation, window) and error messages.
  MimoLog r = AssembleMimoLog(path, inputs.size(), outputs.size(), [&](size_t i, size_t j) {
    ingest::LogSelection sel = selection;
    sel.input = inputs[i];
    sel.output = outputs[j];
    return ingest::LoadLog(path, sel);
  });
  r.input_names = inputs;
  r.output_names = outputs;
  return r;
}

MimoLog MakeMimoLog(const std::string& label, const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                    double sample_time_s, const ingest::LogSelection& selection) {
  if (u.rows() != y.rows() || u.cols() < 1 || y.cols() < 1) {
    throw InputError(label + ": inputs and outputs need the same number of samples (" +
                     std::to_string(u.rows()) + " vs " + std::to_string(y.rows()) + ")");
  }
  MimoLog r = AssembleMimoLog(label, size_t(u.cols()), size_t(y.cols()), [&](size_t i, size_t j) {
    return ingest::MakeLog(label, u.col(Eigen::Index(i)), y.col(Eigen::Index(j)), sample_time_s,
                           selection);
  });
  for (Eigen::Index k = 0; k < u.cols(); ++k) r.input_names.push_back("u" + std::to_string(k + 1));
  for (Eigen::Index j = 0; j < y.cols(); ++j) r.output_names.push_back("y" + std::to_string(j + 1));
  return r;
}

IdentifyResult IdentifyMimo(const std::vector<MimoLog>& logs, const IdentifyOptions& options_in,
                            const std::vector<MimoLog>& validation) {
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
  if (options_in.noise_model != NoiseModel::kOutputError) {
    throw InputError(
        "identify: --noise-model innovations is supported for SISO models only (one --input, "
        "one --output) so far; MIMO fits are output error");
  }
  CheckRecordsAgainstOptions(options_in, logs, validation);
  const Eigen::Index m = logs.front().u.cols(), p = logs.front().y.cols();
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
  return IdentifyRecords<MimoCandidate>(logs, options, validation, [&](int n) {
    return IdentifyMimoOrder(logs, options, n, validation);
  });
}

}  // namespace vsds::identify
