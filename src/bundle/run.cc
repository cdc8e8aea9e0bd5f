#include "bundle/run.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

#include "bundle/adapters.h"
#include "bundle/backends.h"
#include "common/concepts_json.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/log_metadata.h"
#include "common/text.h"
#include "common/version.h"
#include "runtime/metrics.h"
#include "sim/scenario.h"

namespace vsds::bundle {

using runtime::FaultReason;
using runtime::LoopResult;
using runtime::SafetyState;

bool RunOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (config_path.empty()) return fail("--config is required");
  if (scenario_path.empty()) return fail("--scenario is required");
  const std::string rig_problem = RunBackends().Check(rig);
  if (!rig_problem.empty()) return fail(rig_problem);
  if (!(duration_s > 0) || !std::isfinite(duration_s) || duration_s > 86400)
    return fail("--duration must be in (0, 86400] s");
  if (!(ramp_s >= 0) || ramp_s > 60) return fail("--ramp must be in [0, 60] s");
  if (stale_sensor_periods < 1 || max_sequence_gap < 0 || overrun_consecutive_max < 1 ||
      overrun_total_max < 1)
    return fail("watchdog periods and overrun budgets must be >= 1");
  if (!(udp_read_timeout_s > 0)) return fail("UDP read timeout must be > 0");
  if (!replay_changes_path.empty() && live_changes != nullptr) {
    return fail("--replay-changes and --monitor: a run takes its changes from one of them");
  }
  if (record_tap != nullptr && log_path.empty()) {
    return fail("--monitor needs --log (the monitor reads the log writer's side of the run)");
  }
  return realtime_options.IsValid(error);
}

std::string RunReport::BriefReport() const {
  const RunSummary& s = summary;
  std::ostringstream o;
  o << "run: " << final_state;
  if (fault != "none") o << " (fault " << fault << " at t = " << fault_time_s << " s)";
  o << ", " << s.periods << " periods";
  if (!s.armed) return o.str();
  o << "\n  stop: " << s.stop.path << " (" << s.stop.cause << ")";
  if (s.stop.held_s > 0) o << ", restrained " << s.stop.held_s << " s until wind off";
  o << ", peak |h| " << s.stop.peak_h_m << " m, |alpha| " << s.stop.peak_alpha_rad << " rad";
  if (s.stop.at_rest_after_s) o << ", at rest " << *s.stop.at_rest_after_s << " s after the stop";
  const DurationFigures& st = s.timing.step_time_ns;
  o << ", step p50/p99/max " << st.p50 << "/" << st.p99 << "/" << st.max << " ns"
    << ", deadline misses " << s.timing.deadline_misses;
  o << "\n  flutter: lco " << (s.flutter.lco ? "yes" : "no") << ", h " << s.flutter.h_amplitude_m
    << " m, alpha " << s.flutter.alpha_amplitude_rad << " rad, " << s.flutter.frequency_hz << " Hz";
  o << "\n  tracking NRMSE plunge " << s.dofs[0].tracking_nrmse_percent << " %, pitch "
    << s.dofs[1].tracking_nrmse_percent << " %; phase lag plunge " << s.dofs[0].phase_lag_deg
    << " deg, pitch " << s.dofs[1].phase_lag_deg << " deg";
  if (s.log) {
    o << "\n  log: " << s.log->records_written << " records, " << s.log->records_dropped
      << " dropped";
  }
  return o.str();
}

std::string RunReport::FullReport() const {
  return BriefReport() + "\n" + RunSummaryToJson(summary).dump(2);
}

