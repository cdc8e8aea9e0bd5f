#include "bundle/run_summary.h"

#include "common/error.h"

namespace vsds::bundle {

namespace {

constexpr const char* kFormat = "vsds.run-summary/1";
constexpr const char* kDofNames[2] = {"plunge", "pitch"};

DurationFigures Figures(const runtime::DurationHistogram& h) {
  return DurationFigures{h.Percentile(0.5), h.Percentile(0.99), h.max_ns(), h.mean_ns(), h.count()};
}

Json ToJson(const DurationFigures& f) {
  return Json{{"p50", f.p50}, {"p99", f.p99}, {"max", f.max}, {"mean", f.mean}, {"count", f.count}};
}

// An object that may be null; the key must be present.
bool IsNull(const JsonReader& r, const std::string& key) {
  if (!r.Has(key)) r.Fail(key, "missing (expected in a " + std::string(kFormat) + ")");
  return r.Raw().at(key).is_null();
}

DurationFigures ReadFigures(const JsonReader& r) {
  DurationFigures f;
  f.p50 = r.GetDouble("p50");
  f.p99 = r.GetDouble("p99");
  f.max = r.GetDouble("max");
  f.mean = r.GetDouble("mean");
  f.count = r.GetUint64("count");
  return f;
}

SafeStop ReadSafeStop(const JsonReader& r) {
  return {r.GetString("reason"), r.GetDouble("time_s")};
}

Json ToJson(const std::optional<SafeStop>& s) {
  return s ? Json{{"reason", s->reason}, {"time_s", s->time_s}} : Json(nullptr);
}

void WriteTiming(const TimingSummary& t, Json* j) {
  (*j)["deadline_misses"] = t.deadline_misses;
  (*j)["overruns"] = {{"total", t.overruns_total},
                      {"longest_consecutive", t.longest_consecutive},
                      {"worst_ns", t.worst_overrun_ns},
                      {"missed_periods", t.missed_periods}};
  (*j)["step_time_ns"] = ToJson(t.step_time_ns);
  (*j)["control_time_ns"] = ToJson(t.control_time_ns);
  (*j)["wake_latency_ns"] = t.wake_latency_ns ? ToJson(*t.wake_latency_ns) : Json(nullptr);
}

TimingSummary ReadTiming(const JsonReader& r) {
  TimingSummary t;
  t.deadline_misses = r.GetUint64("deadline_misses");
  const JsonReader o = r.Child("overruns");
  t.overruns_total = o.GetUint64("total");
  t.longest_consecutive = o.GetUint64("longest_consecutive");
  t.worst_overrun_ns = o.GetDouble("worst_ns");
  t.missed_periods = o.GetUint64("missed_periods");
  t.step_time_ns = ReadFigures(r.Child("step_time_ns"));
  t.control_time_ns = ReadFigures(r.Child("control_time_ns"));
  if (!IsNull(r, "wake_latency_ns")) t.wake_latency_ns = ReadFigures(r.Child("wake_latency_ns"));
  return t;
}

Json ToJson(const runtime::DofMetrics& m) {
  return Json{{"tracking_rms", m.tracking_rms},
              {"tracking_nrmse_percent", m.tracking_nrmse_percent},
              {"phase_lag_deg", m.phase_lag_deg},
              {"displacement_to_force_phase_deg", m.displacement_to_force_phase_deg},
              {"dominant_frequency_hz", m.dominant_frequency_hz},
              {"displacement_amplitude", m.displacement_amplitude},
              {"valid", m.valid}};
}

runtime::DofMetrics ReadDofMetrics(const JsonReader& r) {
  runtime::DofMetrics m;
  m.tracking_rms = r.GetDouble("tracking_rms");
  m.tracking_nrmse_percent = r.GetDouble("tracking_nrmse_percent");
  m.phase_lag_deg = r.GetDouble("phase_lag_deg");
  m.displacement_to_force_phase_deg = r.GetDouble("displacement_to_force_phase_deg");
  m.dominant_frequency_hz = r.GetDouble("dominant_frequency_hz");
  m.displacement_amplitude = r.GetDouble("displacement_amplitude");
  m.valid = r.GetBool("valid");
  return m;
}

Json ToJson(const analysis::LcoMetrics& l) {
  return Json{{"lco", l.lco},
              {"h_amplitude_m", l.h_amplitude_m},
              {"alpha_amplitude_rad", l.alpha_amplitude_rad},
              {"frequency_hz", l.frequency_hz},
              {"amplitude_ratio", l.amplitude_ratio},
              {"cycles", l.cycles}};
}

analysis::LcoMetrics ReadLco(const JsonReader& r) {
  analysis::LcoMetrics l;
  l.lco = r.GetBool("lco");
  l.h_amplitude_m = r.GetDouble("h_amplitude_m");
  l.alpha_amplitude_rad = r.GetDouble("alpha_amplitude_rad");
  l.frequency_hz = r.GetDouble("frequency_hz");
  l.amplitude_ratio = r.GetDouble("amplitude_ratio");
  l.cycles = r.GetInt("cycles");
  return l;
}

Json ToJson(const runtime::LogWriterSummary& l) {
  return Json{{"path", l.path},
              {"records_written", l.records_written},
              {"records_dropped", l.records_dropped},
              {"closed_cleanly", l.closed_cleanly},
              {"error", l.error}};
}

runtime::LogWriterSummary ReadLog(const JsonReader& r) {
  runtime::LogWriterSummary l;
  l.opened = true;
  l.path = r.GetString("path");
  l.records_written = r.GetUint64("records_written");
  l.records_dropped = r.GetUint64("records_dropped");
  l.closed_cleanly = r.GetBool("closed_cleanly");
  l.error = r.GetString("error");
  return l;
}

Json ToJson(const StopSummary& s) {
  return Json{{"path", s.path},
              {"cause", s.cause},
              {"request_s", OptionalNumberToJson(s.request_s)},
              {"restrained_s", OptionalNumberToJson(s.restrained_s)},
              {"wind_off_s", OptionalNumberToJson(s.wind_off_s)},
              {"released_s", OptionalNumberToJson(s.released_s)},
              {"brake_s", OptionalNumberToJson(s.brake_s)},
              {"tunnel_stop_s", OptionalNumberToJson(s.tunnel_stop_s)},
              {"held_s", s.held_s},
              {"peak_h_m", s.peak_h_m},
              {"peak_alpha_rad", s.peak_alpha_rad},
              {"at_rest_after_s", OptionalNumberToJson(s.at_rest_after_s)}};
}

StopSummary ReadStop(const JsonReader& r) {
  StopSummary s;
  s.path = r.GetString("path");
  s.cause = r.GetString("cause");
  s.request_s = r.GetOptionalDouble("request_s");
  s.restrained_s = r.GetOptionalDouble("restrained_s");
  s.wind_off_s = r.GetOptionalDouble("wind_off_s");
  s.released_s = r.GetOptionalDouble("released_s");
  s.brake_s = r.GetOptionalDouble("brake_s");
  s.tunnel_stop_s = r.GetOptionalDouble("tunnel_stop_s");
  s.held_s = r.GetDouble("held_s");
  s.peak_h_m = r.GetDouble("peak_h_m");
  s.peak_alpha_rad = r.GetDouble("peak_alpha_rad");
  s.at_rest_after_s = r.GetOptionalDouble("at_rest_after_s");
  return s;
}

}  // namespace

TimingSummary SummarizeTiming(const runtime::TimingStats& t, bool realtime) {
  TimingSummary s;
  s.deadline_misses = t.overruns;
  s.overruns_total = t.overruns;
  s.longest_consecutive = t.longest_overrun_run;
  s.worst_overrun_ns = t.worst_overrun_ns;
  s.missed_periods = t.missed_periods;
  s.step_time_ns = Figures(t.step_ns);
  s.control_time_ns = Figures(t.control_ns);
  if (realtime) s.wake_latency_ns = Figures(t.wake_latency_ns);
  return s;
}

Json RunSummaryToJson(const RunSummary& s) {
  if (!s.armed) {
    return Json{{"format", kFormat},
                {"config_hash", s.config_hash},
                {"expected_config_hash", s.expected_config_hash},
                {"final_state", s.final_state},
                {"safe_stop", ToJson(s.safe_stop)},
                {"periods", s.periods}};
  }
  Json j;
  WriteTiming(s.timing, &j);
  j["format"] = kFormat;
  j["vsds_version"] = s.vsds_version;
  j["config_hash"] = s.config_hash;
  j["scenario"] = s.scenario;
  j["rig"] = s.rig;
  j["controller"] = s.controller;
  j["rate_hz"] = s.rate_hz;
  j["duration_s"] = s.duration_s;
  j["realtime"] = s.realtime;
  j["periods"] = s.periods;
  j["running_samples"] = s.running_samples;
  j["final_state"] = s.final_state;
  j["safe_stop"] = ToJson(s.safe_stop);
  j["stop"] = ToJson(s.stop);
  j["warnings"] = s.warnings;
  j["realtime_setup"] = {{"memory_locked", s.realtime_setup.memory_locked},
                         {"fifo_scheduling", s.realtime_setup.fifo_scheduling},
                         {"cpu_pinned", s.realtime_setup.cpu_pinned},
                         {"cpu", s.realtime_setup.cpu},
                         {"warnings", s.realtime_setup.warnings}};
  // Per DOF in full, and the contract's flat per-DOF maps of the headline figures.
  Json dofs = Json::object(), rms = Json::object(), nrmse = Json::object(), lag = Json::object();
  for (int i = 0; i < 2; ++i) {
    dofs[kDofNames[i]] = ToJson(s.dofs[i]);
    rms[kDofNames[i]] = s.dofs[i].tracking_rms;
    nrmse[kDofNames[i]] = s.dofs[i].tracking_nrmse_percent;
    lag[kDofNames[i]] = s.dofs[i].phase_lag_deg;
  }
  j["dofs"] = dofs;
  j["tracking_rms"] = rms;
  j["tracking_nrmse_percent"] = nrmse;
  j["phase_lag_deg"] = lag;
  j["tracking_against"] = s.tracking_against;
  j["flutter"] = ToJson(s.flutter);
  j["log"] = s.log ? ToJson(*s.log) : Json(nullptr);
  if (s.end_stops) {
    const runtime::EndStopReport& e = *s.end_stops;
    j["end_stops"] =
        Json{{"plunge", Json{{"impacts", e.impacts[0]}, {"peak_force_n", e.peak_force[0]}}},
             {"pitch", Json{{"impacts", e.impacts[1]}, {"peak_torque_nm", e.peak_force[1]}}}};
  }
  if (!s.live_changes.empty()) j["live_changes"] = s.live_changes;
  if (s.backend) {
    Json b = Json::object();
    for (const auto& [name, value] : s.backend->counters) b[name] = value;
    j[s.backend->key] = b;
  }
  return j;
}

RunSummary RunSummaryFromJson(const Json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": expected a " + std::string(kFormat) + " object");
  const JsonReader r(j, source);
  r.RequireFormat("vsds.run-summary", {1});
  RunSummary s;
  s.config_hash = r.GetString("config_hash");
  s.final_state = r.GetString("final_state");
  if (!IsNull(r, "safe_stop")) s.safe_stop = ReadSafeStop(r.Child("safe_stop"));
  s.periods = r.GetUint64("periods");
  s.armed = !r.Has("expected_config_hash");
  if (!s.armed) {
    s.expected_config_hash = r.GetString("expected_config_hash");
    return s;
  }
  s.timing = ReadTiming(r);
  s.vsds_version = r.GetString("vsds_version");
  s.scenario = r.GetString("scenario");
  s.rig = r.GetString("rig");
  s.controller = r.GetString("controller");
  s.rate_hz = r.GetDouble("rate_hz");
  s.duration_s = r.GetDouble("duration_s");
  s.realtime = r.GetBool("realtime");
  s.running_samples = r.GetUint64("running_samples");
  s.stop = ReadStop(r.Child("stop"));
  s.warnings = r.GetStrings("warnings");
  const JsonReader setup = r.Child("realtime_setup");
  s.realtime_setup.memory_locked = setup.GetBool("memory_locked");
  s.realtime_setup.fifo_scheduling = setup.GetBool("fifo_scheduling");
  s.realtime_setup.cpu_pinned = setup.GetBool("cpu_pinned");
  // Added within /1 (the loop's CPU, issue 16): a summary written before it has no "cpu" and
  // reads as -1, the report's "not pinned to a known CPU".
  s.realtime_setup.cpu = setup.GetInt("cpu", -1);
  s.realtime_setup.warnings = setup.GetStrings("warnings");
  const JsonReader dofs = r.Child("dofs");
  for (int i = 0; i < 2; ++i) s.dofs[i] = ReadDofMetrics(dofs.Child(kDofNames[i]));
  s.tracking_against = r.GetString("tracking_against");
  s.flutter = ReadLco(r.Child("flutter"));
  if (!IsNull(r, "log")) s.log = ReadLog(r.Child("log"));
  if (r.Has("end_stops")) {
    const JsonReader e = r.Child("end_stops");
    const JsonReader ep = e.Child("plunge"), ea = e.Child("pitch");
    runtime::EndStopReport es;
    es.impacts[0] = ep.GetUint64("impacts");
    es.impacts[1] = ea.GetUint64("impacts");
    es.peak_force[0] = ep.GetDouble("peak_force_n");
    es.peak_force[1] = ea.GetDouble("peak_torque_nm");
    s.end_stops = es;
  }
  if (r.Has("live_changes")) {
    if (!r.Raw().at("live_changes").is_array()) r.Fail("live_changes", "expected an array");
    for (const Json& e : r.Raw().at("live_changes")) s.live_changes.push_back(e);
  }
  if (r.Has("udp")) {
    BackendDiagnostics b;
    b.key = "udp";
    const JsonReader u = r.Child("udp");
    for (const std::string& k : u.Keys()) b.counters.emplace_back(k, u.GetUint64(k));
    s.backend = b;
  }
  return s;
}

}  // namespace vsds::bundle
