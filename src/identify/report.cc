// The text reports of IdentifySummary (SISO and MIMO); the JSON form is report_json.cc.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "identify/identify.h"
#include "identify/internal/pipeline.h"

namespace vsds::identify {

std::string ScaleLoopReport::Why() const {
  if (!estimated) return "the scale was given: one refinement";
  const std::string change = Fmt("%.2g", 100 * last_change) + " %";
  const std::string bound = Fmt("%.0f", 100 * kScaleSettled) + " %";
  const std::string n = std::to_string(rounds) + (rounds == 1 ? " round" : " rounds");
  if (settled) return "settled after " + n + ": the scale last moved by " + change + " <= " + bound;
  return "stopped at the cap of " + n + ": the scale still moved by " + change + " > " + bound;
}

namespace {

std::string PoleText(const PoleEstimate& p) {
  std::string s = Fmt("%.6g", p.real);
  if (p.imag != 0) s += (p.imag > 0 ? " + " : " - ") + Fmt("%.6g", std::abs(p.imag)) + "j";
  if (!std::isnan(p.std_real)) {
    s += "  (std " + Fmt("%.2g", p.std_real);
    if (p.imag != 0) s += ", " + Fmt("%.2g", p.std_imag) + "j";
    s += ")";
  }
  s += "  f_n " + Fmt("%.4g", p.natural_frequency_hz) + " Hz, zeta " + Fmt("%.3g", p.damping_ratio);
  return s;
}

std::string JoinPercent(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? " " : "") + Fmt("%.2f", v[i]);
  return s + "]";
}

// The --order auto table (SISO and MIMO).
void OrderTable(const IdentifySummary& s, const char* criterion, std::ostringstream* os) {
  if (s.order_candidates.empty()) return;
  *os << "  order selection (" << criterion << "):\n";
  *os << "    order  estimation %  validation %         AIC\n";
  for (const auto& c : s.order_candidates) {
    *os << "    " << Fmt("%5.0f", c.order) << "  " << Fmt("%12.2f", c.estimation_percent) << "  "
        << Fmt("%12.2f", c.validation_percent) << "  " << Fmt("%10.1f", c.aic)
        << (c.selected ? "  <- selected" : "") << "\n";
  }
}

// The robust loss line, the warnings and the time line (SISO and MIMO).
void ReportTail(const IdentifySummary& s, std::ostringstream* os) {
  if (s.robust.loss != RobustLoss::kNone) {
    *os << "  robust loss: " << RobustLossToString(s.robust.loss) << ", scale "
        << Fmt("%.4g", s.robust.scale) << " (" << s.robust.scale_source << "; "
        << s.robust.loop.Why() << ")\n";
  }
  for (const auto& w : s.warnings) *os << "  WARNING: " << w << "\n";
  *os << "  time: " << Fmt("%.3f", s.total_seconds) << " s (subspace "
      << Fmt("%.3f", s.subspace_seconds) << ", refinement " << Fmt("%.3f", s.refinement_seconds)
      << ", validation " << Fmt("%.3f", s.validation_seconds) << ")\n";
}

// The feedthrough decision's line (none when it was not run).
void FeedthroughLine(const FeedthroughDecision& f, std::ostream* os) {
  if (f.tested) {
    *os << "  feedthrough: " << (f.fitted ? "D fitted" : "D = 0") << " (score test "
        << Fmt("%.4g", f.score_statistic) << (f.score_statistic > f.threshold ? " > " : " <= ")
        << Fmt("%.5g", f.threshold) << ", the 99.9 % quantile of chi2(" << f.degrees_of_freedom
        << ")";
    if (f.fitted) {
      *os << "; estimation fit without D " << Fmt("%.2f", f.estimation_percent_without_d) << " %";
    }
    if (!f.kept_zero_note.empty()) *os << "; " << f.kept_zero_note;
    *os << ")\n";
  } else if (!f.not_tested_reason.empty()) {
    *os << "  feedthrough: D = 0 (not tested: " << f.not_tested_reason << "; --fit-d fits it)\n";
  }
}

std::string MimoBriefReport(const IdentifySummary& s) {
  std::ostringstream os;
  os << "vsds identify: order " << s.order << ", " << TimeDomainName(s.time_domain) << ", "
     << s.num_inputs << " inputs x " << s.num_outputs << " outputs, Ts "
     << Fmt("%.6g", s.sample_time_s) << " s, " << s.estimation_samples << " samples in "
     << s.estimation.size() << " log" << (s.estimation.size() == 1 ? "" : "s") << "\n";
  os << "  fit per output (simulation, initial state estimated): estimation "
     << JoinPercent(s.estimation_output_percent) << " %";
  for (const auto& v : s.validation)
    os << ", validation " << JoinPercent(v.output_fit_percent) << " % (" << v.source << ")";
  os << "\n";
  os << "  subspace PO-MOESP (s = " << s.subspace_block_rows << ", decimation "
     << s.subspace_decimation << "): " << Fmt("%.2f", s.subspace_estimation_percent)
     << " % (all outputs together)\n";
  if (s.starts.size() > 1) {
    os << "  start: " << s.winning_start << " (best of " << s.starts.size()
       << ": the two of least estimation cost at distinct optima after a short refinement "
          "refined fully, compared by sum ln noise std; --verbose lists them)\n";
  }
  os << "  refinement: single shooting, DDLC, " << s.refinement.single_shooting_iterations
     << " it., cost " << Fmt("%.4g", s.refinement.initial_cost) << " -> "
     << Fmt("%.4g", s.refinement.final_cost) << ", " << s.refinement.termination << "\n";
  FeedthroughLine(s.feedthrough, &os);
  if (!s.output_weights.empty()) {
    os << "  output weights (" << (s.output_noise_std.empty() ? "1/output std" : "1/noise std")
       << "; " << s.weighting.Why() << "):";
    for (size_t j = 0; j < s.output_weights.size(); ++j) {
      os << (j ? "," : "") << " y" << j + 1 << " " << Fmt("%.4g", s.output_weights[j]);
      if (j < s.output_noise_std.size())
        os << " (noise std " << Fmt("%.3g", s.output_noise_std[j]) << ")";
    }
    os << "\n";
  }
  os << "  poles" << (s.time_domain == TimeDomain::kContinuous ? " [rad/s]" : " [z]") << ":\n";
  for (const auto& pl : s.poles) os << "    " << PoleText(pl) << "\n";
  if (s.dc_gain_matrix.size() > 0) {
    os << "  DC gain (outputs x inputs):";
    for (Eigen::Index i = 0; i < s.dc_gain_matrix.rows(); ++i) {
      os << (i ? "; " : " ");
      for (Eigen::Index k = 0; k < s.dc_gain_matrix.cols(); ++k) {
        os << (k ? " " : "") << Fmt("%.6g", s.dc_gain_matrix(i, k));
        if (s.dc_gain_matrix_std.size() > 0)
          os << " (std " << Fmt("%.2g", s.dc_gain_matrix_std(i, k)) << ")";
      }
    }
    os << "\n";
  }
  if (!s.estimation.empty()) {
    const auto& e = s.estimation.front();
    os << "  residual tests (99 %) per output:";
    const int m = s.num_inputs;
    for (size_t o = 0; o < e.output_whiteness.size(); ++o) {
      int xo = 0, xt = 0;
      for (int k = 0; k < m; ++k) {
        xo += e.output_cross_correlation[o * m + k].lags_outside;
        xt += e.output_cross_correlation[o * m + k].lags_tested;
      }
      os << (o ? ";" : "") << " y" << o + 1 << " whiteness "
         << (e.output_whiteness[o].pass ? "pass" : "FAIL") << " ("
         << e.output_whiteness[o].lags_outside << "/" << e.output_whiteness[o].lags_tested
         << "), input-residual " << (xo == 0 ? "pass" : "FAIL") << " (" << xo << "/" << xt << ")";
    }
    os << "\n";
  }
  OrderTable(s, s.validation.empty() ? "AIC" : "validation fit, worst output", &os);
  ReportTail(s, &os);
  return os.str();
}

}  // namespace

