#include "demo/demo.h"

#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "analysis/flutter.h"
#include "bundle/run.h"
#include "campaign/fidelity.h"
#include "campaign/friction.h"
#include "campaign/sweep.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/linear_systems.h"
#include "common/state_space_json.h"
#include "common/text.h"
#include "common/version.h"
#include "config/controller_config.h"
#include "demo/demo_results.h"
#include "identify/identify.h"
#include "identify/subspace.h"
#include "identify/validation.h"
#include "ingest/log.h"
#include "observer/filtered_derivative.h"
#include "observer/meso.h"
#include "observer/meso_file.h"
#include "observer_tuning/encoder.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/motions.h"
#include "observer_tuning/tuner.h"
#include "sim/chirp.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "synthesis/design.h"

extern char** environ;

namespace vsds::demo {

namespace fs = std::filesystem;

bool DemoOptions::IsValid(std::string* error) const {
  if (out_dir.empty()) {
    *error = "demo: --out must name a folder";
    return false;
  }
  if (!(chirp_duration_s >= 2.0)) {
    *error = "demo: chirp duration must be at least 2 s (a 1 Hz sweep start needs cycles)";
    return false;
  }
  if (!(run_duration_s >= 4.0)) {
    *error = "demo: run duration must be at least 4 s (metrics use the last quarter)";
    return false;
  }
  if (!(realtime_run_s == 0.0 || (realtime_run_s >= 1.0 && realtime_run_s <= 600.0))) {
    *error = "demo: the real-time run must be 0 (skipped) or 1-600 s";
    return false;
  }
  if (!(rate_hz >= 1000.0 && rate_hz <= 20000.0)) {
    *error = "demo: rate_hz must be within 1-20 kHz";
    return false;
  }
  if (campaign && (campaign_factors.empty() || !(campaign_run_s >= 4.0) ||
                   !(campaign_bisection_tolerance > 0) || campaign_taps < 1 ||
                   campaign_taps > campaign::kMaxTaps || campaign_onset_seeds < 1 ||
                   campaign_onset_seeds > campaign::kMaxTaps)) {
    *error =
        "demo: the campaign needs factors, runs of at least 4 s, a bisection tolerance and "
        "1 to " +
        std::to_string(campaign::kMaxTaps) + " taps and onset seeds";
    return false;
  }
  if (meso_global_evaluations < 10 || meso_local_evaluations < 0) {
    *error = "demo: MESO tuning needs at least 10 global evaluations";
    return false;
  }
  return true;
}

std::string DemoSummary::BriefReport() const {
  std::ostringstream s;
  if (!run) return "demo: not run";
  s << "demo finished in " << std::round(total_seconds * 10) / 10 << " s: " << report_path;
  for (const std::string& w : warnings) s << "\n  warning: " << w;
  return s.str();
}

namespace {

const char* const kDofs[2] = {"plunge", "pitch"};
const char* const kControllers[2] = {"uie-lqg", "lqg"};

std::string SourceDir(const DemoOptions& o) {
  return o.source_dir.empty() ? std::string(VSDS_SOURCE_DIR) : o.source_dir;
}

// Writes named columns as CSV, every `stride`-th row, atomically.
void WriteColumns(const std::string& path, const std::vector<std::string>& names,
                  const std::vector<const std::vector<double>*>& columns, size_t stride = 1) {
  VSDS_CHECK(names.size() == columns.size() && !columns.empty(), "WriteColumns: shape");
  WriteFileAtomically(path, [&](std::ostream& os) {
    for (size_t i = 0; i < names.size(); ++i) os << (i ? "," : "") << names[i];
    os << "\n";
    char buf[32];
    const size_t n = columns[0]->size();
    for (size_t k = 0; k < n; k += stride) {
      for (size_t i = 0; i < columns.size(); ++i) {
        std::snprintf(buf, sizeof buf, "%.9g", (*columns[i])[k]);
        os << (i ? "," : "") << buf;
      }
      os << "\n";
    }
  });
}

std::vector<double> ToStd(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

std::vector<PoleFigures> PoleList(const StateSpaceModel& m) {
  std::vector<PoleFigures> poles;
  const Eigen::VectorXcd p = Poles(m);
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double wn = std::abs(p(i));
    poles.push_back({p(i).real(), p(i).imag(), wn / (2 * M_PI), wn > 0 ? -p(i).real() / wn : 0.0});
  }
  return poles;
}

// Largest relative distance from each pole of `a` to the nearest pole of `b`.
double PoleError(const StateSpaceModel& a, const StateSpaceModel& b) {
  const Eigen::VectorXcd pa = Poles(a), pb = Poles(b);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < pa.size(); ++i) {
    double best = INFINITY;
    for (Eigen::Index k = 0; k < pb.size(); ++k) best = std::min(best, std::abs(pa(i) - pb(k)));
    worst = std::max(worst, best / std::abs(pb(0)));
  }
  return worst;
}

// The demo's steps, in order: Progress counts them from here.
const char* const kDemoSteps[] = {"chirp", "identify", "meso",     "synthesize", "friction",
                                  "run",   "flutter",  "campaign", "report"};
constexpr int kDemoStepCount = static_cast<int>(sizeof kDemoSteps / sizeof kDemoSteps[0]);

class Progress {
 public:
  Progress(const std::function<void(const std::string&)>& sink, DemoSummary* summary)
      : sink_(sink), summary_(summary), start_(Clock::now()), step_start_(start_) {}
  // The next step of kDemoSteps begins (its name, checked: the list and the calls agree).
  void Begin(const std::string& name) {
    VSDS_CHECK(index_ < kDemoStepCount && name == kDemoSteps[index_], "demo step " + name);
    name_ = name;
    step_start_ = Clock::now();
    ++index_;
    if (sink_) sink_(Counter() + name + " ...");
  }
  void End(const std::string& brief) {
    const double s = Seconds(step_start_);
    summary_->steps.push_back({name_, s, brief});
    if (sink_) {
      sink_(Counter() + name_ + " done in " + FormatSignificant(s, 3) + " s (total " +
            FormatSignificant(Seconds(start_), 3) + " s): " + brief);
    }
  }
  double Total() const { return Seconds(start_); }

