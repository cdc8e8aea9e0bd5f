#include "campaign/fidelity.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <unsupported/Eigen/FFT>

#include "bundle/run.h"
#include "common/concepts_json.h"
#include "common/error.h"
#include "common/text.h"
#include "config/controller_config.h"
#include "ingest/log.h"
#include "runtime/metrics.h"
#include "sim/scenario.h"

namespace vsds::campaign {

bool FidelityOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (log_path.empty()) return fail("a run log is required");
  if (!(differentiator_half_window_s > 0) || differentiator_half_window_s > 1)
    return fail("--differentiator-half-window must be in (0, 1] s");
  if (!(f_min_hz > 0) || !(f_max_hz > f_min_hz))
    return fail("phase band must have 0 < f_min < f_max");
  if (!(max_phase_window_s > 0)) return fail("phase window must be > 0 s");
  if (!(min_term_share >= 0) || min_term_share > 1) return fail("term share must be in [0, 1]");
  if (!(tracking_band_hz > 0)) return fail("tracking band must be > 0 Hz");
  return true;
}

namespace {

constexpr const char* kDofs[2] = {"plunge", "pitch"};

const std::vector<std::string> kTruthColumns = {"true_h_m",       "true_alpha_rad",
                                                "true_h_dot_m_s", "true_alpha_dot_rad_s",
                                                "true_force_n",   "true_torque_nm"};

// The columns the fidelity needs, in one pass over a text log (ingest's reader and checks). The
// truth columns are read with the rest unless the encoder state is asked for; a MAT log reads
// them only when the rig knows them (its variables must be finite).
ingest::LogTable LoadColumns(const std::string& path, StateSource state) {
  std::vector<std::string> names = {"t",         "law_scale",    "restrain_scale", "force_n",
                                    "torque_nm", "ref_plunge_n", "ref_pitch_nm",   "h_m",
                                    "alpha_rad"};
  const bool mat = path.size() > 4 && path.substr(path.size() - 4) == ".mat";
  if (state == StateSource::kTrue || (state == StateSource::kAuto && !mat)) {
    names.insert(names.end(), kTruthColumns.begin(), kTruthColumns.end());
  }
  ingest::LogTable t = ingest::LoadLogColumns(path, names);
  const auto rig = t.metadata.find("rig");
  const bool knows_truth =
      rig != t.metadata.end() && (rig->second == "sim" || rig->second == "ideal");
  if (state == StateSource::kAuto && mat && knows_truth) {
    ingest::LogTable truth = ingest::LoadLogColumns(path, kTruthColumns);
    for (auto& [name, v] : truth.columns) t.columns[name] = std::move(v);
  }
  return t;
}

}  // namespace

std::vector<double> SmoothDerivative(const std::vector<double>& x, int m, double ts) {
  const int n = static_cast<int>(x.size());
  std::vector<double> d(x.size(), 0.0);
  if (n < 2 * m + 1) return d;
  const double norm = ts * m * (m + 1.0) * (2.0 * m + 1.0) / 3.0;
  for (int k = m; k < n - m; ++k) {
    double s = 0;
    for (int j = 1; j <= m; ++j) s += j * (x[k + j] - x[k - j]);
    d[k] = s / norm;
  }
  for (int k = 0; k < m; ++k) d[k] = d[m];
  for (int k = n - m; k < n; ++k) d[k] = d[n - m - 1];
  return d;
}

