#include "runtime/run.h"

#include <cmath>
#include <ctime>
#include <memory>
#include <sstream>

#include "analysis/lco.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/version.h"
#include "config/controller_config.h"
#include "runtime/bundled.h"
#include "runtime/comedi_config.h"
#if defined(VSDS_HAVE_COMEDI)
#include "runtime/comedi_backend.h"
#endif
#include "runtime/metrics.h"
#include "runtime/udp_rig.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::runtime {

bool RunOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (config_path.empty()) return fail("--config is required");
  if (scenario_path.empty()) return fail("--scenario is required");
  if (rig != "sim" && rig != "ideal" && rig.compare(0, 6, "udp://") != 0 &&
      rig.compare(0, 7, "comedi:") != 0)
    return fail("--rig '" + rig + "': expected sim, ideal, udp://HOST:PORT or comedi:CONFIG.json");
  if (controller != "uie-lqg" && controller != "lqg")
    return fail("--controller '" + controller + "': expected uie-lqg or lqg");
  if (!(duration_s > 0) || !std::isfinite(duration_s) || duration_s > 86400)
    return fail("--duration must be in (0, 86400] s");
  if (!(ramp_s >= 0) || ramp_s > 60) return fail("--ramp must be in [0, 60] s");
  if (stale_sensor_periods < 1 || max_sequence_gap < 0 || overrun_consecutive_max < 1 ||
      overrun_total_max < 1)
    return fail("watchdog periods and overrun budgets must be >= 1");
  if (!(udp_read_timeout_s > 0)) return fail("UDP read timeout must be > 0");
  return realtime_options.IsValid(error);
}

std::string RunReport::BriefReport() const {
  std::ostringstream s;
  s << "run: " << final_state;
  if (fault != "none") s << " (fault " << fault << " at t = " << fault_time_s << " s)";
  if (summary.contains("periods")) s << ", " << summary["periods"].get<uint64_t>() << " periods";
  if (summary.contains("step_time_ns")) {
    const Json& st = summary["step_time_ns"];
    s << ", step p50/p99/max " << st["p50"].get<double>() << "/" << st["p99"].get<double>() << "/"
      << st["max"].get<double>() << " ns";
  }
  if (summary.contains("deadline_misses"))
    s << ", deadline misses " << summary["deadline_misses"].get<uint64_t>();
  if (summary.contains("flutter")) {
    const Json& f = summary["flutter"];
    s << "\n  flutter: lco " << (f["lco"].get<bool>() ? "yes" : "no") << ", h "
      << f["h_amplitude_m"].get<double>() << " m, alpha " << f["alpha_amplitude_rad"].get<double>()
      << " rad, " << f["frequency_hz"].get<double>() << " Hz";
  }
  if (summary.contains("tracking_nrmse_percent")) {
    const Json& t = summary["tracking_nrmse_percent"];
    const Json& p = summary["phase_lag_deg"];
    s << "\n  tracking NRMSE plunge " << t["plunge"].get<double>() << " %, pitch "
      << t["pitch"].get<double>() << " %; phase lag plunge " << p["plunge"].get<double>()
      << " deg, pitch " << p["pitch"].get<double>() << " deg";
  }
  if (summary.contains("log") && summary["log"].contains("records_dropped")) {
    s << "\n  log: " << summary["log"]["records_written"].get<uint64_t>() << " records, "
      << summary["log"]["records_dropped"].get<uint64_t>() << " dropped";
  }
  return s.str();
}

std::string RunReport::FullReport() const { return BriefReport() + "\n" + summary.dump(2); }

Json TimingToJson(const TimingStats& t, bool realtime) {
  auto hist = [](const DurationHistogram& h) {
    return Json{{"p50", h.Percentile(0.5)},
                {"p99", h.Percentile(0.99)},
                {"max", h.max_ns()},
                {"mean", h.mean_ns()},
                {"count", h.count()}};
  };
  Json j;
  j["deadline_misses"] = t.overruns;
  j["overruns"] = {{"total", t.overruns},
                   {"longest_consecutive", t.longest_overrun_run},
                   {"worst_ns", t.worst_overrun_ns},
                   {"missed_periods", t.missed_periods}};
  j["step_time_ns"] = hist(t.step_ns);
  j["control_time_ns"] = hist(t.control_ns);
  j["wake_latency_ns"] = realtime ? hist(t.wake_latency_ns) : Json(nullptr);
  return j;
}