 private:
  using Clock = std::chrono::steady_clock;
  std::string Counter() const {
    return "[" + std::to_string(index_) + "/" + std::to_string(kDemoStepCount) + "] ";
  }
  static double Seconds(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  }
  std::function<void(const std::string&)> sink_;
  DemoSummary* summary_;
  Clock::time_point start_, step_start_;
  std::string name_;
  int index_ = 0;
};

// ---- step 2 helpers: what the identification figures show ----
void WriteIdentificationPlots(const std::string& out, const std::string& dof,
                              const ingest::Log& val, const StateSpaceModel& model,
                              const StateSpaceModel& true_drive, DriveIdentification* result) {
  const double ts = val.sample_time_s;
  // The delay-augmented ZOH model (identical to the plain ZOH one without input_delay_s).
  const StateSpaceModel d = DelayAugmentedDiscrete(model, ts);
  const Eigen::VectorXd x0 = identify::EstimateInitialState(d.A, d.B, d.C, d.D, val.u, val.y);
  const Eigen::MatrixXd yhat = SimulateDiscrete(d.A, d.B, d.C, d.D, x0, val.u);
  const Eigen::VectorXd e = val.y - yhat.col(0);
  std::vector<double> t(val.u.size());
  for (size_t k = 0; k < t.size(); ++k) t[k] = static_cast<double>(k) * ts;
  const std::vector<double> ym = ToStd(val.y), ys = ToStd(yhat.col(0));
  // 10 kHz → 1 kHz in the figure data: the sweep ends at 100 Hz, 10 points per period remain.
  WriteColumns(out + "/plot_ident_" + dof + "_time.csv", {"t_s", "y_measured", "y_simulated"},
               {&t, &ym, &ys}, 10);

  const identify::FrequencyComparison fm =
      identify::CompareFrequencyResponse(val.u, val.y, ts, model, 80);
  const identify::FrequencyComparison ft =
      identify::CompareFrequencyResponse(val.u, val.y, ts, true_drive, 80);
  std::vector<double> f, emag, eph, mmag, mph, tmag, tph;
  for (size_t i = 0; i < fm.points.size() && i < ft.points.size(); ++i) {
    f.push_back(fm.points[i].frequency_hz);
    emag.push_back(20 * std::log10(fm.points[i].empirical_magnitude));
    eph.push_back(fm.points[i].empirical_phase_deg);
    mmag.push_back(20 * std::log10(fm.points[i].model_magnitude));
    mph.push_back(fm.points[i].model_phase_deg);
    tmag.push_back(20 * std::log10(ft.points[i].model_magnitude));
    tph.push_back(ft.points[i].model_phase_deg);
  }
  WriteColumns(out + "/plot_ident_" + dof + "_bode.csv",
               {"f_hz", "empirical_mag_db", "empirical_phase_deg", "model_mag_db",
                "model_phase_deg", "true_mag_db", "true_phase_deg"},
               {&f, &emag, &eph, &mmag, &mph, &tmag, &tph});

  constexpr int kMaxLag = 50;  // 5 ms at 10 kHz: beyond the drive's slowest time constant
  const identify::CorrelationTest w = identify::ResidualWhitenessTest(e, kMaxLag);
  const identify::CorrelationTest x = identify::InputResidualTest(val.u, e, kMaxLag);
  std::vector<double> lag, ac, cc, band;
  for (size_t i = 0; i < w.lags.size(); ++i) {
    lag.push_back(w.lags[i]);
    ac.push_back(w.values[i]);
    // Cross-correlation at the same positive lag (u leads e), the causal direction.
    double v = 0.0;
    for (size_t k = 0; k < x.lags.size(); ++k) {
      if (x.lags[k] == w.lags[i]) v = x.values[k];
    }
    cc.push_back(v);
    band.push_back(w.band);
  }
  WriteColumns(out + "/plot_ident_" + dof + "_residuals.csv",
               {"lag", "autocorrelation", "cross_correlation", "band"}, {&lag, &ac, &cc, &band});
  result->validation_fit_recomputed_percent = identify::FitPercent(val.y, yhat.col(0));
  result->residual_whiteness = {w.pass, w.worst, w.band, w.lags_outside, w.lags_tested};
  result->input_residual = {x.pass, x.worst, x.band, x.lags_outside, x.lags_tested};
  result->frequency_median_relative_error = fm.median_relative_error;
}

// ---- step 3 helper: the close-up of the MESO against the filtered derivative ----
void WriteMesoCloseup(const std::string& out, const observer::MesoParams& p, double tau_s,
                      const observer_tuning::EvaluationOptions& eo) {
  std::vector<observer_tuning::TestMotion> motions = observer_tuning::BuiltinMotions(eo.rate_hz);
  const observer_tuning::TestMotion* m = nullptr;
  for (const auto& c : motions) {
    if (c.name == "lco-b") m = &c;
  }
  VSDS_CHECK(m != nullptr, "built-in motion lco-b missing");
  observer_tuning::EncoderModel enc(eo.encoder, eo.seed);
  observer::DiscreteMeso meso(p, eo.rate_hz);
  observer::FilteredDerivative fd(tau_s, eo.rate_hz);
  // A 0.4 s window after the observers settled, where the limit cycle passes through zero speed.
  const int start = static_cast<int>(std::lround((m->warmup_s + 1.0) * eo.rate_hz));
  const int end = std::min(m->samples(), start + static_cast<int>(0.4 * eo.rate_hz));
  std::vector<double> t, h, he, hm, v, vd, vf, vm;
  Eigen::Vector2d prev = Eigen::Vector2d::Zero();
  for (int k = 0; k < end; ++k) {
    const Eigen::Vector2d q = enc.Measure(m->q.col(k));
    if (k == 0) {
      meso.Reset(q);
      fd.Reset(q);
      prev = q;
    } else {
      meso.Step(q);
      fd.Step(q);
    }
    if (k >= start) {
      t.push_back(static_cast<double>(k - start) / eo.rate_hz);
      h.push_back(m->q(0, k));
      he.push_back(q(0));
      hm.push_back(meso.position()(0));
      v.push_back(m->v(0, k));
      vd.push_back((q(0) - prev(0)) * eo.rate_hz);
      vf.push_back(fd.velocity()(0));
      vm.push_back(meso.velocity()(0));
    }
    prev = q;
  }
  WriteColumns(out + "/plot_meso_closeup.csv",
               {"t_s", "h_true_m", "h_encoder_m", "h_meso_m", "v_true_m_s", "v_difference_m_s",
                "v_filtered_derivative_m_s", "v_meso_m_s"},
               {&t, &h, &he, &hm, &v, &vd, &vf, &vm});
}

// ---- step 5 helper: figure data from a run log ----
void WriteRunPlot(const std::string& log_path, const std::string& plot_path,
                  const sim::Scenario& s) {
  const ingest::LogTable c = ingest::LoadLogColumns(
      log_path, {"t", "law_scale", "force_n", "torque_nm", "true_h_m", "true_alpha_rad",
                 "true_h_dot_m_s", "true_alpha_dot_rad_s", "h_m", "alpha_rad"});
  const size_t n = c.at("t").size();
  std::vector<double> h(n), a(n), fr(n), tr(n);
  for (size_t k = 0; k < n; ++k) {
    const bool truth = std::isfinite(c.at("true_h_m")[k]);
    h[k] = truth ? c.at("true_h_m")[k] : c.at("h_m")[k];
    a[k] = truth ? c.at("true_alpha_rad")[k] : c.at("alpha_rad")[k];
    const double scale = c.at("law_scale")[k];
    fr[k] = truth ? scale * s.plunge.Force(h[k], c.at("true_h_dot_m_s")[k]) : NAN;
    tr[k] = truth ? scale * s.pitch.Force(a[k], c.at("true_alpha_dot_rad_s")[k]) : NAN;
  }
  // 10 kHz → 500 Hz in the figure data: the LCO is at 2-3 Hz, the force loop's error up to ~100 Hz.
  WriteColumns(plot_path,
               {"t_s", "h_m", "alpha_rad", "force_ref_n", "force_n", "torque_ref_nm", "torque_nm"},
               {&c.at("t"), &h, &a, &fr, &c.at("force_n"), &tr, &c.at("torque_nm")}, 20);
}

bool RunPlotScript(const DemoOptions& o, std::string* why) {
  const std::string script = SourceDir(o) + "/src/report/plot_demo.py";
  std::vector<std::string> args = {o.python, script, o.out_dir};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, o.python.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    *why = "cannot start " + o.python + " (install python3-matplotlib)";
    return false;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *why = script + " failed (is python3-matplotlib installed?)";
    return false;
  }
  return true;
}