namespace {

// Into (-180, 180]; a closed form, so a huge or non-finite phase cannot loop.
double WrapDeg(double deg) {
  const double w = std::remainder(deg, 360.0);
  return w == -180.0 ? 180.0 : w;
}

std::string Pct(double v) { return FormatNumber("%+.3f", v) + " %"; }

// A "# key: value" line of the log's metadata, "" when absent.
std::string Meta(const ingest::LogTable& log, const char* key) {
  const auto it = log.metadata.find(key);
  return it == log.metadata.end() ? std::string() : it->second;
}

// The commanded law per DOF: the config's when it carries one, else the scenario's
// (bundle::LawFor); `*source` names where it came from.
void CommandedLaws(const FidelityOptions& o, const ingest::LogTable& log, VirtualLaw laws[2],
                   std::string* source) {
  const std::string config_path = o.config_path.empty() ? Meta(log, "config") : o.config_path;
  const std::string scenario_path =
      o.scenario_path.empty() ? Meta(log, "scenario_file") : o.scenario_path;
  if (config_path.empty()) {
    throw InputError(o.log_path + ": metadata 'config': missing (give --config)");
  }
  const config::ControllerConfig cfg = config::LoadControllerConfig(config_path);
  std::optional<sim::Scenario> scenario;
  std::string sources[2];
  for (int i = 0; i < 2; ++i) {
    const auto it = cfg.dofs.find(kDofs[i]);
    if (it == cfg.dofs.end())
      throw InputError(config_path + ": key 'dofs." + kDofs[i] + "': missing");
    if (it->second.law) {
      laws[i] = *it->second.law;
      sources[i] = config_path;
      continue;
    }
    if (scenario_path.empty()) {
      throw InputError(o.log_path +
                       ": metadata 'scenario_file': missing and the config carries no law (give "
                       "--scenario)");
    }
    if (!scenario) scenario = sim::LoadScenario(scenario_path);
    laws[i] = bundle::LawFor(it->second, i == 0 ? scenario->plunge : scenario->pitch);
    sources[i] = scenario_path;
  }
  *source =
      sources[0] == sources[1] ? sources[0] : sources[0] + " (plunge), " + sources[1] + " (pitch)";
}

// The airfoil's state the springs are judged against: the truth columns (a simulated rig) or the
// encoders with a smoothing differentiator.
struct MotionState {
  std::vector<double> q[2], qd[2];
  const std::vector<double>* true_force[2] = {nullptr, nullptr};
  std::string source;
};

MotionState StateOf(const FidelityOptions& o, const ingest::LogTable& log) {
  bool use_truth = o.state == StateSource::kTrue;
  if (o.state == StateSource::kAuto) {
    const std::string rig = Meta(log, "rig");
    use_truth = rig == "sim" || rig == "ideal";
  }
  MotionState m;
  if (use_truth) {
    if (log.columns.count("true_h_m") == 0) {
      throw InputError(o.log_path + ": the log's rig ('" + Meta(log, "rig") +
                       "') does not know the true state (use --state encoder)");
    }
    m.true_force[0] = &log.at("true_force_n");
    m.true_force[1] = &log.at("true_torque_nm");
    m.q[0] = log.at("true_h_m");
    m.q[1] = log.at("true_alpha_rad");
    m.qd[0] = log.at("true_h_dot_m_s");
    m.qd[1] = log.at("true_alpha_dot_rad_s");
    m.source = "true state (true_h_m, true_alpha_rad and their rates)";
  } else {
    const double ts = log.sample_time_s;
    const int half =
        std::max(1, static_cast<int>(std::lround(o.differentiator_half_window_s / ts)));
    m.q[0] = log.at("h_m");
    m.q[1] = log.at("alpha_rad");
    for (int i = 0; i < 2; ++i) m.qd[i] = SmoothDerivative(m.q[i], half, ts);
    m.source = "encoders (h_m, alpha_rad) and a Savitzky-Golay differentiator over +-" +
               std::to_string(half) + " samples";
  }
  return m;
}

// The samples with the virtual law fully on and the restrain law off, and the phase window: the
// last contiguous stretch of them, at most max_phase_window_s long.
struct LawOnWindow {
  std::vector<size_t> rows;
  size_t phase_begin = 0, phase_end = 0;
};

LawOnWindow LawOnSamples(const FidelityOptions& o, const ingest::LogTable& log) {
  const std::vector<double>&law_scale = log.at("law_scale"),
        &restrain_scale = log.at("restrain_scale");
  auto law_on = [&](size_t k) { return law_scale[k] >= 1.0 - 1e-9 && restrain_scale[k] <= 1e-9; };
  LawOnWindow w;
  for (size_t k = 0; k < law_scale.size(); ++k) {
    if (law_on(k)) w.rows.push_back(k);
  }
  if (w.rows.size() < 100) {
    throw InputError(o.log_path +
                     ": columns 'law_scale', 'restrain_scale': " + std::to_string(w.rows.size()) +
                     " samples with the virtual law fully on (at least 100 needed)");
  }
  w.phase_end = w.rows.back() + 1;
  w.phase_begin = w.rows.back();
  const size_t max_phase = static_cast<size_t>(o.max_phase_window_s / log.sample_time_s);
  while (w.phase_begin > 0 && w.phase_end - w.phase_begin < max_phase && law_on(w.phase_begin - 1))
    --w.phase_begin;
  return w;
}

// The springs realized on one DOF: force = Σ k_t q^(t+1) + c q̇ + bias by least squares over the
// law-on rows, terms too small on this motion held at their commanded value.
void FitSprings(const FidelityOptions& o, const std::vector<double>& time,
                const std::vector<size_t>& rows, const std::vector<double>& q,
                const std::vector<double>& qd, const std::vector<double>& F, DofFidelity* d) {
  const VirtualLaw& law = d->commanded;
  double qmax = 0;
  for (size_t k : rows) qmax = std::max(qmax, std::abs(q[k]));
  const double linear_share = std::abs(law.stiffness_poly[0]) * qmax;
  for (int t = 0; t < law.terms; ++t) {
    const double kt = law.stiffness_poly[t];
    if (kt == 0.0) continue;
    if (t > 0 && std::abs(kt) * std::pow(qmax, t + 1) < o.min_term_share * linear_share) {
      d->held_terms.push_back(t);
    } else {
      d->terms.push_back(t);
    }
  }
  const int p = static_cast<int>(d->terms.size()) + 2;  // + damping + bias
  Eigen::MatrixXd X(rows.size(), p);
  Eigen::VectorXd y(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t k = rows[r];
    for (size_t c = 0; c < d->terms.size(); ++c) X(r, c) = std::pow(q[k], d->terms[c] + 1);
    X(r, p - 2) = qd[k];
    X(r, p - 1) = 1.0;
    y[r] = F[k];
    for (int t : d->held_terms) y[r] -= law.stiffness_poly[t] * std::pow(q[k], t + 1);
    if (!std::isfinite(X.row(r).sum()) || !std::isfinite(y[r])) {
      throw InputError(o.log_path + ": row at t = " + std::to_string(time[k]) +
                       ": non-finite state or force (use --state encoder for a log without "
                       "the true state)");
    }
  }
  // Columns scaled to unit norm: q³ is ~1e-6 of q on these motions.
  const Eigen::VectorXd scale = X.colwise().norm().cwiseMax(1e-300).transpose();
  const Eigen::MatrixXd Xs = X * scale.cwiseInverse().asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Xs);
  if (qr.rank() < p) {
    throw ComputationError(o.log_path + ": " + d->dof +
                           ": the regressors are rank deficient (no motion with the law on?)");
  }
  const Eigen::VectorXd theta = qr.solve(y).cwiseQuotient(scale);
  const Eigen::VectorXd res = y - X * theta;
  const double sigma2 = res.squaredNorm() / double(rows.size() - p);
  // Standard errors from σ²(XᵀX)⁻¹ (white residuals assumed: with the loop's colored tracking
  // error they are optimistic, a lower bound).
  const Eigen::MatrixXd cov = sigma2 * (Xs.transpose() * Xs).inverse();
  for (size_t c = 0; c < d->terms.size(); ++c) {
    d->stiffness.push_back(theta[c]);
    d->stiffness_std.push_back(std::sqrt(cov(c, c)) / scale[c]);
    const double k = law.stiffness_poly[d->terms[c]];
    d->stiffness_error_percent.push_back(100.0 * (theta[c] - k) / k);
  }
  d->damping = theta[p - 2];
  d->damping_std = std::sqrt(cov(p - 2, p - 2)) / scale[p - 2];
  d->bias = theta[p - 1];
  d->damping_error_percent =
      law.damping != 0 ? 100.0 * (d->damping - law.damping) / law.damping : 0.0;
  d->residual_rms = std::sqrt(res.squaredNorm() / double(rows.size()));
  const double ymean = y.mean();
  d->fit_percent = 100.0 * (1.0 - res.norm() / (y.array() - ymean).matrix().norm());
}