std::vector<runtime::ScheduledChange> ReadLoggedChanges(const std::string& log_path,
                                                        double rate_hz) {
  std::ifstream in(log_path);
  if (!in) throw InputError(log_path + ": cannot open the run log to replay");
  std::vector<runtime::ScheduledChange> out;
  std::string line, key, value, error;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] != '#' || !ParseMetadataLine(line, &key, &value, &error) ||
        key != "live_change") {
      continue;
    }
    const std::string where = log_path + ":" + std::to_string(n);
    if (!error.empty()) throw InputError(where + ": " + error);
    Json j;
    try {
      j = Json::parse(value);
    } catch (const std::exception& e) {
      throw InputError(where + ": live_change: not JSON (" + e.what() + ")");
    }
    const JsonReader r(j, where, "live_change");
    runtime::ScheduledChange c;
    c.change.id = uint64_t(r.GetInt("id"));
    c.change.ramp_s = r.GetDouble("ramp_s");
    const double t_s = r.GetDouble("t_s");
    if (!(t_s >= 0) || !(c.change.ramp_s >= 0)) r.Fail("t_s", "expected t_s, ramp_s >= 0");
    c.period = uint64_t(std::llround(t_s * rate_hz));
    for (int i = 0; i < 2; ++i) {
      c.change.target[i] = ReadVirtualLaw(r.Child(i == 0 ? "plunge" : "pitch").Child("to"));
    }
    if (!out.empty() && c.period <= out.back().period) {
      r.Fail("t_s", "the changes must be in the order the loop took them, one per period");
    }
    out.push_back(c);
  }
  return out;
}

VirtualLaw LawFor(const config::DofConfig& dof, const VirtualLaw& scenario_law) {
  return dof.law ? *dof.law : scenario_law;
}

runtime::SafetyOptions SafetyOptionsFor(const config::ControllerConfig& cfg) {
  runtime::SafetyOptions so;
  so.rate_hz = cfg.rate_hz;
  so.expected_config_hash = cfg.content_hash;
  so.dof[0] = cfg.dofs.at("plunge").limits;
  so.dof[1] = cfg.dofs.at("pitch").limits;
  so.wind_off_mps = cfg.restrain.wind_off_mps;
  return so;
}