// ---- the workflow steps of RunDemo, in order; each fills its part of results.json ----

// The header of results.json: its format, the version that wrote it, and the demo's options.
void StartResults(const DemoOptions& o, Json* R) {
  (*R)["format"] = "vsds.demo-results/1";
  (*R)["vsds_version"] = kVersion;
  (*R)["options"] = RecordedOptionsToJson(o);
}

// Step 1: chirp experiments, airfoil restrained, per DOF an estimation log (seed) and a
// validation log (seed + 1), so identification is validated on noise it has not seen.
std::string RunChirps(const DemoOptions& o, const sim::RigParameters& rig, Json* R) {
  (*R)["rig"] = {{"parameters", rig.source_path}, {"io_delay_samples", rig.io_delay_samples}};
  for (int i = 0; i < 2; ++i) {
    for (int v = 0; v < 2; ++v) {
      sim::ChirpOptions co;
      co.dof = i == 0 ? sim::Dof::kPlunge : sim::Dof::kPitch;
      co.duration_s = o.chirp_duration_s;
      co.rate_hz = o.rate_hz;
      co.seed = o.seed + static_cast<uint64_t>(v);
      sim::ChirpSummary cs;
      const sim::ChirpLog log = sim::RunChirp(rig, co, &cs);
      const std::string name = std::string("chirp_") + kDofs[i] + (v ? "_validation" : "") + ".csv";
      sim::WriteChirpLog(o.out_dir + "/" + name, log);
      (*R)["chirp"][kDofs[i]][v ? "validation" : "estimation"] =
          ChirpRecordToJson({name, cs.samples, cs.u_rms_v, cs.true_model_fit_percent,
                             cs.saturated_fraction, co.f0_hz, co.f1_hz});
    }
  }
  return "4 logs of " + FormatSignificant(o.chirp_duration_s, 3) + " s at " +
         FormatSignificant(o.rate_hz, 5) + " Hz";
}