// The tracking NRMSE against the commanded law's force on the true motion, split into the
// observer's part (reference - target), the loop's (measured - reference) and the transducer's
// (measured - true, when the rig knows it); `target` holds the law's force per row.
TrackingBudget TrackingOf(const std::vector<size_t>& rows, const std::vector<double>& target,
                          const std::vector<double>& F, const std::vector<double>& ref,
                          const std::vector<double>* truth, double rate_hz, double band_hz) {
  double mean_target = 0;
  for (double v : target) mean_target += v;
  mean_target /= double(rows.size());
  double spread = 0, total = 0, observer = 0, loop = 0, sensor = 0;
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t k = rows[r];
    spread += (target[r] - mean_target) * (target[r] - mean_target);
    total += (F[k] - target[r]) * (F[k] - target[r]);
    observer += (ref[k] - target[r]) * (ref[k] - target[r]);
    loop += (F[k] - ref[k]) * (F[k] - ref[k]);
    if (truth) sensor += (F[k] - (*truth)[k]) * (F[k] - (*truth)[k]);
  }
  TrackingBudget b;
  if (spread > 0) {
    auto pct = [&](double se) { return 100.0 * std::sqrt(se / spread); };
    b = {pct(total), pct(observer), pct(loop), truth ? pct(sensor) : NAN};
    std::vector<double> e(rows.size());
    for (size_t r = 0; r < rows.size(); ++r) e[r] = F[rows[r]] - target[r];
    const SpectralSplit split = SplitAtFrequency(e, rate_hz, band_hz);
    b.total_in_band = 100.0 * std::sqrt(split.in_band_mean_square * double(rows.size()) / spread);
    b.band_hz = band_hz;
  }
  return b;
}