namespace {

constexpr const char* kDofNames[2] = {"plunge", "pitch"};
using LogMetadata = std::vector<std::pair<std::string, std::string>>;

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Step 1: the config's content hash, before anything else touches the rig.
struct HashCheck {
  std::string stored, actual, expected;
  bool ok() const { return stored == actual && actual == expected; }
};

HashCheck CheckConfigHash(const RunOptions& o) {
  const Json raw = ReadJsonFile(o.config_path);
  HashCheck h;
  h.stored = raw.is_object() && raw.contains("content_hash") && raw["content_hash"].is_string()
                 ? raw["content_hash"].get<std::string>()
                 : std::string();
  h.actual = JsonContentHash(raw, "content_hash");
  h.expected = o.expected_config_hash.empty() ? h.stored : o.expected_config_hash;
  return h;
}

LogMetadata RunLogMetadata(const RunOptions& o, const std::string& hash,
                           const std::string& scenario) {
  return {{"format", "vsds.runlog/1"},
          {"vsds_version", kVersion},
          {"config", o.config_path},
          {"config_hash", hash},
          {"scenario", scenario},
          {"scenario_file", o.scenario_path},
          {"rig", o.rig},
          {"controller", control::ToString(o.controller)},
          {"realtime", o.realtime ? "true" : "false"},
          {"duration_s", FormatSignificant(o.duration_s, 10)},
          {"start_time", UtcNow()}};
}

// The supervisor refuses to arm: report bad input. A run that did not start writes no log and no
// summary, so the previous run's outputs at those paths stay as they were (issue 19).
[[noreturn]] void RefuseToArm(const RunOptions& o, const HashCheck& h) {
  throw InputError(
      o.config_path + ": key 'content_hash': " +
      (h.stored != h.actual
           ? "the stored hash " + h.stored + " does not match the content (" + h.actual + ")"
           : "the config's hash " + h.actual + " is not the expected " + h.expected) +
      "; refusing to arm");
}

// The restrain laws were checked for one airfoil up to one airspeed (config::RestrainCheck): a
// scenario beyond either would run with a restrain law nobody checked.
void CheckRestrainCovers(const RunOptions& o, const config::ControllerConfig& cfg,
                         const sim::Scenario& scenario) {
  const config::RestrainCheck& c = cfg.restrain;
  if (scenario.airspeed_mps > c.airspeed_max_mps) {
    throw InputError(o.scenario_path +
                     ": key 'airspeed_mps': " + FormatSignificant(scenario.airspeed_mps, 10) +
                     " m/s is above the " + FormatSignificant(c.airspeed_max_mps, 10) +
                     " m/s the config's restrain law was checked for (" + o.config_path +
                     ", restrain.airspeed_max_mps); raise the design's restrain.airspeed_max_mps "
                     "and re-run vsds synthesize");
  }
  if (scenario.airspeed_mps > 0 && ReadJsonFile(o.scenario_path).at("airfoil") != c.airfoil) {
    throw InputError(o.scenario_path +
                     ": key 'airfoil': differs from the airfoil the config's "
                     "restrain law was checked on (" +
                     c.airfoil_source +
                     "); name this scenario in the design's restrain.airfoil and re-run vsds "
                     "synthesize");
  }
}

config::ControllerConfig LoadBothDofs(const std::string& path) {
  config::ControllerConfig cfg = config::LoadControllerConfig(path);
  for (const char* dof : kDofNames) {
    if (cfg.dofs.count(dof) == 0) {
      throw InputError(path + ": key 'dofs." + dof + "': missing (the runtime drives both DOFs)");
    }
  }
  return cfg;
}

// Step 2: the typed parts of one run, owned here; the loop sees them through its interfaces.
struct RunParts {
  runtime::LoopOptions loop;
  std::unique_ptr<runtime::RigBackend> rig;
  std::unique_ptr<MesoEstimator> estimator;
  std::unique_ptr<UieLqgController> controllers[2];
  std::unique_ptr<runtime::SafetySupervisor> safety;
  VirtualLaw laws[2];
  VirtualLaw restrain[2];
  std::vector<std::string> warnings;
};

runtime::LoopOptions LoopOptionsFor(const RunOptions& o, double rate_hz) {
  runtime::LoopOptions lo;
  lo.rate_hz = rate_hz;
  lo.duration_s = o.duration_s;
  lo.realtime = o.realtime;
  lo.realtime_options = o.realtime_options;
  lo.realtime_options.cpu = o.LoopCpu();  // resolved once: the log writer and monitor avoid it
  lo.metrics.skip_s = o.ramp_s;           // tracking ignores the soft-start ramp
  if (o.trace_out != nullptr) {
    if (!runtime::FullTraceFits(o.duration_s, rate_hz)) {
      throw InputError("vsds run: --duration " + FormatSignificant(o.duration_s, 10) + " s at " +
                       FormatSignificant(rate_hz, 10) +
                       " Hz: an in-process run with its full trace holds at most " +
                       std::to_string(runtime::kMaxFullTraceSamples) +
                       " samples (600 s at 10 kHz); run `vsds run --log` and analyse the log");
    }
    lo.full_trace_samples = size_t(runtime::FullTraceSamples(o.duration_s, rate_hz));
  }
  return lo;
}

std::unique_ptr<runtime::RigBackend> MakeBackend(const RunOptions& o,
                                                 const runtime::LoopOptions& lo,
                                                 const config::ControllerConfig& cfg) {
  runtime::BackendRequest req;
  req.spec = o.rig;
  req.rate_hz = lo.rate_hz;
  req.realtime = o.realtime;
  req.read_timeout_s = o.udp_read_timeout_s;
  // The run without the restrained hold: RUNNING, the blend into the restrain law, its release.
  req.max_run_time_s = o.duration_s + 2 * o.ramp_s + lo.post_fault_s;
  req.seed = o.seed;
  req.scenario_path = o.scenario_path;
  req.rig_params_path = o.rig_params_path;
  for (int i = 0; i < 2; ++i) req.voltage_max_v[i] = cfg.dofs.at(kDofNames[i]).limits.voltage_max_v;
  return RunBackends().Create(req);
}

std::unique_ptr<runtime::SafetySupervisor> MakeSupervisor(const RunOptions& o,
                                                          const config::ControllerConfig& cfg,
                                                          const std::string& expected_hash) {
  runtime::SafetyOptions so = SafetyOptionsFor(cfg);
  so.expected_config_hash = expected_hash;
  so.ramp_up_s = o.ramp_s;
  so.ramp_down_s = o.ramp_s;
  so.stale_sensor_periods = o.stale_sensor_periods;
  so.max_sequence_gap = o.max_sequence_gap;
  so.overrun_consecutive_max = o.overrun_consecutive_max;
  so.overrun_total_max = o.overrun_total_max;
  std::string error;
  if (!so.IsValid(&error)) throw InputError(o.config_path + ": limits: " + error);
  return std::make_unique<runtime::SafetySupervisor>(so);
}

RunParts AssembleParts(const RunOptions& o, const config::ControllerConfig& cfg,
                       const sim::Scenario& scenario, const std::string& expected_hash) {
  RunParts p;
  p.loop = LoopOptionsFor(o, cfg.rate_hz);
  p.loop.encoder_interpolation = cfg.encoder_interpolation;
  p.loop.velocity_gain_correction_hz = cfg.velocity_gain_correction_hz;
  p.rig = MakeBackend(o, p.loop, cfg);
  for (const std::string& w : p.rig->Warnings()) p.warnings.push_back(w);
  p.estimator = std::make_unique<MesoEstimator>(cfg.meso, cfg.rate_hz);
  const VirtualLaw* scenario_laws[2] = {&scenario.plunge, &scenario.pitch};
  for (int i = 0; i < 2; ++i) {
    const config::DofConfig& dof = cfg.dofs.at(kDofNames[i]);
    p.controllers[i] = std::make_unique<UieLqgController>(dof, o.controller);
    p.laws[i] = LawFor(dof, *scenario_laws[i]);
    p.restrain[i] = dof.restrain;
    if (dof.law && *dof.law != *scenario_laws[i]) {
      p.warnings.push_back(std::string(kDofNames[i]) +
                           ": the config's virtual law differs from the scenario's; the rig "
                           "tracks the config's, --rig ideal integrates the scenario's");
    }
  }
  p.safety = MakeSupervisor(o, cfg, expected_hash);
  return p;
}

runtime::LoopComponents Components(const RunOptions& o, RunParts& p) {
  runtime::LoopComponents c;
  c.rig = o.decorate_rig ? o.decorate_rig(p.rig.get()) : p.rig.get();
  c.estimator = p.estimator.get();
  c.controllers[0] = p.controllers[0].get();
  c.controllers[1] = p.controllers[1].get();
  c.laws[0] = p.laws[0];
  c.laws[1] = p.laws[1];
  c.restrain[0] = p.restrain[0];
  c.restrain[1] = p.restrain[1];
  c.safety = p.safety.get();
  c.stop_request = o.stop_request;
  c.wind_off_confirmed = o.wind_off_confirmed;
  c.live_changes = o.live_changes;
  c.operator_stop = o.operator_stop;
  c.operator_wind_off = o.operator_wind_off;
  return c;
}

std::optional<SafeStop> SafeStopOf(const LoopResult& r) {
  if (r.fault != FaultReason::kNone) return SafeStop{FaultReasonName(r.fault), r.fault_time_s};
  if (r.stop.cause == runtime::StopCause::kSignal) return SafeStop{"signal", r.stop.request_s};
  if (!r.started) return SafeStop{"start_failed", 0.0};
  return std::nullopt;
}

// A live change as one JSON object (the log's trailer and the summary).
Json LiveChangeToJson(const runtime::LiveChangeEvent& e) {
  Json j{{"id", e.id}, {"t_s", e.t_s}, {"ramp_s", e.ramp_s}};
  for (int i = 0; i < 2; ++i) {
    j[kDofNames[i]] =
        Json{{"from", VirtualLawToJson(e.from[i])}, {"to", VirtualLawToJson(e.to[i])}};
  }
  return j;
}

runtime::LogWriterSummary CloseLog(runtime::LogWriter* log, const LoopResult& r) {
  LogMetadata trailer = {{"final_state", SafetyStateName(r.final_state)},
                         {"safe_stop", r.fault != FaultReason::kNone ? FaultReasonName(r.fault)
                                       : r.stop.cause == runtime::StopCause::kSignal ? "signal"
                                                                                     : "none"},
                         {"stop_path", runtime::StopPathName(r.stop)},
                         {"fault_time_s", FormatSignificant(r.fault_time_s, 10)},
                         {"records_dropped", std::to_string(log->dropped())}};
  // The live changes, one `# live_change: {...}` line each, in the order the loop took them:
  // with the log's live_change column they replay the run (runtime/README.md, "Live changes").
  for (const runtime::LiveChangeEvent& e : r.live_changes) {
    trailer.emplace_back("live_change", LiveChangeToJson(e).dump());
  }
  return log->Close(trailer);
}

std::optional<double> Time(double t) { return t >= 0 ? std::optional<double>(t) : std::nullopt; }

StopSummary SummarizeStop(const LoopResult& r, double rate_hz) {
  StopSummary s;
  s.path = runtime::StopPathName(r.stop);
  s.cause = runtime::StopCauseName(r.stop.cause);
  s.request_s = Time(r.stop.request_s);
  s.restrained_s = Time(r.stop.restrained_s);
  s.wind_off_s = Time(r.stop.wind_off_s);
  s.released_s = Time(r.stop.released_s);
  s.brake_s = Time(r.stop.brake_s);
  s.tunnel_stop_s = Time(r.stop.tunnel_stop_s);
  s.held_s = double(r.held_periods) / rate_hz;
  s.peak_h_m = r.stop_motion.peak_abs_q[0];
  s.peak_alpha_rad = r.stop_motion.peak_abs_q[1];
  // At rest when the run ended: the last sample outside the tolerance was not the last period.
  const double end_s = double(r.periods - 1) / rate_hz;
  if (r.stop.request_s >= 0 && r.stop_motion.last_outside_rest_s < end_s - 0.5 / rate_hz) {
    s.at_rest_after_s = r.stop_motion.at_rest_after_s;
  }
  return s;
}

// The LCO figures over the last quarter of the RUNNING time (from its first sample), at most
// `max_analysis_s` of samples: the window the frequency and phase figures use, and what the
// bounded tail holds (runtime/metrics.h).
analysis::LcoMetrics MeasureRunLco(const runtime::StreamingFigures& f, double rate_hz,
                                   const runtime::MetricsOptions& mo) {
  const runtime::RunTrace tail = f.Tail(f.tail_size());
  const analysis::LcoOptions lo;
  if (tail.size() == 0) return analysis::MeasureLcoWindow(tail.t_s, tail.q[0], tail.q[1], 0, lo);
  const double t_start = tail.t_s.back() - lo.window_fraction * (tail.t_s.back() - f.first_t_s());
  size_t begin =
      size_t(std::lower_bound(tail.t_s.begin(), tail.t_s.end(), t_start) - tail.t_s.begin());
  const size_t most = size_t(mo.max_analysis_s * rate_hz);
  if (tail.size() - begin > most) begin = tail.size() - most;
  return analysis::MeasureLcoWindow(tail.t_s, tail.q[0], tail.q[1], begin, lo);
}

// Step 4: the figures of merit and diagnostics of the finished run.
RunSummary Summarize(const RunOptions& o, const std::string& hash, const std::string& scenario,
                     double rate_hz, const LoopResult& r, const std::vector<std::string>& warnings,
                     const runtime::RigBackend& rig, const runtime::MetricsOptions& metrics) {
  RunSummary s;
  s.armed = true;
  s.timing = SummarizeTiming(r.timing, o.realtime);
  s.vsds_version = kVersion;
  s.config_hash = hash;
  s.scenario = scenario;
  s.rig = o.rig;
  s.controller = control::ToString(o.controller);
  s.rate_hz = rate_hz;
  s.duration_s = o.duration_s;
  s.realtime = o.realtime;
  s.periods = r.periods;
  s.running_samples = r.figures.samples();
  s.final_state = SafetyStateName(r.final_state);
  s.safe_stop = SafeStopOf(r);
  s.stop = SummarizeStop(r, rate_hz);
  s.warnings = warnings;
  s.realtime_setup = r.realtime_setup;
  for (int i = 0; i < 2; ++i) s.dofs[i] = r.figures.Dof(i, rate_hz, metrics);
  s.tracking_against = r.has_truth ? "true_state" : "encoder_and_observer";
  s.flutter = MeasureRunLco(r.figures, rate_hz, metrics);
  for (const runtime::LiveChangeEvent& e : r.live_changes)
    s.live_changes.push_back(LiveChangeToJson(e));
  if (!rig.diagnostics_key().empty())
    s.backend = BackendDiagnostics{rig.diagnostics_key(), rig.Diagnostics()};
  s.end_stops = rig.end_stops();
  return s;
}

}  // namespace