// Step 2, one DOF (0 plunge, 1 pitch): identify its drive (order 2, continuous) from the
// estimation chirp, validated on the second one; writes the model, its report and figure data, and
// returns its results.json entry with the rig's true drive model alongside for comparison.
DriveIdentification IdentifyDrive(const DemoOptions& o, const sim::RigParameters& rig, int i) {
  const std::string out = o.out_dir;
  const std::string dof = kDofs[i];
  const ingest::Log est = ingest::LoadLog(out + "/chirp_" + dof + ".csv", ingest::LogSelection());
  const ingest::Log val =
      ingest::LoadLog(out + "/chirp_" + dof + "_validation.csv", ingest::LogSelection());
  identify::IdentifyOptions io;
  io.order = 2;
  io.name = dof;
  // The rig's command acts one period after it is logged (its I/O delay): estimated, not
  // absorbed into the poles. Synthesis is told it is the loop's own computation delay.
  io.estimate_input_delay = true;
  identify::IdentifyResult ir = identify::Identify({est}, io, {val});
  ir.model.output = {"y", i == 0 ? "N" : "N*m"};
  SaveModel(out + "/model_" + dof + ".json", ir.model);
  WriteFileAtomically(out + "/identify_" + dof + ".txt", ir.summary.FullReport() + "\n");
  const StateSpaceModel& truth = i == 0 ? rig.plunge.drive : rig.pitch.drive;
  DriveIdentification r;
  r.model = "model_" + dof + ".json";
  r.estimation_percent = ir.summary.estimation_percent;
  r.validation_percent = ir.summary.validation_percent;
  r.poles = PoleList(ir.model);
  r.true_poles = PoleList(truth);
  r.pole_relative_error = PoleError(ir.model, truth);
  r.input_delay_s = ir.summary.input_delay_s;
  r.input_delay_std_s = ir.summary.input_delay_std_s;
  r.true_input_delay_s = (rig.io_delay_samples + truth.input_delay_s * o.rate_hz) / o.rate_hz;
  r.dc_gain = DcGain(ir.model)(0, 0);
  r.true_dc_gain = DcGain(truth)(0, 0);
  r.warnings = ir.summary.warnings;
  r.seconds = ir.summary.total_seconds;
  WriteIdentificationPlots(out, dof, val, ir.model, truth, &r);
  return r;
}

// Step 2: both drives identified; the brief line holds their estimation / validation fits.
std::string IdentifyDrives(const DemoOptions& o, const sim::RigParameters& rig, Json* R) {
  std::string brief;
  for (int i = 0; i < 2; ++i) {
    const DriveIdentification r = IdentifyDrive(o, rig, i);
    brief += std::string(kDofs[i]) + " fit " + FormatSignificant(r.estimation_percent, 4) + " / " +
             FormatSignificant(r.validation_percent, 4) + " % ";
    (*R)["identification"][kDofs[i]] = DriveIdentificationToJson(r);
  }
  return brief + "(estimation / validation)";
}

// Step 3: tune the MESO for the rig's encoders at the loop rate, compare it with the baseline
// observers and write the close-up figure data against the best filtered derivative.
std::string TuneObserver(const DemoOptions& o, const sim::RigParameters& rig, Json* R,
                         std::vector<std::string>* warnings) {
  const std::string out = o.out_dir;
  observer_tuning::MesoTuneOptions mo;
  mo.evaluation.rate_hz = o.rate_hz;
  mo.evaluation.encoder.counts_per_rev = rig.plunge.encoder_counts_per_rev;
  mo.evaluation.encoder.plunge_m_per_motor_rev = rig.plunge.travel_per_motor_rev;
  mo.evaluation.encoder.pitch_rad_per_motor_rev = rig.pitch.travel_per_motor_rev;
  mo.global_evaluations = o.meso_global_evaluations;
  mo.local_evaluations = o.meso_local_evaluations;
  mo.seed = o.seed;
  if (std::abs(rig.plunge.encoder_counts_per_rev - rig.pitch.encoder_counts_per_rev) > 0) {
    warnings->push_back(
        "the MESO evaluation assumes one encoder resolution for both motors; "
        "using the plunge encoder's");
  }
  const observer_tuning::EvaluationSet set(mo.evaluation);
  const observer_tuning::MesoTuneSummary ts = observer_tuning::TuneMeso(mo, set);
  observer::SaveMesoFile(out + "/meso.json", {ts.params, o.rate_hz, ts.MetricsJson(mo)});
  const observer_tuning::Comparison cmp = observer_tuning::CompareWithBaselines(ts.params, set);
  WriteFileAtomically(out + "/meso_comparison.txt", cmp.Table() + "\n");
  const observer_tuning::BestBaseline best_fd = observer_tuning::BestFilteredDerivative(set);
  WriteMesoCloseup(out, ts.params, best_fd.parameter, mo.evaluation);
  (*R)["meso"] =
      MesoResultsToJson({ts.params, "meso.json", ts.MetricsJson(mo), cmp, best_fd.parameter});
  return "p = " + FormatSignificant(ts.params.p1, 4) + " / " + FormatSignificant(ts.params.p2, 4) +
         " / " + FormatSignificant(ts.params.p3, 4);
}