// The dominant frequency of the motion in the phase window and the phase from displacement to
// measured force there, beside the commanded law's (its force on the same motion, `law_force`).
void PhaseOf(const FidelityOptions& o, double rate_hz, const LawOnWindow& w,
             const std::vector<double>& q, const std::vector<double>& F,
             const std::vector<double>& law_force, DofFidelity* d) {
  d->dominant_frequency_hz =
      runtime::DominantFrequencyHz(q, w.phase_begin, w.phase_end, rate_hz, o.f_min_hz, o.f_max_hz);
  if (!(d->dominant_frequency_hz > 0)) return;
  const double f = d->dominant_frequency_hz;
  const double pq = runtime::PhaseAtFrequency(q, w.phase_begin, w.phase_end, rate_hz, f);
  const double pf = runtime::PhaseAtFrequency(F, w.phase_begin, w.phase_end, rate_hz, f);
  const double pl = runtime::PhaseAtFrequency(law_force, w.phase_begin, w.phase_end, rate_hz, f);
  d->displacement_to_force_phase_deg = WrapDeg((pf - pq) * 180 / M_PI);
  d->law_phase_deg = WrapDeg((pl - pq) * 180 / M_PI);
}

}  // namespace

SpectralSplit SplitAtFrequency(const std::vector<double>& e, double rate_hz, double band_hz) {
  SpectralSplit s;
  size_t n = 0;  // the largest 2^a 3^b 5^c <= e.size()
  for (size_t p2 = 1; p2 <= e.size(); p2 *= 2)
    for (size_t p3 = p2; p3 <= e.size(); p3 *= 3)
      for (size_t p5 = p3; p5 <= e.size(); p5 *= 5) n = std::max(n, p5);
  s.samples = n;
  if (n == 0) return s;
  std::vector<double> x(e.end() - std::ptrdiff_t(n), e.end());
  std::vector<std::complex<double>> X;
  Eigen::FFT<double> fft;
  fft.fwd(X, x);
  for (size_t k = 0; k < n; ++k) {
    const double f = double(std::min(k, n - k)) * rate_hz / double(n);  // |frequency| of bin k
    const double power = std::norm(X[k]) / (double(n) * double(n));  // Parseval: Σ = mean square
    (f <= band_hz ? s.in_band_mean_square : s.above_mean_square) += power;
  }
  return s;
}

