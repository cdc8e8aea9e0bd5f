#include "synthesis/design.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "common/concepts_json.h"
#include "common/error.h"
#include "common/version.h"
#include "observer/meso_file.h"

namespace vsds::synthesis {

namespace {

std::string Resolve(const std::string& design_path, const std::string& p) {
  const std::filesystem::path fp(p);
  if (fp.is_absolute()) return p;
  return (std::filesystem::path(design_path).parent_path() / fp).lexically_normal().string();
}

// Weight: scalar s ⇒ s·I, or a full k×k matrix; must be symmetric (checked by the Riccati step).
Eigen::MatrixXd Weight(const JsonReader& r, const std::string& key, int k) {
  return r.GetScalarOrSquareMatrix(key, k);
}

}  // namespace

Design LoadDesign(const std::string& path) {
  Design d;
  d.path = path;
  const JsonReader r = JsonReader::FromFile(path, &d.raw);
  r.RequireFormat("vsds.design", {1});
  d.rate_hz = r.GetPositiveDouble("rate_hz");
  d.method = r.GetString("discretization", "dare");
  if (d.method != "dare" && d.method != "zoh" && d.method != "tustin") {
    r.Fail("discretization", "expected \"dare\", \"zoh\" or \"tustin\", got \"" + d.method + "\"");
  }
  d.model_delay_includes_computation_delay =
      r.GetBool("model_delay_includes_computation_delay", false);
  const JsonReader dofs = r.Child("dofs");
  for (const std::string& name : dofs.Keys()) {
    if (name != "plunge" && name != "pitch")
      dofs.Fail(name, "unknown DOF (expected \"plunge\" or \"pitch\")");
    const JsonReader dr = dofs.Child(name);
    DesignDof dd;
    dd.name = name;
    dd.model_path = Resolve(path, dr.GetString("model"));
    try {
      dd.model = LoadModel(dd.model_path);
    } catch (const InputError& e) {
      throw InputError(dr.Where("model") + ": " + e.what());
    }
    const int n = dd.model.num_states(), m = dd.model.num_inputs(), p = dd.model.num_outputs();
    const JsonReader lqi = dr.Child("lqi"), kal = dr.Child("kalman"), uie = dr.Child("uie");
    dd.weights.lqi_output_weight = Weight(lqi, "output_weight", p);
    dd.weights.lqi_integral_weight = Weight(lqi, "integral_weight", p);
    dd.weights.lqi_input_weight = Weight(lqi, "input_weight", m);
    dd.weights.kalman_process_noise = Weight(kal, "process_noise", n);
    dd.weights.kalman_measurement_noise = Weight(kal, "measurement_noise", p);
    dd.weights.uie_state_weight = Weight(uie, "state_weight", n);
    dd.weights.uie_output_weight = Weight(uie, "output_weight", p);
    dd.weights.filter_time_constant_s = uie.GetPositiveDouble("filter_time_constant_s");
    // One set of defaults (common/limits.h, data/designs/README.md) for any key a design omits.
    const Limits defaults = DefaultLimits(name);
    dd.limits = dr.Has("limits") ? ReadLimits(dr.Child("limits"), &defaults) : defaults;
    if (dr.Has("virtual")) dd.law = ReadVirtualLaw(dr.Child("virtual"));
    d.dofs.push_back(std::move(dd));
  }
  if (d.dofs.empty()) r.Fail("dofs", "expected at least one DOF");
  const JsonReader meso = r.Child("meso");
  if (meso.Has("file")) {
    const std::string mp = Resolve(path, meso.GetString("file"));
    observer::MesoFile f;
    try {
      f = observer::ReadMesoFile(mp);
    } catch (const InputError& e) {
      throw InputError(meso.Where("file") + ": " + e.what());
    }
    if (std::abs(f.rate_hz - d.rate_hz) > 1e-9 * d.rate_hz) {
      meso.Fail("file", "the MESO file " + mp + " was tuned at rate_hz " +
                            std::to_string(f.rate_hz) + ", the design runs at " +
                            std::to_string(d.rate_hz) + ": re-tune with vsds meso tune --rate-hz");
    }
    d.meso = f.params;
    d.meso_source = mp;
    d.meso_file_rate_hz = f.rate_hz;
    d.meso_metrics = f.metrics;
  } else {
    d.meso = ReadMesoGains(meso);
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

SynthesisResult Synthesize(const Design& design, SynthesisOptions o) {
  const auto t0 = std::chrono::steady_clock::now();
  o.rate_hz = design.rate_hz;
  o.method = design.method;
  SynthesisResult res;
  config::ControllerConfig& c = res.config;
  c.rate_hz = design.rate_hz;
  Json raw = Json::object();
  raw["generator"] = std::string("vsds ") + kVersion + " synthesize";
  raw["design"] = Json{{"path", design.path}, {"content", design.raw}};
  raw["dofs"] = Json::object();
  for (const DesignDof& dd : design.dofs) {
    StateSpaceModel plant = dd.model;
    if (design.model_delay_includes_computation_delay && plant.input_delay_s > 0.0) {
      // Identified from a log of this loop: one period of the delay is the computation delay the
      // design adds itself. Up to half a period shorter than that rounds to no extra delay (the
      // estimate of a pure one-sample delay scatters around it); shorter still means the model
      // was not identified that way.
      const double period_s = 1.0 / o.rate_hz;
      const double extra_s = plant.input_delay_s - period_s;
      if (extra_s < -0.5 * period_s) {
        throw InputError(design.path + ": model_delay_includes_computation_delay: model '" +
                         dd.model_path + "' has input_delay_s " +
                         std::to_string(plant.input_delay_s) + " s, less than half of the " +
                         std::to_string(period_s) + " s computation delay it is said to include");
      }
      plant.input_delay_s = extra_s > 0.0 ? extra_s : 0.0;
    }
    DofSynthesisSummary s = SynthesizeDof(dd.name, plant, dd.weights, o);
    config::DofConfig dof;
    dof.name = dd.name;
    dof.continuous = s.continuous;
    dof.discrete = s.discrete;
    dof.discretization_method = o.method;
    dof.model_path = dd.model_path;
    dof.model_hash = ModelHash(dd.model);
    dof.limits = dd.limits;
    dof.law = dd.law;
    dof.closed_loop_poles =
        Json{{"continuous", ComplexVectorToJson(s.continuous_loop.closed_loop_poles)},
             {"sampled", ComplexVectorToJson(s.sampled_loop.closed_loop_poles)},
             {"sampled_lqg", ComplexVectorToJson(s.sampled_lqg_loop.closed_loop_poles)}};
    dof.spectral_radius = s.spectral_radius;
    dof.stability_margin = s.stability_margin;
    auto loop_json = [](const LoopReport& l) {
      auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
      return Json{{"gain_margin_db", num(l.gain_margin_db)},
                  {"gain_margin_frequency_hz", num(l.gain_margin_frequency_hz)},
                  {"phase_margin_deg", num(l.phase_margin_deg)},
                  {"crossover_frequency_hz", num(l.crossover_frequency_hz)},
                  {"bandwidth_hz", num(l.bandwidth_hz)},
                  {"phase_lag_2hz_deg", num(l.phase_lag_2hz_deg)},
                  {"phase_lag_3hz_deg", num(l.phase_lag_3hz_deg)},
                  {"magnitude_2hz", num(l.magnitude_2hz)},
                  {"magnitude_3hz", num(l.magnitude_3hz)},
                  {"dc_gain", num(l.dc_gain)}};
    };
    raw["dofs"][dd.name]["report"] = Json{{"continuous", loop_json(s.continuous_loop)},
                                          {"sampled", loop_json(s.sampled_loop)},
                                          {"sampled_lqg", loop_json(s.sampled_lqg_loop)},
                                          {"decay_rate_per_s", s.decay_rate_per_s},
                                          {"riccati", s.riccati_reports}};
    c.dofs[dd.name] = dof;
    res.dofs.push_back(std::move(s));
  }
  c.meso = design.meso;
  // The observer exactly as the runtime executes it at rate_hz (its own discretization).
  c.meso_discrete = observer::DiscreteMesoToJson(design.meso, design.rate_hz);
  c.meso_discrete["source"] = design.meso_source;
  raw["meso"] = Json{{"source", design.meso_source}, {"metrics", design.meso_metrics}};
  c.raw = raw;
  res.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

std::string SynthesisResult::FullReport() const {
  std::ostringstream s;
  s.precision(6);
  s << "vsds synthesize: " << dofs.size() << " DOF(s) at " << config.rate_hz << " Hz ("
    << (dofs.empty() ? std::string("?") : dofs.front().method) << ")\n";
  for (const DofSynthesisSummary& d : dofs) s << d.FullReport();
  s << "  MESO: p1=" << config.meso.p1 << " p2=" << config.meso.p2 << " p3=" << config.meso.p3
    << " at " << config.rate_hz << " Hz\n";
  s << "  total " << time_s * 1e3 << " ms\n";
  return s.str();
}

}  // namespace vsds::synthesis