// One DOF's synthesis figures as results.json holds them: margins, the force loop's tracking and
// its disturbance rejection (synthesis/rejection.h), for UIE-LQG and standard LQG.
SynthesisFigures Figures(const synthesis::DofSynthesisSummary& d) {
  const synthesis::LoopReport& l = d.sampled_loop;
  return {d.spectral_radius,
          d.stability_margin,
          l.gain_margin_db,
          l.phase_margin_deg,
          l.bandwidth_hz,
          l.phase_lag_2hz_deg,
          l.phase_lag_3hz_deg,
          l.sensitivity_2hz,
          l.sensitivity_3hz,
          l.sensitivity_peak,
          d.integral_weight_scale,
          d.sampled_lqg_loop.gain_margin_db,
          d.sampled_lqg_loop.phase_margin_deg};
}

// The demo's two designs: data/designs/tuned.json (the source's controller structure: the LQG vs
// UIE-LQG claims) and data/designs/fidelity.json (the same weights plus the flutter-band
// disturbance-rejection requirement: the spring-fidelity design), each written as `<stem>.json`
// and synthesized to `controller<suffix>.json`.
struct DemoDesign {
  const char* source;  // under data/designs/
  const char* stem;    // design file in the output folder
  const char* suffix;  // of controller<suffix>.json and synthesize<suffix>_report.txt
  const char* key;     // results.json key of its synthesis figures
};
// The controller of the demo's fidelity runs and campaign: the fidelity design (with its velocity
// gain correction) and the friction feedforward of the demo's own estimate (EstimateRigFriction).
constexpr const char* kFidelityConfig = "controller_fidelity_friction.json";
constexpr DemoDesign kDesigns[2] = {
    {"tuned.json", "design", "", "synthesis"},
    {"fidelity.json", "design_fidelity", "_fidelity", "synthesis_fidelity"}};

// Step 4, first half: the design's weights on the identified models and the tuned MESO, at the
// demo's loop rate.
void WriteDesign(const DemoOptions& o, const std::string& src, const DemoDesign& dd) {
  const std::string from = src + "/data/designs/" + dd.source;
  Json design = ReadJsonFile(from);
  for (const char* dof : kDofs) {
    if (!design["dofs"].contains(dof)) {
      throw InputError(from + ": key 'dofs." + dof + "': missing");
    }
    design["dofs"][dof]["model"] = std::string("model_") + dof + ".json";
  }
  design["rate_hz"] = o.rate_hz;
  design["meso"] = {{"file", "meso.json"}};
  // The identified delays are the rig's one-period I/O delay: the loop's own computation delay,
  // which the DARE design adds itself.
  design["model_delay_includes_computation_delay"] = true;
  // The restrain law is checked on the source airfoil, named relative to the design's folder.
  design["restrain"]["airfoil"] =
      std::filesystem::proximate(src + "/data/scenarios/case1.json", o.out_dir).string();
  WriteJsonFileAtomically(o.out_dir + "/" + dd.stem + ".json", design);
}

// Step 4, second half: synthesize one design into controller<suffix>.json and record the loop's
// margins; returns the brief.
std::string SynthesizeOne(const DemoOptions& o, const DemoDesign& dd, Json* R) {
  const std::string out = o.out_dir;
  const synthesis::SynthesisResult sr =
      synthesis::Synthesize(synthesis::LoadDesign(out + "/" + dd.stem + ".json"));
  const std::string config = std::string("controller") + dd.suffix + ".json";
  config::SaveControllerConfig(out + "/" + config, sr.config);
  WriteFileAtomically(out + "/synthesize" + dd.suffix + "_report.txt", sr.FullReport() + "\n");
  for (const synthesis::DofSynthesisSummary& d : sr.dofs) {
    (*R)[dd.key][d.name] = SynthesisFiguresToJson(Figures(d));
  }
  // Loading verifies the content hash the runtime will check before arming.
  const std::string hash = config::LoadControllerConfig(out + "/" + config).content_hash;
  (*R)[std::string("controller") + dd.suffix + "_hash"] = hash;
  return config + ", content hash " + hash.substr(0, 16);
}

// Step 4: synthesize controller.json from design.json (and controller_fidelity.json from
// design_fidelity.json) and record the loops' margins.
std::string SynthesizeController(const DemoOptions& o, const std::string& src, Json* R) {
  std::string brief;
  for (const DemoDesign& dd : kDesigns) {
    WriteDesign(o, src, dd);
    brief += (brief.empty() ? "" : "; ") + SynthesizeOne(o, dd, R);
  }
  return brief;
}