FidelityReport IdentifyRealizedSprings(const FidelityOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("vsds fidelity: " + why);
  FidelityReport rep;
  rep.log_path = o.log_path;
  const ingest::LogTable log = LoadColumns(o.log_path, o.state);
  rep.rate_hz = 1.0 / log.sample_time_s;
  VirtualLaw laws[2];
  CommandedLaws(o, log, laws, &rep.law_source);
  const MotionState m = StateOf(o, log);
  rep.state_source = m.source;
  const LawOnWindow w = LawOnSamples(o, log);
  const std::vector<double>& time = log.at("t");
  rep.samples = w.rows.size();
  rep.window_start_s = time[w.rows.front()];
  rep.window_end_s = time[w.rows.back()];
  const std::vector<double>* force[2] = {&log.at("force_n"), &log.at("torque_nm")};
  const std::vector<double>* reference[2] = {&log.at("ref_plunge_n"), &log.at("ref_pitch_nm")};
  for (int i = 0; i < 2; ++i) {
    DofFidelity& d = rep.dofs[i];
    d.dof = kDofs[i];
    d.commanded = laws[i];
    FitSprings(o, time, w.rows, m.q[i], m.qd[i], *force[i], &d);
    std::vector<double> target(w.rows.size());  // the commanded law's force on the true motion
    for (size_t r = 0; r < w.rows.size(); ++r)
      target[r] = laws[i].Force(m.q[i][w.rows[r]], m.qd[i][w.rows[r]]);
    d.tracking = TrackingOf(w.rows, target, *force[i], *reference[i], m.true_force[i], rep.rate_hz,
                            o.tracking_band_hz);
    std::vector<double> law_force(force[i]->size(), 0.0);
    for (size_t k = w.phase_begin; k < w.phase_end; ++k)
      law_force[k] = laws[i].Force(m.q[i][k], m.qd[i][k]);
    PhaseOf(o, rep.rate_hz, w, m.q[i], *force[i], law_force, &d);
  }
  return rep;
}

std::string FidelityReport::BriefReport() const {
  std::ostringstream s;
  s << "fidelity of " << log_path << ": " << samples << " samples with the law on ("
    << window_start_s << " to " << window_end_s << " s), state from " << state_source
    << ", law from " << law_source;
  for (const DofFidelity& d : dofs) {
    s << "\n  " << d.dof << ":";
    for (size_t c = 0; c < d.terms.size(); ++c) {
      s << " k" << d.terms[c] << " " << d.stiffness[c] << " +- " << d.stiffness_std[c]
        << " (commanded " << d.commanded.stiffness_poly[d.terms[c]] << ", "
        << Pct(d.stiffness_error_percent[c]) << ");";
    }
    for (int t : d.held_terms) {
      s << " k" << t << " held at " << d.commanded.stiffness_poly[t] << " (not identifiable);";
    }
    s << " c " << d.damping << " +- " << d.damping_std << " (commanded " << d.commanded.damping
      << ", " << Pct(d.damping_error_percent) << "); fit " << d.fit_percent << " %"
      << "\n    displacement-to-force phase at " << d.dominant_frequency_hz
      << " Hz: " << d.displacement_to_force_phase_deg << " deg (commanded law " << d.law_phase_deg
      << " deg)"
      << "\n    tracking NRMSE " << d.tracking.total << " %: observer (reference - target) "
      << d.tracking.observer << " %, loop (measured - reference) " << d.tracking.loop << " %";
    if (std::isfinite(d.tracking.sensor)) {
      s << ", transducer (measured - true) " << d.tracking.sensor << " %";
    }
    if (std::isfinite(d.tracking.total_in_band)) {
      s << "; at or below " << d.tracking.band_hz << " Hz " << d.tracking.total_in_band
        << " % (the rest is ripple above the airfoil's band)";
    }
  }
  return s.str();
}

