#include "demo/demo_results.h"

#include <cmath>
#include <tuple>

#include "analysis/flutter_json.h"
#include "common/concepts_json.h"
#include "common/error.h"

namespace vsds::demo {

namespace {

const char* const kDofs[2] = {"plunge", "pitch"};

// An object that may be null (nullopt), read by `read`; the key must be present.
template <typename T, typename Read>
std::optional<T> Nullable(const JsonReader& r, const std::string& key, Read read) {
  if (!r.Has(key)) r.Fail(key, "missing (an object or null)");
  if (r.Raw().at(key).is_null()) return std::nullopt;
  return read(r.Child(key));
}

template <typename T>
Json NullableToJson(const std::optional<T>& v, Json (*write)(const T&)) {
  return v ? write(*v) : Json(nullptr);
}

Json PoleToJson(const PoleFigures& p) {
  return {{"real", p.real},
          {"imag", p.imag},
          {"natural_frequency_hz", p.natural_frequency_hz},
          {"damping_ratio", p.damping_ratio}};
}

PoleFigures PoleFromJson(const JsonReader& r) {
  return {r.GetDoubleOrNan("real"), r.GetDoubleOrNan("imag"),
          r.GetDoubleOrNan("natural_frequency_hz"), r.GetDoubleOrNan("damping_ratio")};
}

std::vector<PoleFigures> PolesFromJson(const JsonReader& r, const std::string& key) {
  std::vector<PoleFigures> poles;
  for (const JsonReader& p : r.GetObjects(key)) poles.push_back(PoleFromJson(p));
  return poles;
}

Json CorrelationToJson(const CorrelationFigures& c) {
  return {{"pass", c.pass},
          {"worst", c.worst},
          {"band", c.band},
          {"lags_outside", c.lags_outside},
          {"lags", c.lags}};
}

CorrelationFigures CorrelationFromJson(const JsonReader& r) {
  return {r.GetBool("pass"), r.GetDoubleOrNan("worst"), r.GetDoubleOrNan("band"),
          r.GetInt("lags_outside"), r.GetInt("lags")};
}

Json PolesToJson(const std::vector<PoleFigures>& poles) {
  Json a = Json::array();
  for (const PoleFigures& p : poles) a.push_back(PoleToJson(p));
  return a;
}

Json OnsetToJson(const CampaignOnset& o) {
  return {{"bisection", OptionalNumberToJson(o.bisection)},
          {"bisection_bracket_mps", {o.bracket_low_mps, o.bracket_high_mps}},
          {"bisection_note", o.bisection_note},
          {"extrapolation", OptionalNumberToJson(o.extrapolation)},
          {"extrapolation_note", o.extrapolation_note},
          {"seeds",
           {{"chains", o.seeds},
            {"found", o.seeds_found},
            {"mean_mps", OptionalNumberToJson(o.seeds_mean_mps)},
            {"standard_error_mps", FiniteOrNull(o.seeds_standard_error_mps)},
            {"scatter_mps", FiniteOrNull(o.seeds_scatter_mps)}}}};
}

CampaignOnset OnsetFromJson(const JsonReader& r) {
  CampaignOnset o;
  o.bisection = r.GetOptionalDouble("bisection");
  const Eigen::VectorXd bracket = r.GetVector("bisection_bracket_mps");
  if (bracket.size() != 2) r.Fail("bisection_bracket_mps", "expected [low, high]");
  o.bracket_low_mps = bracket(0);
  o.bracket_high_mps = bracket(1);
  o.bisection_note = r.GetString("bisection_note");
  o.extrapolation = r.GetOptionalDouble("extrapolation");
  o.extrapolation_note = r.GetString("extrapolation_note");
  const JsonReader seeds = r.Child("seeds");
  o.seeds = seeds.GetInt("chains");
  o.seeds_found = seeds.GetInt("found");
  o.seeds_mean_mps = seeds.GetOptionalDouble("mean_mps");
  o.seeds_standard_error_mps = seeds.GetDoubleOrNan("standard_error_mps");
  o.seeds_scatter_mps = seeds.GetDoubleOrNan("scatter_mps");
  return o;
}

Json RowToJson(const CampaignPointRow& p) {
  return {{"factor", p.factor},
          {"airspeed_mps", p.airspeed_mps},
          {"ideal", NullableToJson(p.ideal, &campaign::PointFiguresToJson)},
          {"uie-lqg", NullableToJson(p.uie_lqg, &campaign::PointFiguresToJson)},
          {"lqg", NullableToJson(p.lqg, &campaign::PointFiguresToJson)}};
}

CampaignPointRow RowFromJson(const JsonReader& r) {
  CampaignPointRow p;
  p.factor = r.GetDoubleOrNan("factor");
  p.airspeed_mps = r.GetDoubleOrNan("airspeed_mps");
  p.ideal = Nullable<campaign::PointFigures>(r, "ideal", campaign::PointFiguresFromJson);
  p.uie_lqg = Nullable<campaign::PointFigures>(r, "uie-lqg", campaign::PointFiguresFromJson);
  p.lqg = Nullable<campaign::PointFigures>(r, "lqg", campaign::PointFiguresFromJson);
  return p;
}

}  // namespace

bool PoleFigures::operator==(const PoleFigures& o) const {
  return std::tie(real, imag, natural_frequency_hz, damping_ratio) ==
         std::tie(o.real, o.imag, o.natural_frequency_hz, o.damping_ratio);
}

bool CorrelationFigures::operator==(const CorrelationFigures& o) const {
  return std::tie(pass, worst, band, lags_outside, lags) ==
         std::tie(o.pass, o.worst, o.band, o.lags_outside, o.lags);
}

bool DriveIdentification::operator==(const DriveIdentification& o) const {
  return std::tie(model, estimation_percent, validation_percent, poles, true_poles,
                  pole_relative_error, input_delay_s, input_delay_std_s, true_input_delay_s,
                  dc_gain, true_dc_gain, warnings, seconds, validation_fit_recomputed_percent,
                  residual_whiteness, input_residual, frequency_median_relative_error) ==
         std::tie(o.model, o.estimation_percent, o.validation_percent, o.poles, o.true_poles,
                  o.pole_relative_error, o.input_delay_s, o.input_delay_std_s, o.true_input_delay_s,
                  o.dc_gain, o.true_dc_gain, o.warnings, o.seconds,
                  o.validation_fit_recomputed_percent, o.residual_whiteness, o.input_residual,
                  o.frequency_median_relative_error);
}

Json DriveIdentificationToJson(const DriveIdentification& d) {
  return {{"model", d.model},
          {"estimation_percent", d.estimation_percent},
          {"validation_percent", d.validation_percent},
          {"poles", PolesToJson(d.poles)},
          {"true_poles", PolesToJson(d.true_poles)},
          {"pole_relative_error", d.pole_relative_error},
          {"input_delay_s", d.input_delay_s},
          {"input_delay_std_s", d.input_delay_std_s},
          {"true_input_delay_s", d.true_input_delay_s},
          {"dc_gain", d.dc_gain},
          {"true_dc_gain", d.true_dc_gain},
          {"warnings", d.warnings},
          {"seconds", d.seconds},
          {"validation_fit_recomputed_percent", d.validation_fit_recomputed_percent},
          {"residual_whiteness", CorrelationToJson(d.residual_whiteness)},
          {"input_residual", CorrelationToJson(d.input_residual)},
          {"frequency_median_relative_error", d.frequency_median_relative_error}};
}

DriveIdentification DriveIdentificationFromJson(const Json& j, const std::string& source,
                                                const std::string& path) {
  const JsonReader r(j, source, path);
  DriveIdentification d;
  d.model = r.GetString("model");
  d.estimation_percent = r.GetDoubleOrNan("estimation_percent");
  d.validation_percent = r.GetDoubleOrNan("validation_percent");
  d.poles = PolesFromJson(r, "poles");
  d.true_poles = PolesFromJson(r, "true_poles");
  d.pole_relative_error = r.GetDoubleOrNan("pole_relative_error");
  d.input_delay_s = r.GetDoubleOrNan("input_delay_s");
  d.input_delay_std_s = r.GetDoubleOrNan("input_delay_std_s");
  d.true_input_delay_s = r.GetDoubleOrNan("true_input_delay_s");
  d.dc_gain = r.GetDoubleOrNan("dc_gain");
  d.true_dc_gain = r.GetDoubleOrNan("true_dc_gain");
  d.warnings = r.GetStrings("warnings");
  d.seconds = r.GetDoubleOrNan("seconds");
  d.validation_fit_recomputed_percent = r.GetDoubleOrNan("validation_fit_recomputed_percent");
  d.residual_whiteness = CorrelationFromJson(r.Child("residual_whiteness"));
  d.input_residual = CorrelationFromJson(r.Child("input_residual"));
  d.frequency_median_relative_error = r.GetDoubleOrNan("frequency_median_relative_error");
  return d;
}

bool SynthesisFigures::operator==(const SynthesisFigures& o) const {
  return std::tie(spectral_radius, stability_margin, gain_margin_db, phase_margin_deg, bandwidth_hz,
                  force_loop_phase_lag_2hz_deg, force_loop_phase_lag_3hz_deg, sensitivity_2hz,
                  sensitivity_3hz, sensitivity_peak, integral_weight_scale, lqg_gain_margin_db,
                  lqg_phase_margin_deg) ==
         std::tie(o.spectral_radius, o.stability_margin, o.gain_margin_db, o.phase_margin_deg,
                  o.bandwidth_hz, o.force_loop_phase_lag_2hz_deg, o.force_loop_phase_lag_3hz_deg,
                  o.sensitivity_2hz, o.sensitivity_3hz, o.sensitivity_peak, o.integral_weight_scale,
                  o.lqg_gain_margin_db, o.lqg_phase_margin_deg);
}

Json SynthesisFiguresToJson(const SynthesisFigures& s) {
  return {{"spectral_radius", s.spectral_radius},
          {"stability_margin", s.stability_margin},
          {"gain_margin_db", s.gain_margin_db},
          {"phase_margin_deg", s.phase_margin_deg},
          {"bandwidth_hz", s.bandwidth_hz},
          {"force_loop_phase_lag_2hz_deg", s.force_loop_phase_lag_2hz_deg},
          {"force_loop_phase_lag_3hz_deg", s.force_loop_phase_lag_3hz_deg},
          {"sensitivity_2hz", s.sensitivity_2hz},
          {"sensitivity_3hz", s.sensitivity_3hz},
          {"sensitivity_peak", s.sensitivity_peak},
          {"integral_weight_scale", s.integral_weight_scale},
          {"lqg_gain_margin_db", s.lqg_gain_margin_db},
          {"lqg_phase_margin_deg", s.lqg_phase_margin_deg}};
}

SynthesisFigures SynthesisFiguresFromJson(const Json& j, const std::string& source,
                                          const std::string& path) {
  const JsonReader r(j, source, path);
  SynthesisFigures s;
  s.spectral_radius = r.GetDoubleOrNan("spectral_radius");
  s.stability_margin = r.GetDoubleOrNan("stability_margin");
  s.gain_margin_db = r.GetDoubleOrNan("gain_margin_db");
  s.phase_margin_deg = r.GetDoubleOrNan("phase_margin_deg");
  s.bandwidth_hz = r.GetDoubleOrNan("bandwidth_hz");
  s.force_loop_phase_lag_2hz_deg = r.GetDoubleOrNan("force_loop_phase_lag_2hz_deg");
  s.force_loop_phase_lag_3hz_deg = r.GetDoubleOrNan("force_loop_phase_lag_3hz_deg");
  s.sensitivity_2hz = r.GetDoubleOrNan("sensitivity_2hz");
  s.sensitivity_3hz = r.GetDoubleOrNan("sensitivity_3hz");
  s.sensitivity_peak = r.GetDoubleOrNan("sensitivity_peak");
  s.integral_weight_scale = r.GetDoubleOrNan("integral_weight_scale");
  s.lqg_gain_margin_db = r.GetDoubleOrNan("lqg_gain_margin_db");
  s.lqg_phase_margin_deg = r.GetDoubleOrNan("lqg_phase_margin_deg");
  return s;
}

bool CampaignOnset::operator==(const CampaignOnset& o) const {
  // NaN spreads (fewer than two seeds found) compare equal to NaN.
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  return std::tie(bisection, bracket_low_mps, bracket_high_mps, bisection_note, extrapolation,
                  extrapolation_note, seeds, seeds_found, seeds_mean_mps) ==
             std::tie(o.bisection, o.bracket_low_mps, o.bracket_high_mps, o.bisection_note,
                      o.extrapolation, o.extrapolation_note, o.seeds, o.seeds_found,
                      o.seeds_mean_mps) &&
         same(seeds_standard_error_mps, o.seeds_standard_error_mps) &&
         same(seeds_scatter_mps, o.seeds_scatter_mps);
}

bool CampaignPointRow::operator==(const CampaignPointRow& o) const {
  return std::tie(factor, airspeed_mps, ideal, uie_lqg, lqg) ==
         std::tie(o.factor, o.airspeed_mps, o.ideal, o.uie_lqg, o.lqg);
}

bool CampaignCase::operator==(const CampaignCase& o) const {
  return std::tie(name, linear_onset_mps, sweep_file, lqg_sweep_file, run_duration_s,
                  bisection_tolerance, onset_ideal, onset_uie_lqg, points) ==
         std::tie(o.name, o.linear_onset_mps, o.sweep_file, o.lqg_sweep_file, o.run_duration_s,
                  o.bisection_tolerance, o.onset_ideal, o.onset_uie_lqg, o.points);
}

Json CampaignCaseToJson(const CampaignCase& c) {
  Json points = Json::array();
  for (const CampaignPointRow& p : c.points) points.push_back(RowToJson(p));
  return {{"name", c.name},
          {"linear_onset_mps", c.linear_onset_mps},
          {"sweep_file", c.sweep_file},
          {"lqg_sweep_file", c.lqg_sweep_file},
          {"run_duration_s", c.run_duration_s},
          {"bisection_tolerance", c.bisection_tolerance},
          {"onset",
           {{"ideal", NullableToJson(c.onset_ideal, &OnsetToJson)},
            {"uie-lqg", NullableToJson(c.onset_uie_lqg, &OnsetToJson)}}},
          {"points", points}};
}

CampaignCase CampaignCaseFromJson(const Json& j, const std::string& source,
                                  const std::string& path) {
  const JsonReader r(j, source, path);
  CampaignCase c;
  c.name = r.GetString("name");
  c.linear_onset_mps = r.GetDoubleOrNan("linear_onset_mps");
  c.sweep_file = r.GetString("sweep_file");
  c.lqg_sweep_file = r.GetString("lqg_sweep_file");
  c.run_duration_s = r.GetDoubleOrNan("run_duration_s");
  c.bisection_tolerance = r.GetDoubleOrNan("bisection_tolerance");
  const JsonReader onset = r.Child("onset");
  c.onset_ideal = Nullable<CampaignOnset>(onset, "ideal", OnsetFromJson);
  c.onset_uie_lqg = Nullable<CampaignOnset>(onset, "uie-lqg", OnsetFromJson);
  for (const JsonReader& p : r.GetObjects("points")) c.points.push_back(RowFromJson(p));
  return c;
}

Json RecordedOptionsToJson(const DemoOptions& o) {
  return {{"chirp_duration_s", o.chirp_duration_s},
          {"run_duration_s", o.run_duration_s},
          {"realtime_run_s", o.realtime_run_s},
          {"rate_hz", o.rate_hz},
          {"seed", o.seed}};
}

DemoOptions RecordedOptionsFromJson(const JsonReader& r) {
  DemoOptions o;
  o.chirp_duration_s = r.GetDouble("chirp_duration_s");
  o.run_duration_s = r.GetDouble("run_duration_s");
  o.realtime_run_s = r.GetDouble("realtime_run_s");
  o.rate_hz = r.GetDouble("rate_hz");
  o.seed = r.GetUint64("seed");
  return o;
}

Json StepsToJson(const std::vector<DemoStep>& steps) {
  Json a = Json::array();
  for (const DemoStep& s : steps) a.push_back({{"name", s.name}, {"seconds", s.seconds}});
  return a;
}

std::vector<DemoStep> StepsFromJson(const JsonReader& r, const std::string& key) {
  std::vector<DemoStep> steps;
  for (const JsonReader& s : r.GetObjects(key)) {
    steps.push_back({s.GetString("name"), s.GetDouble("seconds"), ""});
  }
  return steps;
}

bool ChirpRecord::operator==(const ChirpRecord& o) const {
  return std::tie(log, samples, u_rms_v, true_drive_model_fit_percent, saturated_fraction, f0_hz,
                  f1_hz) == std::tie(o.log, o.samples, o.u_rms_v, o.true_drive_model_fit_percent,
                                     o.saturated_fraction, o.f0_hz, o.f1_hz);
}

Json ChirpRecordToJson(const ChirpRecord& c) {
  return {{"log", c.log},
          {"samples", c.samples},
          {"u_rms_v", c.u_rms_v},
          {"true_drive_model_fit_percent", c.true_drive_model_fit_percent},
          {"saturated_fraction", c.saturated_fraction},
          {"f0_hz", c.f0_hz},
          {"f1_hz", c.f1_hz}};
}

ChirpRecord ChirpRecordFromJson(const JsonReader& r) {
  ChirpRecord c;
  c.log = r.GetString("log");
  c.samples = r.GetUint64("samples");
  c.u_rms_v = r.GetDoubleOrNan("u_rms_v");
  c.true_drive_model_fit_percent = r.GetDoubleOrNan("true_drive_model_fit_percent");
  c.saturated_fraction = r.GetDoubleOrNan("saturated_fraction");
  c.f0_hz = r.GetDouble("f0_hz");
  c.f1_hz = r.GetDouble("f1_hz");
  return c;
}

Json MesoResultsToJson(const MesoResults& m) {
  Json j = {{"file", m.file},
            {"tuning", m.tuning},
            {"comparison", m.comparison.ToJson()},
            {"best_filtered_derivative_tau_s", m.best_filtered_derivative_tau_s}};
  WriteMesoGains(m.gains, &j);
  return j;
}

MesoResults MesoResultsFromJson(const JsonReader& r) {
  MesoResults m;
  m.gains = ReadMesoGains(r);
  m.file = r.GetString("file");
  m.tuning = r.Child("tuning").Raw();
  m.comparison = observer_tuning::ComparisonFromJson(r, "comparison");
  m.best_filtered_derivative_tau_s = r.GetDoubleOrNan("best_filtered_derivative_tau_s");
  return m;
}

Json DemoRunToJson(const DemoRun& r) {
  Json j = bundle::RunSummaryToJson(r.summary);
  if (r.realized_springs) j["realized_springs"] = campaign::FidelityToJson(*r.realized_springs);
  j["summary_file"] = r.summary_file;
  return j;
}

DemoRun DemoRunFromJson(const Json& j, const std::string& source, const std::string& path) {
  DemoRun run;
  run.summary = bundle::RunSummaryFromJson(j, source + ": " + path);
  const JsonReader r(j, source, path);
  if (r.Has("realized_springs")) {
    run.realized_springs = campaign::FidelityFromJson(r.Child("realized_springs"));
  }
  run.summary_file = r.GetString("summary_file");
  return run;
}

const DemoRun& ScenarioResults::Run(const std::string& run) const {
  for (int i = 0; i < 4; ++i) {
    if (run == kScenarioRuns[i]) return runs[i];
  }
  throw ComputationError("ScenarioResults: no run '" + run + "'");
}

Json ScenarioResultsToJson(const ScenarioResults& s) {
  Json j = {{"name", s.name}, {"airspeed_mps", s.airspeed_mps}, {"file", s.file}};
  for (int i = 0; i < 4; ++i) j["runs"][kScenarioRuns[i]] = DemoRunToJson(s.runs[i]);
  j["flutter"] = analysis::FlutterResultToJson(s.flutter);
  j["flutter"]["found"] = s.flutter.found;
  return j;
}

ScenarioResults ScenarioResultsFromJson(const JsonReader& r) {
  ScenarioResults s;
  s.name = r.GetString("name");
  s.airspeed_mps = r.GetDouble("airspeed_mps");
  s.file = r.GetString("file");
  const JsonReader runs = r.Child("runs");
  for (int i = 0; i < 4; ++i) {
    s.runs[i] = DemoRunFromJson(runs.Child(kScenarioRuns[i]).Raw(), r.source(),
                                runs.path() + "." + kScenarioRuns[i]);
  }
  const JsonReader flutter = r.Child("flutter");
  s.flutter = analysis::FlutterResultFromJson(flutter);
  if (flutter.GetBool("found") != s.flutter.found) {
    flutter.Fail("found", "disagrees with flutter_speed_mps");
  }
  return s;
}

namespace {

// The synthesis figures of both DOFs at `key` ("synthesis", "synthesis_fidelity").
void SynthesisFromJson(const JsonReader& r, const std::string& key, SynthesisFigures out[2]) {
  const JsonReader s = r.Child(key);
  for (int i = 0; i < 2; ++i) {
    const JsonReader dof = s.Child(kDofs[i]);
    out[i] = SynthesisFiguresFromJson(dof.Raw(), r.source(), dof.path());
  }
}

}  // namespace

DemoResults DemoResultsFromJson(const Json& j, const std::string& source) {
  const JsonReader r(j, source);
  DemoResults d;
  d.vsds_version = r.GetString("vsds_version");
  d.total_seconds = r.GetDouble("total_seconds");
  d.options = RecordedOptionsFromJson(r.Child("options"));
  d.steps = StepsFromJson(r, "steps");
  d.warnings = r.GetStrings("warnings");
  const JsonReader chirp = r.Child("chirp"), identification = r.Child("identification");
  for (int i = 0; i < 2; ++i) {
    d.chirp_validation[i] = ChirpRecordFromJson(chirp.Child(kDofs[i]).Child("validation"));
    const JsonReader id = identification.Child(kDofs[i]);
    d.identification[i] = DriveIdentificationFromJson(id.Raw(), source, id.path());
  }
  d.meso = MesoResultsFromJson(r.Child("meso"));
  SynthesisFromJson(r, "synthesis", d.synthesis);
  SynthesisFromJson(r, "synthesis_fidelity", d.synthesis_fidelity);
  d.controller_fidelity_friction_hash = r.GetString("controller_fidelity_friction_hash");
  for (const JsonReader& s : r.GetObjects("scenarios")) {
    d.scenarios.push_back(ScenarioResultsFromJson(s));
  }
  if (r.Has("realtime_run")) {
    d.realtime_run = DemoRunFromJson(r.Child("realtime_run").Raw(), source, "realtime_run");
  }
  if (r.Has("campaign")) {
    d.campaign.emplace();
    for (const JsonReader& c : r.GetObjects("campaign")) {
      d.campaign->push_back(CampaignCaseFromJson(c.Raw(), source, c.path()));
    }
  }
  return d;
}

}  // namespace vsds::demo
