#include "config/controller_config.h"

#include <cmath>

#include "common/concepts_json.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/text.h"

namespace vsds::config {

namespace {

constexpr const char* kFormat = "vsds.controller/1";

std::string Shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

void RequireShape(const JsonReader& r, const std::string& key, const Eigen::MatrixXd& m,
                  Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) {
    r.Fail(key, "expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                    " matrix, got " + Shape(m));
  }
}

Json LawToJson(const std::optional<VirtualLaw>& law) {
  return law ? VirtualLawToJson(*law) : Json(nullptr);
}

std::optional<VirtualLaw> LawFromJson(const JsonReader& parent, const std::string& key) {
  if (!parent.Has(key) || parent.Raw().at(key).is_null()) return std::nullopt;
  return ReadVirtualLaw(parent.Child(key));
}

Json DofToJson(const DofConfig& d) {
  Json j;
  j["model"] = Json{{"path", d.model_path}, {"hash", d.model_hash}};
  j["discretization_method"] = ToString(d.discretization_method);
  j["continuous"] = GainSetToJson(d.continuous);
  j["discrete"] = GainSetToJson(d.discrete);
  j["limits"] = LimitsToJson(d.limits);
  j["virtual"] = LawToJson(d.law);
  j["restrain"] = VirtualLawToJson(d.restrain);
  j["live_bounds"] = LiveBoundsToJson(d.live_bounds);
  if (d.friction_compensation) {
    j["friction_compensation"] = FrictionCompensationToJson(*d.friction_compensation);
  }
  j["closed_loop_poles"] = d.closed_loop_poles;
  j["spectral_radius"] = d.spectral_radius;
  j["stability_margin"] = d.stability_margin;
  return j;
}

DofConfig DofFromJson(const JsonReader& r, const std::string& name) {
  DofConfig d;
  d.name = name;
  const JsonReader model = r.Child("model");
  d.model_path = model.GetString("path");
  d.model_hash = model.GetString("hash");
  const std::string method = r.GetString("discretization_method");
  if (!StringToDiscretization(method, &d.discretization_method)) {
    r.Fail("discretization_method", UnknownDiscretizationMessage(method));
  }
  d.continuous = GainSetFromJson(r.Child("continuous"));
  d.discrete = GainSetFromJson(r.Child("discrete"));
  if (d.continuous.sample_time_s != 0.0) {
    r.Fail("continuous.sample_time_s", "expected 0 for the continuous gain set");
  }
  if (!(d.discrete.sample_time_s > 0.0)) {
    r.Fail("discrete.sample_time_s", "expected a positive sample time for the discrete gain set");
  }
  d.limits = ReadLimits(r.Child("limits"));
  d.law = LawFromJson(r, "virtual");
  if (!r.Has("restrain")) {
    r.Fail("restrain",
           "missing (the restrain law that holds the airfoil when a run starts and stops; older "
           "configs lack it): re-run vsds synthesize");
  }
  d.restrain = ReadVirtualLaw(r.Child("restrain"));
  if (!r.Has("live_bounds")) {
    r.Fail("live_bounds",
           "missing (the bounds of live changes of the virtual law, vsds set; older configs lack "
           "it): re-run vsds synthesize");
  }
  d.live_bounds = LiveBoundsFromJson(r.Child("live_bounds"));
  if (r.Has("friction_compensation")) {
    d.friction_compensation = FrictionCompensationFromJson(r.Child("friction_compensation"));
  }
  if (!r.Raw().contains("closed_loop_poles") || !r.Raw().at("closed_loop_poles").is_object()) {
    r.Fail("closed_loop_poles", "expected an object {\"continuous\": ..., \"sampled\": ...}");
  }
  d.closed_loop_poles = r.Raw().at("closed_loop_poles");
  d.spectral_radius = r.GetDouble("spectral_radius");
  d.stability_margin = r.GetDouble("stability_margin");
  return d;
}

Json RestrainCheckToJson(const RestrainCheck& c) {
  Json j{{"airspeed_max_mps", c.airspeed_max_mps},
         {"margin", c.margin},
         {"checked_up_to_mps", c.checked_up_to_mps},
         {"flutter_speed_mps", OptionalNumberToJson(c.flutter_speed_mps)},
         {"divergence_speed_mps", OptionalNumberToJson(c.divergence_speed_mps)},
         {"sweep_max_mps", c.sweep_max_mps},
         {"wind_off_mps", c.wind_off_mps},
         {"airfoil", c.airfoil},
         {"airfoil_source", c.airfoil_source}};
  if (c.realized) {
    const RestrainCheck::Realized& x = *c.realized;
    j["realized_loop"] = Json{{"rig_source", x.rig_source},
                              {"required_damping_ratio", x.required_damping_ratio},
                              {"min_damping_ratio", x.min_damping_ratio},
                              {"min_damping_airspeed_mps", x.min_damping_airspeed_mps},
                              {"spectral_radius_max", x.spectral_radius_max},
                              {"airspeeds_checked", x.airspeeds_checked}};
  }
  return j;
}

RestrainCheck RestrainCheckFromJson(const JsonReader& r) {
  r.RequireKnownKeys({"airspeed_max_mps", "margin", "checked_up_to_mps", "flutter_speed_mps",
                      "divergence_speed_mps", "sweep_max_mps", "wind_off_mps", "airfoil",
                      "airfoil_source", "realized_loop"});
  RestrainCheck c;
  c.airspeed_max_mps = r.GetDouble("airspeed_max_mps");
  if (!(c.airspeed_max_mps >= 0)) r.Fail("airspeed_max_mps", "expected an airspeed >= 0 m/s");
  c.margin = r.GetDouble("margin");
  if (!(c.margin >= 1)) r.Fail("margin", "expected a margin >= 1");
  c.checked_up_to_mps = r.GetDouble("checked_up_to_mps");
  c.flutter_speed_mps = r.GetOptionalDouble("flutter_speed_mps");
  c.divergence_speed_mps = r.GetOptionalDouble("divergence_speed_mps");
  c.sweep_max_mps = r.GetDouble("sweep_max_mps");
  c.wind_off_mps = r.GetDouble("wind_off_mps");
  if (!(c.wind_off_mps >= 0)) r.Fail("wind_off_mps", "expected an airspeed >= 0 m/s");
  if (!r.Has("airfoil")) r.Fail("airfoil", "missing (null when no airfoil was checked)");
  c.airfoil = r.Raw().at("airfoil");
  c.airfoil_source = r.GetString("airfoil_source");
  if (r.Has("realized_loop")) {
    const JsonReader x = r.Child("realized_loop");
    x.RequireKnownKeys({"rig_source", "required_damping_ratio", "min_damping_ratio",
                        "min_damping_airspeed_mps", "spectral_radius_max", "airspeeds_checked"});
    RestrainCheck::Realized v;
    v.rig_source = x.GetString("rig_source");
    v.required_damping_ratio = x.GetDouble("required_damping_ratio");
    v.min_damping_ratio = x.GetDouble("min_damping_ratio");
    v.min_damping_airspeed_mps = x.GetDouble("min_damping_airspeed_mps");
    v.spectral_radius_max = x.GetDouble("spectral_radius_max");
    v.airspeeds_checked = x.GetInt("airspeeds_checked");
    c.realized = v;
  }
  return c;
}

}  // namespace

Json GainSetToJson(const GainSet& g) {
  Json j;
  j["A"] = MatrixToJson(g.A);
  j["B"] = MatrixToJson(g.B);
  j["C"] = MatrixToJson(g.C);
  j["D"] = MatrixToJson(g.D);
  j["Kx"] = MatrixToJson(g.Kx);
  j["Kw"] = MatrixToJson(g.Kw);
  j["Kr"] = MatrixToJson(g.Kr);
  j["L"] = MatrixToJson(g.L);
  j["Kd"] = MatrixToJson(g.Kd);
  j["Gf"] = Json{{"A", MatrixToJson(g.Af)}, {"B", MatrixToJson(g.Bf)}, {"C", MatrixToJson(g.Cf)}};
  j["sample_time_s"] = g.sample_time_s;
  return j;
}

GainSet GainSetFromJson(const JsonReader& r) {
  GainSet g;
  g.A = r.GetMatrix("A");
  const Eigen::Index n = g.A.rows();
  RequireShape(r, "A", g.A, n, n);
  g.B = r.GetMatrix("B");
  const Eigen::Index m = g.B.cols();
  RequireShape(r, "B", g.B, n, m);
  g.C = r.GetMatrix("C");
  const Eigen::Index p = g.C.rows();
  RequireShape(r, "C", g.C, p, n);
  g.D = r.GetMatrix("D");
  RequireShape(r, "D", g.D, p, m);
  g.Kx = r.GetMatrix("Kx");
  RequireShape(r, "Kx", g.Kx, m, n);
  g.Kw = r.GetMatrix("Kw");
  RequireShape(r, "Kw", g.Kw, m, p);
  g.Kr = r.GetMatrix("Kr");
  RequireShape(r, "Kr", g.Kr, m, p);
  g.L = r.GetMatrix("L");
  RequireShape(r, "L", g.L, n, p);
  g.Kd = r.GetMatrix("Kd");
  RequireShape(r, "Kd", g.Kd, m, p);
  const JsonReader gf = r.Child("Gf");
  g.Af = gf.GetMatrix("A");
  const Eigen::Index nf = g.Af.rows();
  RequireShape(gf, "A", g.Af, nf, nf);
  g.Bf = gf.GetMatrix("B");
  RequireShape(gf, "B", g.Bf, nf, m);
  g.Cf = gf.GetMatrix("C");
  RequireShape(gf, "C", g.Cf, m, nf);
  g.sample_time_s = r.GetDouble("sample_time_s");
  if (g.sample_time_s < 0.0) r.Fail("sample_time_s", "expected a sample time >= 0");
  return g;
}

EncoderInterpolation ReadEncoderInterpolation(const JsonReader& r) {
  EncoderInterpolation e = EncoderInterpolation::kNone;
  const std::string name = r.GetString("encoder_interpolation", ToString(e));
  if (!StringToEncoderInterpolation(name, &e)) {
    r.Fail("encoder_interpolation", "unknown encoder interpolation \"" + name + "\" (expected " +
                                        EncoderInterpolationNames() + ")");
  }
  return e;
}

double ReadVelocityGainCorrection(const JsonReader& r, double rate_hz) {
  if (!r.Has("velocity_gain_correction_hz")) return 0.0;
  const double hz = r.GetDouble("velocity_gain_correction_hz");
  if (!(hz > 0) || !(hz <= rate_hz / 4)) {
    r.Fail("velocity_gain_correction_hz",
           "expected a cutoff in (0, " + FormatSignificant(rate_hz / 4, 6) +
               "] Hz (a quarter of the loop rate); omit the key for no correction");
  }
  return hz;
}

Json ControllerConfigToJson(const ControllerConfig& c) {
  Json j = c.raw.is_object() ? c.raw : Json::object();
  j.erase("content_hash");
  j["format"] = kFormat;
  j["rate_hz"] = c.rate_hz;
  j["sample_time_s"] = 1.0 / c.rate_hz;
  j["restrain"] = RestrainCheckToJson(c.restrain);
  Json dofs = Json::object();
  for (const auto& [name, d] : c.dofs) {
    Json dj = DofToJson(d);
    // Keep per-DOF extras (the design report) that raw carries.
    if (j.contains("dofs") && j["dofs"].contains(name) && j["dofs"][name].is_object()) {
      for (auto it = j["dofs"][name].begin(); it != j["dofs"][name].end(); ++it) {
        if (!dj.contains(it.key())) dj[it.key()] = it.value();
      }
    }
    // The DofConfig decides: a compensation removed from it must not come back from raw.
    if (!d.friction_compensation) dj.erase("friction_compensation");
    dofs[name] = dj;
  }
  j["dofs"] = dofs;
  Json meso = j.contains("meso") && j["meso"].is_object() ? j["meso"] : Json::object();
  WriteMesoGains(c.meso, &meso);
  meso["discrete"] = c.meso_discrete;
  j["meso"] = meso;
  j.erase("encoder_interpolation");
  if (c.encoder_interpolation != EncoderInterpolation::kNone) {
    j["encoder_interpolation"] = ToString(c.encoder_interpolation);
  }
  j.erase("velocity_gain_correction_hz");
  if (c.velocity_gain_correction_hz > 0) {
    j["velocity_gain_correction_hz"] = c.velocity_gain_correction_hz;
  }
  j["content_hash"] = JsonContentHash(j, "content_hash");
  return j;
}

void SaveControllerConfig(const std::string& path, const ControllerConfig& c) {
  if (!(c.rate_hz > 0.0)) throw InputError(path + ": controller config needs rate_hz > 0");
  if (c.dofs.empty()) throw InputError(path + ": controller config has no DOF");
  WriteJsonFileAtomically(path, ControllerConfigToJson(c));
}

ControllerConfig ControllerConfigFromJson(const Json& j, const std::string& source) {
  const JsonReader r(j, source);
  if (!j.is_object()) throw InputError(source + ": expected a JSON object");
  r.RequireFormat("vsds.controller", {1});
  ControllerConfig c;
  c.content_hash = r.GetString("content_hash");
  const std::string actual = JsonContentHash(j, "content_hash");
  if (actual != c.content_hash) {
    r.Fail("content_hash",
           "does not match the content (stored " + c.content_hash.substr(0, 12) + "..., computed " +
               actual.substr(0, 12) +
               "...): the file was modified after synthesis; re-run vsds synthesize");
  }
  c.rate_hz = r.GetPositiveDouble("rate_hz");
  if (!r.Has("restrain")) {
    r.Fail("restrain",
           "missing (what the restrain laws were checked against; older configs lack it): re-run "
           "vsds synthesize");
  }
  c.restrain = RestrainCheckFromJson(r.Child("restrain"));
  const JsonReader dofs = r.Child("dofs");
  for (const std::string& name : dofs.Keys()) {
    if (name != "plunge" && name != "pitch") {
      dofs.Fail(name, "unknown DOF (expected \"plunge\" or \"pitch\")");
    }
    DofConfig d = DofFromJson(dofs.Child(name), name);
    if (std::abs(d.discrete.sample_time_s * c.rate_hz - 1.0) > 1e-9) {
      dofs.Child(name).Child("discrete").Fail("sample_time_s", "expected 1/rate_hz");
    }
    c.dofs[name] = std::move(d);
  }
  if (c.dofs.empty()) r.Fail("dofs", "expected at least one DOF");
  const JsonReader meso = r.Child("meso");
  c.meso = ReadMesoGains(meso);
  c.meso_discrete = meso.Child("discrete").Raw();
  c.encoder_interpolation = ReadEncoderInterpolation(r);
  c.velocity_gain_correction_hz = ReadVelocityGainCorrection(r, c.rate_hz);
  c.raw = j;
  return c;
}

ControllerConfig LoadControllerConfig(const std::string& path) {
  const Json j = ReadJsonFile(path);
  return ControllerConfigFromJson(j, path);
}

namespace {
Json RangeToJson(const LiveRange& range) { return Json::array({range.min, range.max}); }
LiveRange RangeFromJson(const JsonReader& r, const std::string& key, const Json& v) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
    r.Fail(key, "expected [min, max] (two numbers)");
  }
  return {v[0].get<double>(), v[1].get<double>()};
}
}  // namespace