// Step 4b (issue 15): the rig's friction as a lab measures it (`vsds friction`): a case-1 run
// of the fidelity controller, its log analysed with the identified drive models (friction.json);
// then the fidelity design with "friction_compensation" naming it (design_fidelity_friction.json)
// synthesized to controller_fidelity_friction.json, the force loop with the friction feedforward.
// The fidelity runs and the campaign use controller_fidelity_friction.json: the velocity gain
// correction (fidelity.json) and the feedforward together hold the LCO and raise the onset, and
// with the sweep's encoder-sized tap they meet the subcritical bands too
// (reports/bench/tap_resolution.md). The log is deleted after the estimate (~90 MB of CSV for
// 20 s).
std::string EstimateRigFriction(const DemoOptions& o, Json* R) {
  const std::string out = o.out_dir;
  bundle::RunOptions ro;
  ro.config_path = out + "/controller_fidelity.json";
  ro.scenario_path = SourceDir(o) + "/data/scenarios/case1.json";
  ro.rig = "sim";
  ro.controller = control::ControllerKind::kUieLqg;
  ro.duration_s = std::min(20.0, o.run_duration_s);
  ro.seed = o.seed;
  ro.log_path = out + "/friction_run_case1.csv";
  bundle::ExecuteRun(ro);
  campaign::FrictionOptions fo;
  fo.log_paths = {ro.log_path};
  fo.plunge_model_path = out + "/model_plunge.json";
  fo.pitch_model_path = out + "/model_pitch.json";
  const synthesis::FrictionEstimate e = campaign::EstimateFriction(fo);
  std::filesystem::remove(ro.log_path);
  synthesis::SaveFrictionEstimate(out + "/friction.json", e);
  (*R)["friction"] = synthesis::FrictionEstimateToJson(e);
  const DemoDesign dd = {"fidelity.json", "design_fidelity_friction", "_fidelity_friction",
                         "synthesis_fidelity_friction"};
  Json design = ReadJsonFile(out + "/" + std::string(kDesigns[1].stem) + ".json");
  design["friction_compensation"] = {{"file", "friction.json"}};
  WriteJsonFileAtomically(out + "/" + dd.stem + ".json", design);
  std::string brief =
      "friction.json from a " + FormatSignificant(ro.duration_s, 3) + " s case-1 log:";
  for (const synthesis::DofFrictionEstimate& d : e.dofs) {
    brief += " " + d.dof + " Coulomb " + FormatSignificant(d.friction.coulomb, 3) + ",";
  }
  return brief + " " + SynthesizeOne(o, dd, R);
}

// Step 5, one run: scenario `case_name` under controller `ctrl` ("ideal": the ideal-spring rig)
// for the run duration; writes log, summary and figure data, collects faults and warnings, and
// returns the run as results.json holds it.
// `run_name` names the files ("uie-lqg-fidelity": UIE-LQG with kFidelityConfig).
DemoRun RunOneController(const DemoOptions& o, const std::string& src, const char* case_name,
                         const sim::Scenario& scenario, const char* ctrl,
                         std::vector<std::string>* warnings, const char* config = "controller.json",
                         const char* run_name = nullptr) {
  const std::string out = o.out_dir;
  bundle::RunOptions ro;
  ro.config_path = out + "/" + config;
  ro.scenario_path = src + "/data/scenarios/" + case_name + ".json";
  ro.rig = std::string(ctrl) == "ideal" ? "ideal" : "sim";
  // The ideal rig ignores commands; its runs name the default controller.
  if (!control::StringToControllerKind(ctrl, &ro.controller)) {
    ro.controller = control::ControllerKind::kUieLqg;
  }
  ro.duration_s = o.run_duration_s;
  ro.seed = o.seed;
  const std::string name = run_name ? run_name : ctrl;
  const std::string stem = std::string("run_") + case_name + "_" + name;
  ro.log_path = out + "/" + stem + ".csv";
  ro.summary_path = out + "/summary_" + case_name + "_" + name + ".json";
  const bundle::RunReport rr = bundle::ExecuteRun(ro);
  if (rr.fault != "none") {
    warnings->push_back(stem + " ended in FAULT: " + rr.fault);
  }
  for (const std::string& w : rr.warnings) warnings->push_back(stem + ": " + w);
  WriteRunPlot(ro.log_path, out + "/plot_" + stem + ".csv", scenario);
  DemoRun run{rr.summary, std::nullopt, "summary_" + std::string(case_name) + "_" + name + ".json"};
  // The springs the VSDS realized (`vsds fidelity` on the run's log), for the UIE-LQG runs: the
  // ideal rig realizes its law exactly, and standard LQG barely moves the airfoil.
  if (ro.rig != "ideal" && ro.controller == control::ControllerKind::kUieLqg) {
    campaign::FidelityOptions fo;
    fo.log_path = ro.log_path;
    run.realized_springs = campaign::IdentifyRealizedSprings(fo);
  }
  return run;
}

// results.json "scenarios", from the typed scenarios.
void StoreScenarios(const std::vector<ScenarioResults>& scenarios, Json* R) {
  (*R)["scenarios"] = Json::array();
  for (const ScenarioResults& s : scenarios) (*R)["scenarios"].push_back(ScenarioResultsToJson(s));
}

// Step 5: both scenarios under the ideal springs, UIE-LQG and standard LQG, and UIE-LQG with the
// fidelity design (kScenarioRuns order).
std::vector<ScenarioResults> RunScenarios(const DemoOptions& o, const std::string& src,
                                          std::vector<std::string>* warnings) {
  std::vector<ScenarioResults> scenarios;
  for (const char* case_name : {"case1", "case2"}) {
    const sim::Scenario scenario =
        sim::LoadScenario(src + "/data/scenarios/" + case_name + ".json");
    ScenarioResults sc;
    sc.name = scenario.name;
    sc.airspeed_mps = scenario.airspeed_mps;
    sc.file = "data/scenarios/" + std::string(case_name) + ".json";
    for (int i = 0; i < 3; ++i) {
      sc.runs[i] = RunOneController(o, src, case_name, scenario, kScenarioRuns[i], warnings);
    }
    sc.runs[3] = RunOneController(o, src, case_name, scenario, kControllers[0], warnings,
                                  kFidelityConfig, kScenarioRuns[3]);
    scenarios.push_back(sc);
  }
  return scenarios;
}