namespace {

// What a run is checked against before anything starts: the options, the config's hash, the
// scenario, both DOFs of the config and the restrain law's coverage. InputError otherwise.
struct CheckedInputs {
  HashCheck hash;
  sim::Scenario scenario;
  config::ControllerConfig cfg;
};

CheckedInputs CheckRunInputs(const RunOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw InputError("vsds run: " + error);
  CheckedInputs in;
  in.hash = CheckConfigHash(o);
  in.scenario = sim::LoadScenario(o.scenario_path);
  if (!in.hash.ok()) RefuseToArm(o, in.hash);
  in.cfg = LoadBothDofs(o.config_path);
  CheckRestrainCovers(o, in.cfg, in.scenario);
  return in;
}

}  // namespace

void CheckRun(const RunOptions& o) { CheckRunInputs(o); }

RunReport ExecuteRun(const RunOptions& o) {
  const CheckedInputs in = CheckRunInputs(o);
  const HashCheck& hash = in.hash;
  const sim::Scenario& scenario = in.scenario;
  const config::ControllerConfig& cfg = in.cfg;
  LogMetadata meta = RunLogMetadata(o, hash.actual, scenario.name);
  meta.emplace_back("rate_hz", FormatSignificant(cfg.rate_hz, 10));

  RunParts parts = AssembleParts(o, cfg, scenario, hash.expected);
  runtime::LoopComponents comp = Components(o, parts);
  std::vector<runtime::ScheduledChange> replay;
  if (!o.replay_changes_path.empty()) {
    replay = ReadLoggedChanges(o.replay_changes_path, cfg.rate_hz);
    if (replay.size() > parts.loop.max_live_changes) {
      throw InputError(o.replay_changes_path + ": more live changes than a run records (" +
                       std::to_string(parts.loop.max_live_changes) + ")");
    }
    comp.scheduled_changes = &replay;
  }
  runtime::LogWriterOptions log_options;
  log_options.housekeeping = o.Housekeeping();
  runtime::LogWriter log(log_options);
  if (!o.log_path.empty()) {
    log.SetTap(o.record_tap);
    log.Open(o.log_path, meta);
    comp.log = &log;
  }
  if (o.on_start) {
    LiveRunInfo info;
    info.metadata = meta;
    info.rate_hz = cfg.rate_hz;
    for (int i = 0; i < 2; ++i) {
      info.laws[i] = parts.laws[i];
      info.live_bounds[i] = cfg.dofs.at(kDofNames[i]).live_bounds;
    }
    info.max_live_changes = parts.loop.max_live_changes;
    info.log = comp.log;
    o.on_start(info);
  }

  LoopResult r = runtime::RunLoop(parts.loop, comp, hash.actual);
  if (!r.started) {
    // Never renamed over the previous run's log: the .partial goes, OUT stays as it was.
    log.Discard();
    throw InputError("vsds run: " + parts.rig->Describe() + ": " + r.start_error);
  }
  std::optional<runtime::LogWriterSummary> log_summary;
  if (comp.log != nullptr) log_summary = CloseLog(&log, r);

  RunReport report;
  report.started = true;
  report.final_state = SafetyStateName(r.final_state);
  report.fault = FaultReasonName(r.fault);
  report.fault_time_s = r.fault_time_s;
  report.warnings = parts.warnings;
  for (const std::string& w : r.realtime_setup.warnings) report.warnings.push_back(w);
  report.summary = Summarize(o, hash.actual, scenario.name, cfg.rate_hz, r, report.warnings,
                             *parts.rig, parts.loop.metrics);
  report.summary.log = log_summary;
  if (!o.summary_path.empty()) {
    WriteJsonFileAtomically(o.summary_path, RunSummaryToJson(report.summary));
  }
  if (o.trace_out != nullptr) *o.trace_out = std::move(r.trace);
  return report;
}

}  // namespace vsds::bundle