Json LiveBoundsToJson(const LiveBounds& b) {
  Json k = Json::array();
  for (int i = 0; i < b.terms; ++i) k.push_back(RangeToJson(b.stiffness[i]));
  return Json{{"stiffness_poly", k}, {"damping", RangeToJson(b.damping)}};
}

LiveBounds LiveBoundsFromJson(const JsonReader& r) {
  r.RequireKnownKeys({"stiffness_poly", "damping"});
  LiveBounds b;
  if (!r.Has("stiffness_poly") || !r.Raw().at("stiffness_poly").is_array()) {
    r.Fail("stiffness_poly", "expected an array of [min, max] per coefficient");
  }
  const Json& k = r.Raw().at("stiffness_poly");
  if (k.empty() || k.size() > size_t(VirtualLaw::kMaxTerms)) {
    r.Fail("stiffness_poly", "expected 1 to 8 [min, max] ranges");
  }
  b.terms = int(k.size());
  for (int i = 0; i < b.terms; ++i) {
    b.stiffness[i] = RangeFromJson(r, "stiffness_poly[" + std::to_string(i) + "]", k[size_t(i)]);
  }
  if (!r.Has("damping")) r.Fail("damping", "missing");
  b.damping = RangeFromJson(r, "damping", r.Raw().at("damping"));
  const std::string problem = b.Validate();
  if (!problem.empty())
    r.Fail(problem.substr(0, problem.find(':')), problem.substr(problem.find(':') + 2));
  return b;
}

