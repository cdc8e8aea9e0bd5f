#include "synthesis/design.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <utility>

#include "common/concepts_json.h"
#include "common/error.h"
#include "common/read_file.h"
#include "common/state_space_json.h"
#include "common/version.h"
#include "observer/meso_file.h"

namespace vsds::synthesis {

namespace {

// Weight: scalar s ⇒ s·I, or a full k×k matrix; must be symmetric (checked by the Riccati step).
Eigen::MatrixXd Weight(const JsonReader& r, const std::string& key, int k) {
  return r.GetScalarOrSquareMatrix(key, k);
}

}  // namespace

namespace {

// The "lqi", "kalman" and "uie" blocks of a DOF, sized for its model.
DofWeights ReadWeights(const JsonReader& dr, const StateSpaceModel& model) {
  const int n = model.num_states(), m = model.num_inputs(), p = model.num_outputs();
  const JsonReader lqi = dr.Child("lqi"), kal = dr.Child("kalman"), uie = dr.Child("uie");
  DofWeights w;
  w.lqi_output_weight = Weight(lqi, "output_weight", p);
  w.lqi_integral_weight = Weight(lqi, "integral_weight", p);
  w.lqi_input_weight = Weight(lqi, "input_weight", m);
  w.kalman_process_noise = Weight(kal, "process_noise", n);
  w.kalman_measurement_noise = Weight(kal, "measurement_noise", p);
  w.uie_state_weight = Weight(uie, "state_weight", n);
  w.uie_output_weight = Weight(uie, "output_weight", p);
  w.filter_time_constant_s = uie.GetPositiveDouble("filter_time_constant_s");
  return w;
}

// One "dofs.<name>" entry: its model (relative to the design file), weights, limits and law.
DesignDof ReadDof(const JsonReader& dofs, const std::string& name, const std::string& path) {
  if (name != "plunge" && name != "pitch")
    dofs.Fail(name, "unknown DOF (expected \"plunge\" or \"pitch\")");
  const JsonReader dr = dofs.Child(name);
  DesignDof dd;
  dd.name = name;
  dd.model_path = ResolveRelativeTo(path, dr.GetString("model"));
  try {
    dd.model = LoadModel(dd.model_path);
  } catch (const InputError& e) {
    throw InputError(dr.Where("model") + ": " + e.what());
  }
  dd.weights = ReadWeights(dr, dd.model);
  // One set of defaults (common/limits.h, data/designs/README.md) for any key a design omits.
  const Limits defaults = DefaultLimits(name);
  dd.limits = dr.Has("limits") ? ReadLimits(dr.Child("limits"), &defaults) : defaults;
  if (dr.Has("virtual")) dd.law = ReadVirtualLaw(dr.Child("virtual"));
  if (dr.Has("disturbance_rejection")) {
    dd.rejection = ReadRejectionDesign(dr.Child("disturbance_rejection"));
  }
  dd.live_bounds = dr.Has("live_bounds") ? config::LiveBoundsFromJson(dr.Child("live_bounds"))
                                         : DefaultLiveBounds(dd.limits);
  return dd;
}

// The "meso" block: literal p1, p2, p3 or {"file": MESO.json} tuned at the design's rate.
void ReadMeso(const JsonReader& r, const std::string& path, Design* d) {
  const JsonReader meso = r.Child("meso");
  if (!meso.Has("file")) {
    d->meso = ReadMesoGains(meso);
    return;
  }
  const std::string mp = ResolveRelativeTo(path, meso.GetString("file"));
  observer::MesoFile f;
  try {
    f = observer::ReadMesoFile(mp);
  } catch (const InputError& e) {
    throw InputError(meso.Where("file") + ": " + e.what());
  }
  if (std::abs(f.rate_hz - d->rate_hz) > 1e-9 * d->rate_hz) {
    meso.Fail("file", "the MESO file " + mp + " was tuned at rate_hz " + std::to_string(f.rate_hz) +
                          ", the design runs at " + std::to_string(d->rate_hz) +
                          ": re-tune with vsds meso tune --rate-hz");
  }
  d->meso = f.params;
  d->meso_source = mp;
  d->meso_file_rate_hz = f.rate_hz;
  d->meso_metrics = f.metrics;
}

}  // namespace

Design LoadDesign(const std::string& path) {
  Design d;
  d.path = path;
  const JsonReader r = JsonReader::FromFile(path, &d.raw);
  r.RequireFormat("vsds.design", {1});
  d.rate_hz = r.GetPositiveDouble("rate_hz");
  const std::string method = r.GetString("discretization", config::ToString(d.method));
  if (!config::StringToDiscretization(method, &d.method)) {
    r.Fail("discretization", config::UnknownDiscretizationMessage(method));
  }
  d.model_delay_includes_computation_delay =
      r.GetBool("model_delay_includes_computation_delay", false);
  const JsonReader dofs = r.Child("dofs");
  for (const std::string& name : dofs.Keys()) d.dofs.push_back(ReadDof(dofs, name, path));
  if (d.dofs.empty()) r.Fail("dofs", "expected at least one DOF");
  ReadMeso(r, path, &d);
  d.encoder_interpolation = config::ReadEncoderInterpolation(r);
  d.velocity_gain_correction_hz = config::ReadVelocityGainCorrection(r, d.rate_hz);
  if (r.Has("disturbance_rejection")) {
    d.rejection = ReadRejectionDesign(r.Child("disturbance_rejection"));
  }
  if (r.Has("friction_compensation")) {
    const JsonReader fr = r.Child("friction_compensation");
    fr.RequireKnownKeys({"file"});
    const std::string fp = ResolveRelativeTo(path, fr.GetString("file"));
    try {
      d.friction = LoadFrictionEstimate(fp);
    } catch (const InputError& e) {
      throw InputError(fr.Where("file") + ": " + e.what());
    }
  }
  if (r.Has("restrain")) {
    d.restrain = ReadRestrainDesign(r.Child("restrain"), path);
  } else {
    const Json no_wind = {{"airspeed_max_mps", 0.0}};
    d.restrain = ReadRestrainDesign(JsonReader(no_wind, path, "restrain"), path);
  }
  return d;
}

void OverrideRate(Design* d, double rate_hz) {
  if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) {
    throw InputError("synthesize: --rate-hz must be a positive number");
  }
  if (d->meso_file_rate_hz > 0.0 && std::abs(d->meso_file_rate_hz - rate_hz) > 1e-9 * rate_hz) {
    throw InputError("synthesize: --rate-hz " + std::to_string(rate_hz) +
                     " differs from the rate_hz " + std::to_string(d->meso_file_rate_hz) +
                     " the MESO file " + d->meso_source +
                     " was tuned at: re-tune with vsds meso tune --rate-hz");
  }
  d->rate_hz = rate_hz;
}

