#include "synthesis/friction.h"

#include <cmath>
#include <sstream>

#include "common/error.h"
#include "common/hash.h"
#include "common/linear_systems.h"

namespace vsds::synthesis {

namespace {

constexpr const char* kFormat = "vsds.friction/1";

Json DofToJson(const DofFrictionEstimate& d) {
  const FrictionModel& f = d.friction;
  return Json{{"viscous", f.viscous},
              {"viscous_std", d.viscous_std},
              {"coulomb", f.coulomb},
              {"coulomb_std", d.coulomb_std},
              {"breakaway", f.breakaway},
              {"breakaway_std", d.breakaway_std},
              {"stribeck_velocity", f.stribeck_velocity},
              {"fit_smoothing_velocity", f.smoothing_velocity},
              {"stribeck_resolved", d.stribeck_resolved},
              {"inertia", d.inertia},
              {"inertia_std", d.inertia_std},
              {"bias", d.bias},
              {"observer_velocity_error_rms", d.observer_velocity_error_rms},
              {"feedforward_smoothing_velocity", d.feedforward_smoothing_velocity},
              {"residual_rms", d.residual_rms},
              {"velocity_rms", d.velocity_rms},
              {"samples", d.samples}};
}

DofFrictionEstimate DofFromJson(const JsonReader& r, const std::string& name) {
  r.RequireKnownKeys({"viscous", "viscous_std", "coulomb", "coulomb_std", "breakaway",
                      "breakaway_std", "stribeck_velocity", "fit_smoothing_velocity",
                      "stribeck_resolved", "inertia", "inertia_std", "bias",
                      "observer_velocity_error_rms", "feedforward_smoothing_velocity",
                      "residual_rms", "velocity_rms", "samples"});
  DofFrictionEstimate d;
  d.dof = name;
  FrictionModel& f = d.friction;
  f.viscous = r.GetDouble("viscous");
  d.viscous_std = r.GetDouble("viscous_std");
  f.coulomb = r.GetDouble("coulomb");
  if (!(f.coulomb >= 0)) r.Fail("coulomb", "expected a level >= 0");
  d.coulomb_std = r.GetDouble("coulomb_std");
  f.breakaway = r.GetDouble("breakaway");
  if (!(f.breakaway >= f.coulomb)) r.Fail("breakaway", "expected a level >= coulomb");
  d.breakaway_std = r.GetDouble("breakaway_std");
  f.stribeck_velocity = r.GetPositiveDouble("stribeck_velocity");
  f.smoothing_velocity = r.GetPositiveDouble("fit_smoothing_velocity");
  d.stribeck_resolved = r.GetBool("stribeck_resolved", false);
  d.inertia = r.GetDouble("inertia");
  d.inertia_std = r.GetDouble("inertia_std");
  d.bias = r.GetDouble("bias");
  d.observer_velocity_error_rms = r.GetDouble("observer_velocity_error_rms");
  d.feedforward_smoothing_velocity = r.GetPositiveDouble("feedforward_smoothing_velocity");
  d.residual_rms = r.GetDouble("residual_rms");
  d.velocity_rms = r.GetDouble("velocity_rms");
  d.samples = static_cast<size_t>(r.GetInt("samples"));
  return d;
}

}  // namespace

std::string FrictionEstimate::BriefReport() const {
  std::ostringstream s;
  s << "friction estimate from " << logs.size() << " log(s) (" << method << ")";
  for (const DofFrictionEstimate& d : dofs) {
    const FrictionModel& f = d.friction;
    s << "\n  " << d.dof << ": coulomb " << f.coulomb << " +- " << d.coulomb_std << ", breakaway "
      << f.breakaway << " +- " << d.breakaway_std << ", stribeck velocity " << f.stribeck_velocity
      << (d.stribeck_resolved ? "" : " (Stribeck peak not resolved: breakaway = coulomb)")
      << ", viscous " << f.viscous << " +- " << d.viscous_std << ", inertia " << d.inertia << " +- "
      << d.inertia_std << ", bias " << d.bias << "; residual RMS " << d.residual_rms << " over "
      << d.samples << " samples (velocity RMS " << d.velocity_rms
      << "); observer velocity error RMS " << d.observer_velocity_error_rms
      << " -> feedforward smoothing velocity " << d.feedforward_smoothing_velocity;
  }
  return s.str();
}

Json FrictionEstimateToJson(const FrictionEstimate& e) {
  Json models = Json::object();
  for (const auto& [dof, path] : e.model_paths) {
    models[dof] =
        Json{{"path", path}, {"hash", e.model_hashes.count(dof) ? e.model_hashes.at(dof) : ""}};
  }
  Json dofs = Json::object();
  for (const DofFrictionEstimate& d : e.dofs) dofs[d.dof] = DofToJson(d);
  Json j{{"format", kFormat},
         {"logs", e.logs},
         {"models", models},
         {"method", e.method},
         {"dofs", dofs}};
  j["content_hash"] = JsonContentHash(j, "content_hash");
  return j;
}

void SaveFrictionEstimate(const std::string& path, const FrictionEstimate& e) {
  if (e.dofs.empty()) throw InputError(path + ": friction estimate has no DOF");
  WriteJsonFileAtomically(path, FrictionEstimateToJson(e));
}

FrictionEstimate LoadFrictionEstimate(const std::string& path) {
  Json j;
  const JsonReader r = JsonReader::FromFile(path, &j);
  r.RequireFormat("vsds.friction", {1});
  r.RequireKnownKeys({"format", "logs", "models", "method", "dofs", "content_hash"});
  FrictionEstimate e;
  e.source_path = path;
  e.content_hash = r.GetString("content_hash");
  if (JsonContentHash(j, "content_hash") != e.content_hash) {
    r.Fail("content_hash", "does not match the content: the file was modified after vsds friction");
  }
  e.method = r.GetString("method");
  if (!j.at("logs").is_array()) r.Fail("logs", "expected an array of log paths");
  for (const Json& l : j.at("logs")) {
    if (!l.is_string()) r.Fail("logs", "expected an array of log paths");
    e.logs.push_back(l.get<std::string>());
  }
  const JsonReader models = r.Child("models");
  for (const std::string& dof : models.Keys()) {
    e.model_paths[dof] = models.Child(dof).GetString("path");
    e.model_hashes[dof] = models.Child(dof).GetString("hash");
  }
  const JsonReader dofs = r.Child("dofs");
  for (const std::string& dof : dofs.Keys()) {
    if (dof != "plunge" && dof != "pitch") {
      dofs.Fail(dof, "unknown DOF (expected \"plunge\" or \"pitch\")");
    }
    e.dofs.push_back(DofFromJson(dofs.Child(dof), dof));
  }
  if (e.dofs.empty()) r.Fail("dofs", "expected at least one DOF");
  return e;
}

config::FrictionCompensation DesignFrictionCompensation(
    const DofFrictionEstimate& e, const StateSpaceModel& drive_model, const Limits& limits,
    const std::string& source, const std::string& source_hash, const std::string& where) {
  const Eigen::MatrixXd g = DcGain(drive_model);
  const double gain = g.size() == 1 ? g(0, 0) : NAN;
  if (!std::isfinite(gain) || gain == 0.0) {
    throw InputError(where +
                     ": the drive model's DC gain is not finite and non-zero: no "
                     "friction feedforward can go through it");
  }
  config::FrictionCompensation c;
  c.model.coulomb = e.friction.coulomb;
  c.model.breakaway = e.friction.breakaway;
  c.model.stribeck_velocity = e.friction.stribeck_velocity;
  c.model.smoothing_velocity = e.feedforward_smoothing_velocity;
  c.model.viscous = 0.0;
  c.volts_per_unit = 1.0 / gain;
  c.max_voltage_v = c.model.breakaway / std::abs(gain);
  c.source = source;
  c.source_hash = source_hash;
  const std::string problem = c.Validate();
  if (!problem.empty()) throw InputError(where + "." + problem);
  if (c.max_voltage_v > kMaxFeedforwardShare * limits.voltage_max_v) {
    std::ostringstream m;
    m << where << ": the estimated breakaway friction " << c.model.breakaway << " needs "
      << c.max_voltage_v << " V of feedforward, more than " << 100 * kMaxFeedforwardShare
      << " % of the " << limits.voltage_max_v
      << " V limit: check the estimate (vsds friction) or the rig";
    throw InputError(m.str());
  }
  return c;
}

}  // namespace vsds::synthesis