std::string FrictionCompensation::Validate() const {
  const FrictionModel& m = model;
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(m.coulomb) || m.coulomb < 0) return "coulomb: expected a level >= 0";
  if (!finite(m.breakaway) || m.breakaway < m.coulomb)
    return "breakaway: expected a level >= the Coulomb level";
  if (!finite(m.stribeck_velocity) || !(m.stribeck_velocity > 0))
    return "stribeck_velocity: expected a velocity > 0";
  if (!finite(m.smoothing_velocity) || !(m.smoothing_velocity > 0))
    return "smoothing_velocity: expected a velocity > 0";
  if (m.viscous != 0) return "viscous: the feedforward carries dry friction only (expected 0)";
  if (!finite(volts_per_unit) || !(volts_per_unit != 0))
    return "volts_per_unit: expected a finite non-zero gain (1 / the drive's DC gain)";
  if (!finite(max_voltage_v) || max_voltage_v < 0) return "max_voltage_v: expected >= 0 V";
  return "";
}

Json FrictionCompensationToJson(const FrictionCompensation& f) {
  return Json{{"coulomb", f.model.coulomb},
              {"breakaway", f.model.breakaway},
              {"stribeck_velocity", f.model.stribeck_velocity},
              {"smoothing_velocity", f.model.smoothing_velocity},
              {"volts_per_unit", f.volts_per_unit},
              {"max_voltage_v", f.max_voltage_v},
              {"source", f.source},
              {"source_hash", f.source_hash}};
}

FrictionCompensation FrictionCompensationFromJson(const JsonReader& r) {
  r.RequireKnownKeys({"coulomb", "breakaway", "stribeck_velocity", "smoothing_velocity",
                      "volts_per_unit", "max_voltage_v", "source", "source_hash"});
  FrictionCompensation f;
  f.model.coulomb = r.GetDouble("coulomb");
  f.model.breakaway = r.GetDouble("breakaway");
  f.model.stribeck_velocity = r.GetDouble("stribeck_velocity");
  f.model.smoothing_velocity = r.GetDouble("smoothing_velocity");
  f.volts_per_unit = r.GetDouble("volts_per_unit");
  f.max_voltage_v = r.GetDouble("max_voltage_v");
  f.source = r.GetString("source");
  f.source_hash = r.GetString("source_hash");
  const std::string problem = f.Validate();
  if (!problem.empty()) {
    r.Fail(problem.substr(0, problem.find(':')), problem.substr(problem.find(':') + 2));
  }
  if (f.max_voltage_v > f.model.breakaway * std::abs(f.volts_per_unit) * (1 + 1e-12)) {
    r.Fail("max_voltage_v", "expected at most breakaway * |volts_per_unit|");
  }
  return f;
}

}  // namespace vsds::config