std::string IdentifySummary::BriefReport() const {
  if (!run) return "Identification: not run\n";
  if (mimo()) return MimoBriefReport(*this);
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
  FeedthroughLine(feedthrough, &os);
  if (prediction.run) {
    const PredictionErrorResult& f = prediction.fit;
    os << "  prediction error (innovations form, Kalman gain estimated): " << f.iterations
       << " it., cost " << Fmt("%.4g", f.initial_cost) << " -> " << Fmt("%.4g", f.final_cost)
       << " (Riccati start, noise ratio " << Fmt("%.0e", f.start_noise_ratio)
       << "), predictor radius " << Fmt("%.4g", f.predictor_radius) << ", " << f.termination
       << "\n";
    os << "  fit (one-step-ahead prediction): estimation "
       << Fmt("%.2f", prediction.estimation_one_step_percent) << " %";
    for (size_t i = 0; i < prediction.validation_one_step_percents.size() && i < validation.size();
         ++i) {
      os << ", validation " << Fmt("%.2f", prediction.validation_one_step_percents[i]) << " % ("
         << validation[i].source << ")";
    }
    os << "; the output-error fit it started from: estimation "
       << Fmt("%.2f", prediction.output_error_estimation_percent) << " % (simulation)\n";
    os << "  innovations: std " << Fmt("%.4g", prediction.innovation_std) << ", whiteness (99 %) "
       << (prediction.whiteness.pass ? "pass" : "FAIL") << " (" << prediction.whiteness.lags_outside
       << "/" << prediction.whiteness.lags_tested << " lags outside); K [";
    for (Eigen::Index i = 0; i < f.K.size(); ++i) os << (i ? " " : "") << Fmt("%.6g", f.K[i]);
    os << "]\n";
  }
  os << "  poles" << (time_domain == TimeDomain::kContinuous ? " [rad/s]" : " [z]") << ":\n";
  for (const auto& p : poles) os << "    " << PoleText(p) << "\n";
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
  OrderTable(*this, validation.empty() ? "AIC" : "validation fit", &os);
  ReportTail(*this, &os);
  return os.str();
}

std::string IdentifySummary::FullReport() const {
  if (!run) return "Identification: not run\n";
  std::ostringstream os;
  os << BriefReport() << "\n";
  if (!starts.empty()) {
    os << "Initialization starts (short refinement of " << (starts.size() > 1 ? "each" : "one")
       << (mimo() ? ", the two lowest estimation costs at distinct optima refined fully, the least "
                    "sum "
                    "ln noise std selected):\n"
                  : ", the lowest estimation cost is refined fully):\n");
    os << "  start                                   cost at start   after short refinement\n";
    for (const auto& st : starts) {
      char line[256];
      std::snprintf(line, sizeof line, "  %-38s %14.6g %22.6g%s", st.label.c_str(), st.start_cost,
                    st.refined_cost, st.selected ? "  <- refined fully" : "");
      os << line << (st.failure.empty() ? "" : "  (failed: " + st.failure + ")");
      if (std::isfinite(st.full_criterion))
        os << "  (refined fully: sum ln noise std " << Fmt("%.6g", st.full_criterion) << ")";
      os << "\n";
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
    if (mimo()) {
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
