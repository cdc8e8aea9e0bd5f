// The one JSON writer of IdentifySummary (SISO and MIMO): internal/report_json.h.
#include "identify/internal/report_json.h"

#include <cmath>
#include <vector>

namespace vsds::identify {
namespace {

// A finite number, or null (JSON has no NaN/Inf).

// Poles with their standard deviations when the covariance gave them.
Json PolesToJson(const std::vector<PoleEstimate>& poles) {
  Json a = Json::array();
  for (const PoleEstimate& p : poles) {
    Json pj = {{"real", p.real},
               {"imag", p.imag},
               {"natural_frequency_hz", p.natural_frequency_hz},
               {"damping_ratio", p.damping_ratio}};
    if (!std::isnan(p.std_real)) {
      pj["std_real"] = p.std_real;
      pj["std_imag"] = p.std_imag;
      pj["relative_std"] = p.relative_std;
    }
    a.push_back(pj);
  }
  return a;
}

Json CorrelationTestToJson(const CorrelationTest& t) {
  return Json{{"pass", t.pass},
              {"band_99", t.band},
              {"worst", t.worst},
              {"worst_lag", t.worst_lag},
              {"lags_outside", t.lags_outside},
              {"lags_tested", t.lags_tested}};
}

// A validation record's excitation coverage (absent when not checked).
void AddCoverageJson(const ExperimentFit& f, Json* j) {
  if (!f.coverage_checked) return;
  const ExcitationCoverage& c = f.coverage;
  Json cj = {{"uncovered_power_fraction", c.uncovered_fraction},
             {"poor_excitation_relative_power", kPoorExcitationRelativePower},
             {"input", c.input},
             {"segment_samples", c.segment_samples}};
  if (c.uncovered_high_hz > 0) cj["uncovered_band_hz"] = {c.uncovered_low_hz, c.uncovered_high_hz};
  (*j)["input_coverage"] = cj;
}

// The --order auto table.
Json OrderSelectionToJson(const std::vector<OrderCandidate>& candidates) {
  Json t = Json::array();
  for (const OrderCandidate& c : candidates) {
    t.push_back({{"order", c.order},
                 {"estimation_percent", FiniteOrNull(c.estimation_percent)},
                 {"validation_percent", FiniteOrNull(c.validation_percent)},
                 {"aic", FiniteOrNull(c.aic)},
                 {"selected", c.selected}});
  }
  return t;
}

// Per-record fits and residual tests (SISO: one test each; MIMO: one per output / pair).
Json FitsJson(const std::vector<ExperimentFit>& fits, bool mimo) {
  Json a = Json::array();
  for (const auto& f : fits) {
    Json fj = {{"source", f.source}, {"samples", f.samples}};
    if (mimo) {
      Json w = Json::array(), x = Json::array();
      for (const auto& t : f.output_whiteness) w.push_back(CorrelationTestToJson(t));
      for (const auto& t : f.output_cross_correlation) x.push_back(CorrelationTestToJson(t));
      fj["fit_percent"] = f.output_fit_percent;
      fj["residual_whiteness"] = w;
      fj["input_residual_correlation"] = x;
      fj["input_residual_correlation_index"] = "output o, input k at o*inputs + k";
    } else {
      fj["fit_percent"] = f.fit_percent;
      fj["residual_whiteness"] = CorrelationTestToJson(f.whiteness);
      fj["input_residual_correlation"] = CorrelationTestToJson(f.cross_correlation);
    }
    AddCoverageJson(f, &fj);
    a.push_back(fj);
  }
  return a;
}

Json InputDelayJson(const IdentifySummary& s) {
  Json d = {{"seconds", s.input_delay_s},
            {"samples", s.input_delay_samples + s.input_delay_fraction},
            {"estimated", s.input_delay_estimated}};
  if (std::isfinite(s.input_delay_std_s)) d["std_s"] = s.input_delay_std_s;
  if (s.delay_candidates.empty()) return d;
  Json t = Json::array();
  for (const auto& c : s.delay_candidates) {
    Json cj = {{"delay_samples", c.delay_samples},
               {"subspace_percent", FiniteOrNull(c.subspace_percent)},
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
  return d;
}

Json FrequencyJson(const FrequencyComparison& frequency) {
  Json fr = Json::array();
  for (const auto& p : frequency.points) {
    fr.push_back({p.frequency_hz, p.empirical_magnitude, p.empirical_phase_deg, p.coherence,
                  p.model_magnitude, p.model_phase_deg});
  }
  return {{"columns",
           {"frequency_hz", "empirical_magnitude", "empirical_phase_deg", "coherence",
            "model_magnitude", "model_phase_deg"}},
          {"method", "Welch H1, Hann window, 50 % overlap"},
          {"segment_samples", frequency.segment_samples},
          {"segments", frequency.segments},
          {"excited_band_hz", {frequency.excited_low_hz, frequency.excited_high_hz}},
          {"median_relative_error", FiniteOrNull(frequency.median_relative_error)},
          {"points", fr}};
}

Json StartsJson(const std::vector<StartCandidate>& starts) {
  Json st = Json::array();
  for (const auto& s : starts) {
    Json e = {{"label", s.label},
              {"selected", s.selected},
              {"start_cost", FiniteOrNull(s.start_cost)},
              {"refined_cost", FiniteOrNull(s.refined_cost)}};
    if (std::isfinite(s.full_criterion)) e["full_refinement_sum_ln_noise_std"] = s.full_criterion;
    if (!s.failure.empty()) e["failure"] = s.failure;
    st.push_back(e);
  }
  return st;
}

// The robust loss and the outliers found (absent when neither applies, so plain fits of clean
// data write the file they always wrote).
void AddRobustnessJson(const IdentifySummary& s, Json* j) {
  if (s.robust.loss != RobustLoss::kNone) {
    (*j)["robust_loss"] = {{"loss", RobustLossToString(s.robust.loss)},
                           {"scale", s.robust.scale},
                           {"scale_source", s.robust.scale_source},
                           {"noise_sigma_mad", s.robust.noise_sigma},
                           {"rounds", s.robust.loop.rounds},
                           {"stop", s.robust.loop.Why()}};
  }
  const OutlierReport& o = s.outliers;
  if (!o.checked || o.count == 0) return;
  Json list = Json::array();
  for (const auto& x : o.samples) {
    list.push_back({{"source", x.source},
                    {"sample", x.index},
                    {"time_s", x.time_s},
                    {"residual", x.residual},
                    {"robust_sigmas", x.robust_sigmas}});
  }
  (*j)["outliers"] = {{"count", o.count},
                      {"threshold_robust_sigmas", o.threshold_sigmas},
                      {"noise_sigma_mad", o.noise_sigma},
                      {"method", "|residual - median| > threshold * 1.4826 * MAD of the residuals"},
                      {"heavy_tailed", o.samples.empty()},
                      {"listed", list}};
}

// The refinement block's keys both paths share.
Json RefinementJson(const RefineResult& r) {
  return {{"initial_cost", r.initial_cost},
          {"final_cost", r.final_cost},
          {"converged", r.converged},
          {"termination", r.termination},
          {"covariance", r.covariance_message}};
}

Json FeedthroughJson(const FeedthroughDecision& f) {
  Json j = {{"mode", f.mode}, {"fitted", f.fitted}, {"tested", f.tested}};
  if (f.tested) {
    j["criterion"] = "score (Lagrange-multiplier) test of D = 0 at the D = 0 optimum, chi2(" +
                     std::to_string(f.degrees_of_freedom) + ")";
    j["score_statistic"] = FiniteOrNull(f.score_statistic);
    j["degrees_of_freedom"] = f.degrees_of_freedom;
    j["threshold"] = f.threshold;
    if (f.fitted) j["estimation_percent_without_d"] = f.estimation_percent_without_d;
    if (!f.kept_zero_note.empty()) j["kept_zero"] = f.kept_zero_note;
  } else if (!f.not_tested_reason.empty()) {
    j["not_tested"] = f.not_tested_reason;
  }
  return j;
}

Json SisoMethodJson(const IdentifySummary& s) {
  Json j = Json::object();
  j["feedthrough"] = FeedthroughJson(s.feedthrough);
  j["method"] = "PO-MOESP subspace initialization + Ceres output-error refinement";
  if (s.prediction.run) {
    const auto& pe = s.prediction;
    const PredictionErrorResult& f = pe.fit;
    j["method"] =
        "PO-MOESP subspace initialization + Ceres output-error refinement + prediction-error "
        "refinement of the innovations form";
    Json val = Json::array();
    for (double v : pe.validation_one_step_percents) val.push_back(FiniteOrNull(v));
    Json ratios = Json::array(), costs = Json::array();
    for (size_t i = 0; i < f.start_noise_ratios.size(); ++i) {
      ratios.push_back(f.start_noise_ratios[i]);
      costs.push_back(FiniteOrNull(f.start_costs[i]));
    }
    j["noise_model"] = {
        {"model", "innovations"},
        {"form", "x[k+1] = Ad x + Bd u + K e, y = C x + D u + e (Ad, Bd: the model at Ts)"},
        {"K", std::vector<double>(f.K.data(), f.K.data() + f.K.size())},
        {"predictor_radius", f.predictor_radius},
        {"initial_cost", f.initial_cost},
        {"final_cost", f.final_cost},
        {"iterations", f.iterations},
        {"converged", f.converged},
        {"termination", f.termination},
        {"riccati_start",
         {{"noise_ratios", ratios},
          {"costs", costs},
          {"selected_noise_ratio", f.start_noise_ratio}}},
        {"one_step_estimation_percent", FiniteOrNull(pe.estimation_one_step_percent)},
        {"one_step_validation_percent", val},
        {"output_error_estimation_percent", FiniteOrNull(pe.output_error_estimation_percent)},
        {"innovation_std", FiniteOrNull(pe.innovation_std)},
        {"innovation_whiteness",
         {{"pass", pe.whiteness.pass},
          {"lags_outside", pe.whiteness.lags_outside},
          {"lags_tested", pe.whiteness.lags_tested}}}};
  }
  j["parameterization"] =
      s.time_domain == TimeDomain::kContinuous
          ? "Schwarz form, b_k = exp(theta_k) (stable by construction), exact ZOH"
          : "companion form from reflection coefficients tanh(theta_k) (stable by construction)";
  j["subspace"] = {{"block_rows", s.subspace_block_rows},
                   {"decimation", s.subspace_decimation},
                   {"estimation_percent", s.subspace_estimation_percent},
                   {"singular_values", VectorToJson(s.subspace_singular_values)},
                   {"stabilized", s.initial_model_stabilized}};
  const RefineResult& r = s.refinement;
  j["refinement"] = RefinementJson(r);
  j["refinement"]["shooting"] = r.used_multiple_shooting ? "multiple + single polish" : "single";
  j["refinement"]["segments"] = r.segments;
  j["refinement"]["multiple_shooting_iterations"] = r.multiple_shooting_iterations;
  j["refinement"]["single_shooting_iterations"] = r.single_shooting_iterations;
  j["poles"] = PolesToJson(s.poles);
  if (s.input_delay_estimated || s.input_delay_s != 0.0) j["input_delay"] = InputDelayJson(s);
  if (std::isfinite(s.dc_gain)) j["dc_gain"] = s.dc_gain;
  if (std::isfinite(s.dc_gain_std)) j["dc_gain_std"] = s.dc_gain_std;
  j["frequency_response"] = FrequencyJson(s.frequency);
  j["seconds"] = {{"subspace", s.subspace_seconds},
                  {"refinement", s.refinement_seconds},
                  {"refinement_multiple_shooting", s.refinement.multiple_shooting_seconds},
                  {"refinement_single_shooting", s.refinement.single_shooting_seconds},
                  {"refinement_covariance", s.refinement.covariance_seconds},
                  {"validation", s.validation_seconds},
                  {"total", s.total_seconds}};
  return j;
}

Json MimoMethodJson(const IdentifySummary& s) {
  Json j = Json::object();
  j["method"] =
      "multi-start PO-MOESP subspace initialization + Ceres output-error refinement (MIMO)";
  std::string parameterization =
      "full discrete (A, B, C, D) with data-driven local coordinates "
      "(updates orthogonal to the similarity orbit); stability by step rejection";
  if (s.time_domain == TimeDomain::kContinuous) {
    parameterization += "; continuous model by the inverse ZOH of the discrete fit";
  }
  j["parameterization"] = parameterization;
  j["channels"] = {{"inputs", s.num_inputs}, {"outputs", s.num_outputs}};
  j["subspace"] = {{"block_rows", s.subspace_block_rows},
                   {"decimation", s.subspace_decimation},
                   {"estimation_percent", s.subspace_estimation_percent},
                   {"singular_values", VectorToJson(s.subspace_singular_values)}};
  j["starts"] = StartsJson(s.starts);
  j["winning_start"] = s.winning_start;
  j["refinement"] = RefinementJson(s.refinement);
  j["refinement"]["shooting"] = "single";
  j["refinement"]["iterations"] = s.refinement.single_shooting_iterations;
  j["feedthrough"] = FeedthroughJson(s.feedthrough);
  j["output_weighting"] = {{"method", s.output_weighting},    {"weights", s.output_weights},
                           {"noise_std", s.output_noise_std}, {"output_std", s.output_std},
                           {"rounds", s.weighting.rounds},    {"stop", s.weighting.Why()}};
  j["poles"] = PolesToJson(s.poles);
  if (s.dc_gain_matrix.size() > 0) j["dc_gain"] = MatrixToJson(s.dc_gain_matrix);
  if (s.dc_gain_matrix_std.size() > 0) j["dc_gain_std"] = MatrixToJson(s.dc_gain_matrix_std);
  j["seconds"] = {{"subspace", s.subspace_seconds},
                  {"refinement", s.refinement_seconds},
                  {"validation", s.validation_seconds},
                  {"total", s.total_seconds}};
  return j;
}

Json DataJson(const IdentifySummary& s) {
  Json data = Json::object();
  for (const RecordInfo& l : s.estimation_data) {
    Json e = {{"source", l.source},
              {"format", l.format},
              {"samples", l.samples},
              {"raw_samples", l.raw_samples},
              {"sample_time_s", l.sample_time_s},
              {"detrend", ingest::DetrendName(l.detrend)},
              {"decimation", l.decimation}};
    if (s.mimo()) {
      e["inputs"] = l.inputs;
      e["outputs"] = l.outputs;
      e["input_offsets"] = l.input_offsets;
      e["output_offsets"] = l.output_offsets;
    } else {
      e["worst_sampling_deviation_samples"] = l.worst_sampling_deviation_samples;
      e["input_offset"] = l.input_offsets.at(0);
      e["output_offset"] = l.output_offsets.at(0);
    }
    data["estimation"].push_back(e);
  }
  for (const RecordInfo& l : s.validation_data) {
    data["validation"].push_back(
        {{"source", l.source}, {"samples", l.samples}, {"sample_time_s", l.sample_time_s}});
  }
  return data;
}

Json OptionsJson(const IdentifySummary& s) {
  const IdentifyOptions& o = s.options;
  Json j = {{"order", o.auto_order ? Json("auto") : Json(o.order)},
            {"time_domain", TimeDomainName(o.time_domain)},
            {"fit_d", o.fit_d},
            {"test_feedthrough", o.test_feedthrough},
            {"refine", o.refine}};
  // Written only when not the default, so output-error model files stay as they were.
  if (o.noise_model != NoiseModel::kOutputError)
    j["noise_model"] = NoiseModelToString(o.noise_model);
  if (s.mimo()) {
    j["shooting"] = "single";
    j["multi_start"] = o.multi_start;
  } else {
    j["shooting"] = ShootingToString(o.refinement.shooting);
    j["segment_samples"] = o.refinement.segment_samples;
    if (o.estimate_input_delay) {
      j["input_delay"] = "auto";
      j["max_input_delay_s"] = o.max_input_delay_s;
    } else if (o.input_delay_s != 0.0) {
      j["input_delay_s"] = o.input_delay_s;
    }
  }
  if (o.refinement.robust_loss != RobustLoss::kNone) {
    j["robust_loss"] = RobustLossToString(o.refinement.robust_loss);
  }
  return j;
}

}  // namespace

Json FitJson(const IdentifySummary& s) {
  Json j = Json::object();
  if (!s.run) return j;
  const bool mimo = s.mimo();
  if (mimo) {
    j["estimation_percent"] = s.estimation_output_percent;
  } else {
    j["estimation_percent"] = s.estimation_percent;
  }
  if (!s.validation.empty()) {
    j["validation_percent"] = mimo ? Json(s.validation_output_percent) : Json(s.validation_percent);
    Json per = Json::array();
    for (const auto& v : s.validation) {
      per.push_back({{"source", v.source},
                     {"percent", mimo ? Json(v.output_fit_percent) : Json(v.fit_percent)}});
    }
    j["validation"] = per;
  }
  j["definition"] =
      mimo ? "per output channel: 100*(1 - ||y_i - yhat_i|| / ||y_i - mean(y_i)||), yhat "
             "simulated from an initial state estimated by least squares on each record"
           : "100*(1 - ||y - yhat|| / ||y - mean(y)||), yhat simulated from an initial "
             "state estimated by least squares on each record";
  return j;
}

Json IdentificationJson(const IdentifySummary& s) {
  if (!s.run) return Json{{"status", "not run"}};
  Json j = s.mimo() ? MimoMethodJson(s) : SisoMethodJson(s);
  j["estimation"] = FitsJson(s.estimation, s.mimo());
  j["validation"] = FitsJson(s.validation, s.mimo());
  if (!s.order_candidates.empty()) j["order_selection"] = OrderSelectionToJson(s.order_candidates);
  AddRobustnessJson(s, &j);
  j["warnings"] = s.warnings;
  j["data"] = DataJson(s);
  j["options"] = OptionsJson(s);
  return j;
}

void AttachReport(const IdentifySummary& summary, StateSpaceModel* model) {
  SetModelNotes(model, FitJson(summary), IdentificationJson(summary));
}

}  // namespace vsds::identify
