#include "demo/demo_results.h"

#include <cmath>
#include <tuple>

#include "common/error.h"

namespace vsds::demo {

namespace {

// A number of results.json: present, a number or null (a non-finite value, read as NaN).
double Num(const JsonReader& r, const std::string& key) {
  return r.GetOptionalDouble(key).value_or(NAN);
}

bool Bool(const JsonReader& r, const std::string& key) {
  if (!r.Has(key)) r.Fail(key, "missing");
  const Json& v = r.Raw().at(key);
  if (!v.is_boolean()) r.Fail(key, "expected true or false, got " + JsonTypeName(v));
  return v.get<bool>();
}

// The elements of the array at `key` of the object at `path`, each read by `read` with its own
// key path ("path.key[i]"), so a message names the element.
template <typename T, typename Read>
std::vector<T> Elements(const JsonReader& r, const std::string& path, const std::string& key,
                        Read read) {
  if (!r.Has(key)) r.Fail(key, "missing");
  const Json& a = r.Raw().at(key);
  if (!a.is_array()) r.Fail(key, "expected an array, got " + JsonTypeName(a));
  std::vector<T> out;
  const std::string base = (path.empty() ? "" : path + ".") + key;
  for (size_t i = 0; i < a.size(); ++i) {
    out.push_back(read(a[i], base + "[" + std::to_string(i) + "]"));
  }
  return out;
}

std::vector<std::string> Strings(const JsonReader& r, const std::string& path,
                                 const std::string& key) {
  return Elements<std::string>(r, path, key, [&](const Json& e, const std::string& where) {
    if (!e.is_string()) {
      throw InputError(r.source() + ": key '" + where + "': expected a string, got " +
                       JsonTypeName(e));
    }
    return e.get<std::string>();
  });
}

// A child object's reader and its key path.
std::pair<JsonReader, std::string> Child(const JsonReader& r, const std::string& path,
                                         const std::string& key) {
  return {r.Child(key), (path.empty() ? "" : path + ".") + key};
}

// An object that may be null (nullopt), read by `read`.
template <typename T, typename Read>
std::optional<T> Nullable(const JsonReader& r, const std::string& path, const std::string& key,
                          Read read) {
  if (!r.Has(key)) r.Fail(key, "missing");
  if (r.Raw().at(key).is_null()) return std::nullopt;
  const auto [c, where] = Child(r, path, key);
  return read(c, where);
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

PoleFigures PoleFromJson(const Json& j, const std::string& source, const std::string& path) {
  const JsonReader r(j, source, path);
  return {Num(r, "real"), Num(r, "imag"), Num(r, "natural_frequency_hz"), Num(r, "damping_ratio")};
}

Json CorrelationToJson(const CorrelationFigures& c) {
  return {{"pass", c.pass},
          {"worst", c.worst},
          {"band", c.band},
          {"lags_outside", c.lags_outside},
          {"lags", c.lags}};
}

CorrelationFigures CorrelationFromJson(const JsonReader& r) {
  return {Bool(r, "pass"), Num(r, "worst"), Num(r, "band"), r.GetInt("lags_outside"),
          r.GetInt("lags")};
}

Json PolesToJson(const std::vector<PoleFigures>& poles) {
  Json a = Json::array();
  for (const PoleFigures& p : poles) a.push_back(PoleToJson(p));
  return a;
}

Json ModeToJson(const CampaignMode& m) {
  return {{"frequency_hz", m.frequency_hz},
          {"frequency_std_hz", m.frequency_std_hz},
          {"damping_ratio", m.damping_ratio},
          {"damping_std", m.damping_std}};
}

Json LinearModeToJson(const CampaignLinearMode& m) {
  return {{"frequency_hz", m.frequency_hz}, {"damping_ratio", m.damping_ratio}};
}

Json PointToJson(const CampaignPointFigures& p) {
  Json j = {{"sustained", p.sustained},
            {"lco", p.lco},
            {"h_amplitude_m", p.h_amplitude_m},
            {"alpha_amplitude_rad", p.alpha_amplitude_rad},
            {"lco_frequency_hz", p.lco_frequency_hz},
            {"residual_alpha_rms_rad", p.residual_alpha_rms_rad},
            {"flutter_mode", NullableToJson(p.flutter_mode, &ModeToJson)}};
  if (p.linear_flutter_mode) j["linear_flutter_mode"] = LinearModeToJson(*p.linear_flutter_mode);
  return j;
}

CampaignPointFigures PointFromJson(const JsonReader& r, const std::string& path) {
  CampaignPointFigures p;
  p.sustained = Bool(r, "sustained");
  p.lco = Bool(r, "lco");
  p.h_amplitude_m = Num(r, "h_amplitude_m");
  p.alpha_amplitude_rad = Num(r, "alpha_amplitude_rad");
  p.lco_frequency_hz = Num(r, "lco_frequency_hz");
  p.residual_alpha_rms_rad = Num(r, "residual_alpha_rms_rad");
  p.flutter_mode =
      Nullable<CampaignMode>(r, path, "flutter_mode", [](const JsonReader& m, const std::string&) {
        return CampaignMode{Num(m, "frequency_hz"), Num(m, "frequency_std_hz"),
                            Num(m, "damping_ratio"), Num(m, "damping_std")};
      });
  if (r.Has("linear_flutter_mode")) {
    const JsonReader l = r.Child("linear_flutter_mode");
    p.linear_flutter_mode = CampaignLinearMode{Num(l, "frequency_hz"), Num(l, "damping_ratio")};
  }
  return p;
}

Json OnsetToJson(const CampaignOnset& o) {
  return {{"bisection", OptionalNumberToJson(o.bisection)},
          {"bisection_bracket_mps", {o.bracket_low_mps, o.bracket_high_mps}},
          {"bisection_note", o.bisection_note},
          {"extrapolation", OptionalNumberToJson(o.extrapolation)},
          {"extrapolation_note", o.extrapolation_note}};
}

CampaignOnset OnsetFromJson(const JsonReader& r, const std::string&) {
  CampaignOnset o;
  o.bisection = r.GetOptionalDouble("bisection");
  const Eigen::VectorXd bracket = r.GetVector("bisection_bracket_mps");
  if (bracket.size() != 2) r.Fail("bisection_bracket_mps", "expected [low, high]");
  o.bracket_low_mps = bracket(0);
  o.bracket_high_mps = bracket(1);
  o.bisection_note = r.GetString("bisection_note");
  o.extrapolation = r.GetOptionalDouble("extrapolation");
  o.extrapolation_note = r.GetString("extrapolation_note");
  return o;
}

Json RowToJson(const CampaignPointRow& p) {
  return {{"factor", p.factor},
          {"airspeed_mps", p.airspeed_mps},
          {"ideal", NullableToJson(p.ideal, &PointToJson)},
          {"uie-lqg", NullableToJson(p.uie_lqg, &PointToJson)},
          {"lqg", NullableToJson(p.lqg, &PointToJson)}};
}

CampaignPointRow RowFromJson(const Json& j, const std::string& source, const std::string& path) {
  const JsonReader r(j, source, path);
  CampaignPointRow p;
  p.factor = Num(r, "factor");
  p.airspeed_mps = Num(r, "airspeed_mps");
  p.ideal = Nullable<CampaignPointFigures>(r, path, "ideal", PointFromJson);
  p.uie_lqg = Nullable<CampaignPointFigures>(r, path, "uie-lqg", PointFromJson);
  p.lqg = Nullable<CampaignPointFigures>(r, path, "lqg", PointFromJson);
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
  const auto pole = [&](const Json& e, const std::string& where) {
    return PoleFromJson(e, source, where);
  };
  DriveIdentification d;
  d.model = r.GetString("model");
  d.estimation_percent = Num(r, "estimation_percent");
  d.validation_percent = Num(r, "validation_percent");
  d.poles = Elements<PoleFigures>(r, path, "poles", pole);
  d.true_poles = Elements<PoleFigures>(r, path, "true_poles", pole);
  d.pole_relative_error = Num(r, "pole_relative_error");
  d.input_delay_s = Num(r, "input_delay_s");
  d.input_delay_std_s = Num(r, "input_delay_std_s");
  d.true_input_delay_s = Num(r, "true_input_delay_s");
  d.dc_gain = Num(r, "dc_gain");
  d.true_dc_gain = Num(r, "true_dc_gain");
  d.warnings = Strings(r, path, "warnings");
  d.seconds = Num(r, "seconds");
  d.validation_fit_recomputed_percent = Num(r, "validation_fit_recomputed_percent");
  d.residual_whiteness = CorrelationFromJson(r.Child("residual_whiteness"));
  d.input_residual = CorrelationFromJson(r.Child("input_residual"));
  d.frequency_median_relative_error = Num(r, "frequency_median_relative_error");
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
  s.spectral_radius = Num(r, "spectral_radius");
  s.stability_margin = Num(r, "stability_margin");
  s.gain_margin_db = Num(r, "gain_margin_db");
  s.phase_margin_deg = Num(r, "phase_margin_deg");
  s.bandwidth_hz = Num(r, "bandwidth_hz");
  s.force_loop_phase_lag_2hz_deg = Num(r, "force_loop_phase_lag_2hz_deg");
  s.force_loop_phase_lag_3hz_deg = Num(r, "force_loop_phase_lag_3hz_deg");
  s.sensitivity_2hz = Num(r, "sensitivity_2hz");
  s.sensitivity_3hz = Num(r, "sensitivity_3hz");
  s.sensitivity_peak = Num(r, "sensitivity_peak");
  s.integral_weight_scale = Num(r, "integral_weight_scale");
  s.lqg_gain_margin_db = Num(r, "lqg_gain_margin_db");
  s.lqg_phase_margin_deg = Num(r, "lqg_phase_margin_deg");
  return s;
}

bool CampaignMode::operator==(const CampaignMode& o) const {
  return std::tie(frequency_hz, frequency_std_hz, damping_ratio, damping_std) ==
         std::tie(o.frequency_hz, o.frequency_std_hz, o.damping_ratio, o.damping_std);
}

bool CampaignLinearMode::operator==(const CampaignLinearMode& o) const {
  return std::tie(frequency_hz, damping_ratio) == std::tie(o.frequency_hz, o.damping_ratio);
}

bool CampaignPointFigures::operator==(const CampaignPointFigures& o) const {
  return std::tie(sustained, lco, h_amplitude_m, alpha_amplitude_rad, lco_frequency_hz,
                  residual_alpha_rms_rad, flutter_mode, linear_flutter_mode) ==
         std::tie(o.sustained, o.lco, o.h_amplitude_m, o.alpha_amplitude_rad, o.lco_frequency_hz,
                  o.residual_alpha_rms_rad, o.flutter_mode, o.linear_flutter_mode);
}

bool CampaignOnset::operator==(const CampaignOnset& o) const {
  return std::tie(bisection, bracket_low_mps, bracket_high_mps, bisection_note, extrapolation,
                  extrapolation_note) == std::tie(o.bisection, o.bracket_low_mps,
                                                  o.bracket_high_mps, o.bisection_note,
                                                  o.extrapolation, o.extrapolation_note);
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
  c.linear_onset_mps = Num(r, "linear_onset_mps");
  c.sweep_file = r.GetString("sweep_file");
  c.lqg_sweep_file = r.GetString("lqg_sweep_file");
  c.run_duration_s = Num(r, "run_duration_s");
  c.bisection_tolerance = Num(r, "bisection_tolerance");
  const auto [onset, onset_path] = Child(r, path, "onset");
  c.onset_ideal = Nullable<CampaignOnset>(onset, onset_path, "ideal", OnsetFromJson);
  c.onset_uie_lqg = Nullable<CampaignOnset>(onset, onset_path, "uie-lqg", OnsetFromJson);
  c.points = Elements<CampaignPointRow>(
      r, path, "points",
      [&](const Json& e, const std::string& w) { return RowFromJson(e, source, w); });
  return c;
}

}  // namespace vsds::demo