namespace {

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

Json Udp(const UdpRigClient& c) {
  const udp::PacketCounters& k = c.counters();
  return Json{{"accepted", k.accepted},
              {"lost", k.lost},
              {"replayed", k.replayed},
              {"short", k.short_packets},
              {"long", k.long_packets},
              {"bad_magic", k.bad_magic},
              {"bad_version", k.bad_version},
              {"bad_type", k.bad_type},
              {"bad_crc", k.bad_crc},
              {"send_errors", c.send_errors()},
              {"commands_sent", c.commands_sent()},
              {"reads_without_sample", c.reads_without_sample()}};
}

}  // namespace

RunReport ExecuteRun(const RunOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw InputError("vsds run: " + error);
  RunReport report;

  // 1. Config hash, before anything else touches the rig.
  const Json raw = ReadJsonFile(o.config_path);
  const std::string stored =
      raw.is_object() && raw.contains("content_hash") && raw["content_hash"].is_string()
          ? raw["content_hash"].get<std::string>()
          : std::string();
  const std::string actual = JsonContentHash(raw, "content_hash");
  const std::string expected = o.expected_config_hash.empty() ? stored : o.expected_config_hash;
  const sim::Scenario scenario = sim::LoadScenario(o.scenario_path);

  std::vector<std::pair<std::string, std::string>> meta = {
      {"format", "vsds.runlog/1"},       {"vsds_version", kVersion},
      {"config", o.config_path},         {"config_hash", actual},
      {"scenario", scenario.name},       {"rig", o.rig},
      {"controller", o.controller},      {"realtime", o.realtime ? "true" : "false"},
      {"duration_s", Num(o.duration_s)}, {"start_time", UtcNow()}};

  SafetyOptions so;
  so.expected_config_hash = expected;
  if (stored != actual || actual != expected) {
    // The supervisor refuses to arm: log the FAULT (complete log, summary) and report bad input.
    SafetySupervisor refuse(so);
    refuse.Arm(actual, &error);
    LogWriter log;
    if (!o.log_path.empty()) {
      log.Open(o.log_path, meta);
      log.Close({{"final_state", "FAULT"},
                 {"safe_stop", "config_hash_mismatch"},
                 {"records_dropped", "0"}});
    }
    report.final_state = "FAULT";
    report.fault = FaultReasonName(FaultReason::kConfigHashMismatch);
    report.summary = {{"format", "vsds.run-summary/1"},
                      {"config_hash", actual},
                      {"expected_config_hash", expected},
                      {"final_state", "FAULT"},
                      {"safe_stop", {{"reason", report.fault}, {"time_s", 0.0}}},
                      {"periods", 0}};
    if (!o.summary_path.empty()) WriteJsonFileAtomically(o.summary_path, report.summary);
    throw InputError(
        o.config_path + ": key 'content_hash': " +
        (stored != actual
             ? "the stored hash " + stored + " does not match the content (" + actual + ")"
             : "the config's hash " + actual + " is not the expected " + expected) +
        "; refusing to arm");
  }
  const config::ControllerConfig cfg = config::LoadControllerConfig(o.config_path);
  for (const char* dof : {"plunge", "pitch"}) {
    if (cfg.dofs.count(dof) == 0) {
      throw InputError(o.config_path + ": key 'dofs." + dof +
                       "': missing (the runtime drives both DOFs)");
    }
  }
  const double rate_hz = cfg.rate_hz;
  meta.emplace_back("rate_hz", Num(rate_hz));
  const config::DofConfig& plunge = cfg.dofs.at("plunge");
  const config::DofConfig& pitch = cfg.dofs.at("pitch");

  // 2. Components.
  const sim::RigParameters rig_params = o.rig_params_path.empty()
                                            ? sim::DefaultRigParameters()
                                            : sim::LoadRigParameters(o.rig_params_path);
  LoopOptions lo;
  lo.rate_hz = rate_hz;
  lo.duration_s = o.duration_s;
  lo.realtime = o.realtime;
  lo.realtime_options = o.realtime_options;
  std::unique_ptr<RigBackend> rig;
  UdpRigClient* udp_client = nullptr;
  if (o.rig == "sim") {
    sim::RigOptions ro;
    ro.rate_hz = rate_hz;
    ro.seed = o.seed;
    rig.reset(new SimRigBackend(rig_params, scenario, ro));
  } else if (o.rig == "ideal") {
    rig.reset(new IdealRigBackend(scenario, rig_params,
                                  o.duration_s + o.ramp_s + lo.post_fault_s + 1.0, rate_hz));
  } else if (o.rig.compare(0, 7, "comedi:") == 0) {
#if defined(VSDS_HAVE_COMEDI)
    rig.reset(new ComediBackend(LoadComediConfig(o.rig.substr(7))));
#else
    throw InputError("--rig '" + o.rig + "': this vsds was built without libcomedi-dev");
#endif
  } else {
    UdpRigClientOptions uo = ParseUdpRigUrl(o.rig);
    uo.rate_hz = rate_hz;
    uo.read_timeout_s = o.realtime ? 0 : o.udp_read_timeout_s;
    udp_client = new UdpRigClient(uo);
    rig.reset(udp_client);
  }
  observer::MesoParams mp;
  mp.p1 = cfg.meso_p1;
  mp.p2 = cfg.meso_p2;
  mp.p3 = cfg.meso_p3;
  MesoEstimator estimator(mp, rate_hz);
  const bool use_uie = o.controller == "uie-lqg";
  UieLqgController c_plunge(plunge, use_uie), c_pitch(pitch, use_uie);

  so.rate_hz = rate_hz;
  so.ramp_up_s = o.ramp_s;
  so.ramp_down_s = o.ramp_s;
  const config::Limits* limits[2] = {&plunge.limits, &pitch.limits};
  for (int i = 0; i < 2; ++i) {
    so.dof[i].voltage_max_v = limits[i]->voltage_max_v;
    so.dof[i].slew_v_per_s = limits[i]->slew_v_per_s;
    so.dof[i].position_min = limits[i]->position_min;
    so.dof[i].position_max = limits[i]->position_max;
    so.dof[i].force_max = limits[i]->force_max;
  }
  so.stale_sensor_periods = o.stale_sensor_periods;
  so.max_sequence_gap = o.max_sequence_gap;
  so.overrun_consecutive_max = o.overrun_consecutive_max;
  so.overrun_total_max = o.overrun_total_max;
  if (!so.IsValid(&error)) throw InputError(o.config_path + ": limits: " + error);
  SafetySupervisor safety(so);

  LoopComponents comp;
  comp.rig = o.decorate_rig ? o.decorate_rig(rig.get()) : rig.get();
  comp.estimator = &estimator;
  comp.controllers[0] = &c_plunge;
  comp.controllers[1] = &c_pitch;
  comp.laws[0] = LawFor(plunge, scenario.plunge, o.config_path + ": plunge");
  comp.laws[1] = LawFor(pitch, scenario.pitch, o.config_path + ": pitch");
  comp.safety = &safety;
  comp.stop_request = o.stop_request;
  const sim::VirtualLaw* scenario_laws[2] = {&scenario.plunge, &scenario.pitch};
  const config::DofConfig* dof_cfgs[2] = {&plunge, &pitch};
  for (int i = 0; i < 2; ++i) {
    const VirtualLaw from_scenario = LawFor(config::DofConfig(), *scenario_laws[i], "scenario");
    const VirtualLaw& used = comp.laws[i];
    bool same = used.terms == from_scenario.terms && used.damping == from_scenario.damping;
    for (int t = 0; same && t < used.terms; ++t)
      same = used.stiffness_poly[t] == from_scenario.stiffness_poly[t];
    if (dof_cfgs[i]->law.given && !same) {
      report.warnings.push_back(std::string(i == 0 ? "plunge" : "pitch") +
                                ": the config's virtual law differs from the scenario's; the rig "
                                "tracks the config's, --rig ideal integrates the scenario's");
    }
  }
  LogWriter log;
  if (!o.log_path.empty()) {
    log.Open(o.log_path, meta);
    comp.log = &log;
  }

  // 3. Run.
  LoopResult r = RunLoop(lo, comp, actual);
  Json safe_stop = nullptr;
  if (r.fault != FaultReason::kNone) {
    safe_stop = {{"reason", FaultReasonName(r.fault)}, {"time_s", r.fault_time_s}};
  } else if (r.stopped_by_request) {
    safe_stop = {{"reason", "signal"}, {"time_s", r.stop_time_s}};
  } else if (!r.started) {
    safe_stop = {{"reason", "start_failed"}, {"time_s", 0.0}};
  }
  LogWriterSummary ls;
  if (comp.log != nullptr) {
    ls = log.Close({{"final_state", SafetyStateName(r.final_state)},
                    {"safe_stop", r.fault != FaultReason::kNone ? FaultReasonName(r.fault)
                                  : r.stopped_by_request        ? "signal"
                                                                : "none"},
                    {"fault_time_s", Num(r.fault_time_s)},
                    {"records_dropped", std::to_string(log.dropped())}});
  }
  if (!r.started) {
    throw InputError("vsds run: " + rig->Describe() + ": " + r.start_error);
  }

  // 4. Summary.
  report.started = true;
  report.final_state = SafetyStateName(r.final_state);
  report.fault = FaultReasonName(r.fault);
  report.fault_time_s = r.fault_time_s;
  for (const std::string& w : r.realtime_setup.warnings) report.warnings.push_back(w);
  Json s = TimingToJson(r.timing, o.realtime);
  s["format"] = "vsds.run-summary/1";
  s["vsds_version"] = kVersion;
  s["config_hash"] = actual;
  s["scenario"] = scenario.name;
  s["rig"] = o.rig;
  s["controller"] = o.controller;
  s["rate_hz"] = rate_hz;
  s["duration_s"] = o.duration_s;
  s["realtime"] = o.realtime;
  s["periods"] = r.periods;
  s["running_samples"] = r.trace.size();
  s["final_state"] = report.final_state;
  s["safe_stop"] = safe_stop;
  // Every warning of the run (law mismatch, real-time set-up refusals), so a summary read later
  // says what the printed run said.
  s["warnings"] = report.warnings;
  s["realtime_setup"] = {{"memory_locked", r.realtime_setup.memory_locked},
                         {"fifo_scheduling", r.realtime_setup.fifo_scheduling},
                         {"cpu_pinned", r.realtime_setup.cpu_pinned},
                         {"warnings", r.realtime_setup.warnings}};
  MetricsOptions mo;
  mo.skip_s = o.ramp_s;
  const char* names[2] = {"plunge", "pitch"};
  Json dofs = Json::object(), rms = Json::object(), nrmse = Json::object(), lag = Json::object();
  for (int i = 0; i < 2; ++i) {
    const DofMetrics m = ComputeDofMetrics(r.trace.t_s, r.trace.q[i], r.trace.measured[i],
                                           r.trace.target[i], rate_hz, mo);
    dofs[names[i]] = {{"tracking_rms", m.tracking_rms},
                      {"tracking_nrmse_percent", m.tracking_nrmse_percent},
                      {"phase_lag_deg", m.phase_lag_deg},
                      {"displacement_to_force_phase_deg", m.displacement_to_force_phase_deg},
                      {"dominant_frequency_hz", m.dominant_frequency_hz},
                      {"displacement_amplitude", m.displacement_amplitude},
                      {"valid", m.valid}};
    rms[names[i]] = m.tracking_rms;
    nrmse[names[i]] = m.tracking_nrmse_percent;
    lag[names[i]] = m.phase_lag_deg;
  }
  s["dofs"] = dofs;
  s["tracking_rms"] = rms;
  s["tracking_nrmse_percent"] = nrmse;
  s["phase_lag_deg"] = lag;
  s["tracking_against"] = r.trace.has_truth ? "true_state" : "encoder_and_observer";
  const analysis::LcoMetrics lco = analysis::MeasureLco(r.trace.t_s, r.trace.q[0], r.trace.q[1]);
  s["flutter"] = {{"lco", lco.lco},
                  {"h_amplitude_m", lco.h_amplitude_m},
                  {"alpha_amplitude_rad", lco.alpha_amplitude_rad},
                  {"frequency_hz", lco.frequency_hz},
                  {"amplitude_ratio", lco.amplitude_ratio},
                  {"cycles", lco.cycles}};
  if (comp.log != nullptr) {
    s["log"] = {{"path", ls.path},
                {"records_written", ls.records_written},
                {"records_dropped", ls.records_dropped},
                {"closed_cleanly", ls.closed_cleanly},
                {"error", ls.error}};
  } else {
    s["log"] = nullptr;
  }
  if (udp_client != nullptr) s["udp"] = Udp(*udp_client);
  report.summary = s;
  if (!o.summary_path.empty()) WriteJsonFileAtomically(o.summary_path, s);
  return report;
}

}  // namespace vsds::runtime