Json FidelityToJson(const FidelityReport& r) {
  Json j = {{"format", "vsds.fidelity/1"},
            {"log", r.log_path},
            {"state_source", r.state_source},
            {"law_source", r.law_source},
            {"samples", r.samples},
            {"rate_hz", r.rate_hz},
            {"window_s", {r.window_start_s, r.window_end_s}}};
  for (const DofFidelity& d : r.dofs) {
    Json terms = Json::array();
    for (size_t c = 0; c < d.terms.size(); ++c) {
      terms.push_back({{"term", d.terms[c]},
                       {"commanded", d.commanded.stiffness_poly[d.terms[c]]},
                       {"identified", d.stiffness[c]},
                       {"std", d.stiffness_std[c]},
                       {"error_percent", d.stiffness_error_percent[c]}});
    }
    j["dofs"][d.dof] = {{"commanded", VirtualLawToJson(d.commanded)},
                        {"stiffness_terms", terms},
                        {"held_terms", d.held_terms},
                        {"damping",
                         {{"commanded", d.commanded.damping},
                          {"identified", d.damping},
                          {"std", d.damping_std},
                          {"error_percent", d.damping_error_percent}}},
                        {"bias", d.bias},
                        {"residual_rms", d.residual_rms},
                        {"fit_percent", d.fit_percent},
                        {"dominant_frequency_hz", d.dominant_frequency_hz},
                        {"displacement_to_force_phase_deg", d.displacement_to_force_phase_deg},
                        {"law_phase_deg", d.law_phase_deg},
                        {"phase_error_deg", d.phase_error_deg()},
                        {"tracking_nrmse_percent",
                         {{"total", d.tracking.total},
                          {"observer", d.tracking.observer},
                          {"loop", d.tracking.loop},
                          {"sensor", FiniteOrNull(d.tracking.sensor)}}}};
    if (std::isfinite(d.tracking.band_hz)) {  // a file read without the band split stays without
      Json& t = j["dofs"][d.dof]["tracking_nrmse_percent"];
      t["total_in_band"] = FiniteOrNull(d.tracking.total_in_band);
      t["band_hz"] = d.tracking.band_hz;
    }
  }
  return j;
}

namespace {

DofFidelity DofFidelityFromJson(const JsonReader& r, const std::string& dof) {
  DofFidelity d;
  d.dof = dof;
  d.commanded = ReadVirtualLaw(r.Child("commanded"));
  for (const JsonReader& t : r.GetObjects("stiffness_terms")) {
    d.terms.push_back(t.GetInt("term"));
    d.stiffness.push_back(t.GetDoubleOrNan("identified"));
    d.stiffness_std.push_back(t.GetDoubleOrNan("std"));
    d.stiffness_error_percent.push_back(t.GetDoubleOrNan("error_percent"));
  }
  const Eigen::VectorXd held = r.GetVector("held_terms");
  for (Eigen::Index i = 0; i < held.size(); ++i) d.held_terms.push_back(int(held(i)));
  const JsonReader damping = r.Child("damping");
  d.damping = damping.GetDoubleOrNan("identified");
  d.damping_std = damping.GetDoubleOrNan("std");
  d.damping_error_percent = damping.GetDoubleOrNan("error_percent");
  d.bias = r.GetDoubleOrNan("bias");
  d.residual_rms = r.GetDoubleOrNan("residual_rms");
  d.fit_percent = r.GetDoubleOrNan("fit_percent");
  d.dominant_frequency_hz = r.GetDoubleOrNan("dominant_frequency_hz");
  d.displacement_to_force_phase_deg = r.GetDoubleOrNan("displacement_to_force_phase_deg");
  d.law_phase_deg = r.GetDoubleOrNan("law_phase_deg");
  const JsonReader nrmse = r.Child("tracking_nrmse_percent");
  d.tracking = {nrmse.GetDoubleOrNan("total"),
                nrmse.GetDoubleOrNan("observer"),
                nrmse.GetDoubleOrNan("loop"),
                nrmse.GetDoubleOrNan("sensor"),
                NAN,
                NAN};
  if (nrmse.Has("total_in_band")) {  // absent in files written before the band split
    d.tracking.total_in_band = nrmse.GetDoubleOrNan("total_in_band");
    d.tracking.band_hz = nrmse.GetDoubleOrNan("band_hz");
  }
  return d;
}

}  // namespace

FidelityReport FidelityFromJson(const JsonReader& r) {
  r.RequireFormat("vsds.fidelity", {1});
  FidelityReport rep;
  rep.log_path = r.GetString("log");
  rep.state_source = r.GetString("state_source");
  rep.law_source = r.GetString("law_source");
  const int samples = r.GetInt("samples");
  if (samples < 0) r.Fail("samples", "expected a count >= 0");
  rep.samples = size_t(samples);
  rep.rate_hz = r.GetDoubleOrNan("rate_hz");
  const Eigen::VectorXd window = r.GetVector("window_s");
  if (window.size() != 2) r.Fail("window_s", "expected [start, end]");
  rep.window_start_s = window(0);
  rep.window_end_s = window(1);
  const JsonReader dofs = r.Child("dofs");
  for (int i = 0; i < 2; ++i) rep.dofs[i] = DofFidelityFromJson(dofs.Child(kDofs[i]), kDofs[i]);
  return rep;
}

}  // namespace vsds::campaign