StateSpaceModel DesignPlant(const Design& design, const DesignDof& dd, double rate_hz) {
  StateSpaceModel plant = dd.model;
  if (!design.model_delay_includes_computation_delay || !(plant.input_delay_s > 0.0)) return plant;
  const double period_s = 1.0 / rate_hz;
  const double extra_s = plant.input_delay_s - period_s;
  if (extra_s < -0.5 * period_s) {
    throw InputError(design.path + ": model_delay_includes_computation_delay: model '" +
                     dd.model_path + "' has input_delay_s " + std::to_string(plant.input_delay_s) +
                     " s, less than half of the " + std::to_string(period_s) +
                     " s computation delay it is said to include");
  }
  plant.input_delay_s = extra_s > 0.0 ? extra_s : 0.0;
  return plant;
}

namespace {

// The DOF's entry of the controller config from its design and synthesis summary.
config::DofConfig DofConfigFrom(const Design& design, const DesignDof& dd,
                                const DofSynthesisSummary& s) {
  config::DofConfig dof;
  dof.name = dd.name;
  dof.continuous = s.continuous;
  dof.discrete = s.discrete;
  dof.discretization_method = s.method;
  dof.model_path = dd.model_path;
  dof.model_hash = ModelHash(dd.model);
  dof.limits = dd.limits;
  dof.law = dd.law;
  dof.live_bounds = dd.live_bounds;
  if (design.friction) {
    for (const DofFrictionEstimate& e : design.friction->dofs) {
      if (e.dof != dd.name) continue;
      dof.friction_compensation = DesignFrictionCompensation(
          e, dd.model, dd.limits, design.friction->source_path, design.friction->content_hash,
          design.path + ": friction_compensation (" + design.friction->source_path + "), " +
              dd.name);
    }
  }
  // Replaced by SetRestrain for a two-DOF design; a one-DOF config holds no airfoil.
  dof.restrain = VirtualLaw::FromCoefficients({0.0}, 0.0, "restrain");
  dof.closed_loop_poles = ClosedLoopPolesToJson(s);
  dof.spectral_radius = s.spectral_radius;
  dof.stability_margin = s.stability_margin;
  return dof;
}

// The MESO parameters, continuous and as the runtime executes them at rate_hz (its own
// discretization).
void SetMeso(const Design& design, config::ControllerConfig* c) {
  c->meso = design.meso;
  c->meso_discrete = observer::DiscreteMesoToJson(design.meso, design.rate_hz);
  c->meso_discrete["source"] = design.meso_source;
}

// The restrain laws (restrain.h), designed and checked on the design's airfoil.
void SetRestrain(const Design& design, SynthesisResult* res) {
  config::ControllerConfig* c = &res->config;
  std::vector<RestrainDof> dofs;
  for (const DesignDof& dd : design.dofs) {
    dofs.push_back({dd.name, dd.limits, dd.model, DesignPlant(design, dd, design.rate_hz),
                    c->dofs.at(dd.name).discrete});
  }
  if (dofs.size() != 2) return;  // a one-DOF config drives no airfoil: the runtime refuses it
  const RestrainResult r = DesignRestrain(
      design.restrain, dofs, {design.meso, design.rate_hz, design.velocity_gain_correction_hz});
  c->dofs.at("plunge").restrain = r.law[0];
  c->dofs.at("pitch").restrain = r.law[1];
  c->restrain = r.check;
  res->restrain_report = r.BriefReport();
}

}  // namespace

SynthesisResult Synthesize(const Design& design, SynthesisOptions o) {
  const auto t0 = std::chrono::steady_clock::now();
  o.rate_hz = design.rate_hz;
  o.method = design.method;
  SynthesisResult res;
  res.generator = std::string("vsds ") + kVersion + " synthesize";
  res.design_path = design.path;
  res.design_content = design.raw;
  res.meso_source = design.meso_source;
  res.meso_metrics = design.meso_metrics;
  res.config.rate_hz = design.rate_hz;
  for (const DesignDof& dd : design.dofs) {
    RejectionResult r =
        SynthesizeDofForRejection(dd.name, DesignPlant(design, dd, o.rate_hz), dd.weights,
                                  dd.rejection.enabled ? dd.rejection : design.rejection, o);
    res.config.dofs[dd.name] = DofConfigFrom(design, dd, r.summary);
    res.dofs.push_back(std::move(r.summary));
  }
  SetMeso(design, &res.config);
  res.config.encoder_interpolation = design.encoder_interpolation;
  res.config.velocity_gain_correction_hz = design.velocity_gain_correction_hz;
  SetRestrain(design, &res);
  res.config.raw = SynthesisReportToJson(res);
  res.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace vsds::synthesis