// Step 5, last: the case-1 UIE-LQG run again with the absolute-deadline loop timer, for the
// report's timing figures (what the rig would see); returns its final state.
std::string RunRealtime(const DemoOptions& o, const std::string& src, Json* R,
                        std::vector<std::string>* warnings) {
  bundle::RunOptions ro;
  ro.config_path = o.out_dir + "/controller.json";
  ro.scenario_path = src + "/data/scenarios/case1.json";
  ro.rig = "sim";
  ro.controller = control::ControllerKind::kUieLqg;
  ro.duration_s = o.realtime_run_s;
  ro.seed = o.seed;
  ro.realtime = true;
  ro.summary_path = o.out_dir + "/summary_case1_uie-lqg_realtime.json";
  const bundle::RunReport rr = bundle::ExecuteRun(ro);
  if (rr.fault != "none") {
    warnings->push_back("real-time run: fault " + rr.fault + " (stop path " + rr.summary.stop.path +
                        ", final state " + rr.final_state + ")");
  }
  for (const std::string& w : rr.warnings) warnings->push_back("real-time run: " + w);
  (*R)["realtime_run"] =
      DemoRunToJson({rr.summary, std::nullopt, "summary_case1_uie-lqg_realtime.json"});
  return rr.final_state;
}

// Step 5 as a whole: the lock-step runs, then (unless skipped) the real-time run.
std::string RunClosedLoop(const DemoOptions& o, const std::string& src, Json* R,
                          std::vector<ScenarioResults>* scenarios,
                          std::vector<std::string>* warnings) {
  *scenarios = RunScenarios(o, src, warnings);
  StoreScenarios(*scenarios, R);
  std::string brief = "2 scenarios x (ideal, UIE-LQG, LQG, UIE-LQG fidelity design), " +
                      FormatSignificant(o.run_duration_s, 3) + " s each";
  if (o.realtime_run_s > 0) {
    const std::string final_state = RunRealtime(o, src, R, warnings);
    brief += "; real-time " + FormatSignificant(o.realtime_run_s, 3) + " s, " + final_state;
  }
  return brief;
}

// Step 6: the linear flutter boundary of each scenario (V-g data and the boundary's numbers).
std::string FindFlutterBoundaries(const DemoOptions& o, const std::string& src,
                                  std::vector<ScenarioResults>* scenarios, Json* R) {
  std::string brief;
  for (ScenarioResults& sc : *scenarios) {
    const sim::Scenario scenario = sim::LoadScenario(src + "/" + sc.file);
    sc.flutter = analysis::FindFlutterBoundary(scenario, {});
    analysis::WriteVgCsv(o.out_dir + "/flutter_" + sc.name + "_vg.csv", sc.flutter);
    brief += sc.name + " " + FormatSignificant(sc.flutter.flutter_speed_mps, 4) + " m/s at " +
             FormatSignificant(sc.flutter.flutter_frequency_hz, 4) + " Hz; ";
  }
  StoreScenarios(*scenarios, R);
  return brief;
}

// Step 7 helpers: one sweep point as results.json holds it (null when the sweep has none there).
std::optional<campaign::PointFigures> CampaignPoint(const campaign::SweepResult& r,
                                                    const std::string& rig, double airspeed) {
  for (const campaign::SweepPoint& p : r.points) {
    if (p.rig != rig || p.bisection || std::abs(p.airspeed_mps - airspeed) > 1e-9) continue;
    return p.figures;
  }
  return std::nullopt;
}

std::optional<CampaignOnset> Onset(const campaign::SweepResult& r, const std::string& rig) {
  for (const campaign::RigSweep& s : r.rigs) {
    if (s.rig != rig) continue;
    CampaignOnset o;
    if (s.bisection.found) o.bisection = s.bisection.speed_mps;
    o.bracket_low_mps = s.bisection.bracket_low_mps;
    o.bracket_high_mps = s.bisection.bracket_high_mps;
    o.bisection_note = s.bisection.note;
    if (s.extrapolation.found) o.extrapolation = s.extrapolation.speed_mps;
    o.extrapolation_note = s.extrapolation.note;
    const campaign::OnsetEnsemble& e = s.onset_ensemble;
    o.seeds = static_cast<int>(e.chains.size());
    o.seeds_found = e.found;
    if (e.found > 0) o.seeds_mean_mps = e.mean_mps;
    o.seeds_standard_error_mps = e.standard_error_mps;
    o.seeds_scatter_mps = e.scatter_mps;
    return o;
  }
  return std::nullopt;
}

// "-" or the onset's bisection speed, for the step's brief line.
std::string BisectionBrief(const std::optional<CampaignOnset>& o) {
  return o && o->bisection ? FormatSignificant(*o->bisection, 4) : std::string("-");
}

// Step 7: the campaign (`vsds sweep`) of each scenario around its linear onset: the ideal springs
// and UIE-LQG (the fidelity design) with the onset bisection, then standard LQG (tuned.json's
// structure) on the same airspeeds (grid only: it
// suppresses flutter, there is nothing to bisect).
std::string RunCampaign(const DemoOptions& o, const std::string& src,
                        const std::vector<ScenarioResults>& scenarios, Json* R,
                        std::vector<std::string>* warnings) {
  if (!o.campaign) return "skipped";
  Json cases = Json::array();
  std::string brief;
  for (const ScenarioResults& sc : scenarios) {
    if (!sc.flutter.found) continue;
    const std::string& name = sc.name;
    const double uf = sc.flutter.flutter_speed_mps;
    campaign::SweepOptions so;
    // The campaign measures the product's spring fidelity: UIE-LQG with the fidelity design.
    so.config_path = o.out_dir + "/" + kFidelityConfig;
    so.scenario_path = src + "/" + sc.file;
    for (double f : o.campaign_factors) so.airspeeds.push_back(f * uf);
    so.duration_s = o.campaign_run_s;
    so.seed = o.seed;
    so.bisection_relative_tolerance = o.campaign_bisection_tolerance;
    so.taps = o.campaign_taps;
    so.onset_seeds = o.campaign_onset_seeds;
    so.out_dir = o.out_dir + "/sweep_" + name;
    const campaign::SweepResult vsds_sweep = campaign::RunSweep(so, nullptr);
    campaign::SweepOptions lo = so;
    // Standard LQG is the source's baseline: its structure (controller.json), where it suppresses
    // flutter (with the fidelity design's integral action it does not).
    lo.config_path = o.out_dir + "/controller.json";
    lo.controller = control::ControllerKind::kLqg;
    lo.with_ideal = false;
    lo.bisect = false;
    lo.taps = 1;  // its points are limit cycles (suppressed ones): nothing for the ensemble
    lo.onset_seeds = 1;
    lo.airspeeds.clear();
    for (double f : o.campaign_factors) {
      if (f > 1) lo.airspeeds.push_back(f * uf);
    }
    lo.out_dir = o.out_dir + "/sweep_" + name + "_lqg";
    campaign::SweepResult lqg_sweep;
    if (!lo.airspeeds.empty()) lqg_sweep = campaign::RunSweep(lo, nullptr);
    CampaignCase c;
    c.name = name;
    c.linear_onset_mps = uf;
    c.sweep_file = "sweep_" + name + "/sweep.csv";
    c.lqg_sweep_file = "sweep_" + name + "_lqg/sweep.csv";
    c.run_duration_s = o.campaign_run_s;
    c.bisection_tolerance = o.campaign_bisection_tolerance;
    c.onset_ideal = Onset(vsds_sweep, "ideal");
    c.onset_uie_lqg = Onset(vsds_sweep, "sim");
    for (size_t i = 0; i < so.airspeeds.size(); ++i) {
      const double u = so.airspeeds[i];
      c.points.push_back({o.campaign_factors[i], u, CampaignPoint(vsds_sweep, "ideal", u),
                          CampaignPoint(vsds_sweep, "sim", u), CampaignPoint(lqg_sweep, "sim", u)});
    }
    for (const campaign::SweepPoint& p : vsds_sweep.points) {
      if (p.final_state == "FAULT")
        warnings->push_back("campaign " + name + ": a run ended in FAULT");
    }
    cases.push_back(CampaignCaseToJson(c));
    brief += name + " onset ideal " + BisectionBrief(c.onset_ideal) + " / UIE-LQG " +
             BisectionBrief(c.onset_uie_lqg) + " m/s; ";
  }
  (*R)["campaign"] = cases;
  return brief;
}

// Step 8: results.json (written once before the figures, which the plotting script reads from
// it, and again with the step times and warnings), the figures, then REPORT.md.
void WriteResultsAndReport(const DemoOptions& o, const Progress& progress, DemoSummary* summary) {
  const std::string out = o.out_dir;
  Json& R = summary->results;
  WriteJsonFileAtomically(out + "/results.json", R);
  if (o.make_figures) {
    std::string why;
    if (!RunPlotScript(o, &why)) summary->warnings.push_back("figures not made: " + why);
  }
  summary->total_seconds = progress.Total();
  R["total_seconds"] = summary->total_seconds;
  R["steps"] = StepsToJson(summary->steps);
  R["warnings"] = summary->warnings;
  WriteJsonFileAtomically(out + "/results.json", R);
  WriteReport(out, R);
  summary->report_path = out + "/REPORT.md";
  summary->run = true;
}

}  // namespace

DemoSummary RunDemo(const DemoOptions& o, const std::function<void(const std::string&)>& sink) {
  std::string error;
  if (!o.IsValid(&error)) throw InputError(error);
  fs::create_directories(o.out_dir);
  const std::string src = SourceDir(o);
  DemoSummary summary;
  Progress progress(sink, &summary);
  Json* R = &summary.results;
  StartResults(o, R);

  progress.Begin("chirp");
  const sim::RigParameters rig = sim::DefaultRigParameters();
  progress.End(RunChirps(o, rig, R));

  progress.Begin("identify");
  progress.End(IdentifyDrives(o, rig, R));

  progress.Begin("meso");
  progress.End(TuneObserver(o, rig, R, &summary.warnings));

  progress.Begin("synthesize");
  progress.End(SynthesizeController(o, src, R));

  progress.Begin("friction");
  progress.End(EstimateRigFriction(o, R));

  progress.Begin("run");
  std::vector<ScenarioResults> scenarios;
  progress.End(RunClosedLoop(o, src, R, &scenarios, &summary.warnings));

  progress.Begin("flutter");
  progress.End(FindFlutterBoundaries(o, src, &scenarios, R));

  progress.Begin("campaign");
  progress.End(RunCampaign(o, src, scenarios, R, &summary.warnings));

  progress.Begin("report");
  WriteResultsAndReport(o, progress, &summary);
  progress.End(summary.report_path);
  return summary;
}

}  // namespace vsds::demo
