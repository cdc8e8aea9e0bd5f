// vsds flutter: linear flutter and divergence boundaries of a scenario (src/analysis/flutter.h).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "analysis/flutter.h"
#include "analysis/lco.h"
#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/json_io.h"
#include "common/text.h"
#include "config/controller_config.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "synthesis/vsds_loop.h"

namespace vsds::cli {
namespace {

struct FlutterArgs {
  std::string scenario;
  bool json = false;
  std::string vg_path;
  analysis::FlutterOptions options;
  double simulate_s = 0.0;
  double sim_rate_hz = 1000.0;
  std::string trajectory_path;
  bool uncompensated = false;
  std::string rig_params;
  std::string vsds_config;  // --vsds: the linearized VSDS loop of this controller config
  bool lqg = false;
  std::vector<double> factors = {0.8, 0.9, 0.97};
};

// --vsds: the linearized sampled-data VSDS loop (synthesis/vsds_loop.h) of a controller config on
// the rig file's drives, beside the ideal springs: its onset and, at each factor of the ideal
// onset, the flutter mode's damping ratio and frequency.
Json VsdsLinear(const FlutterArgs& a, const sim::Scenario& s, const sim::RigParameters& rig,
                const analysis::FlutterResult& ideal) {
  const config::ControllerConfig cfg = config::LoadControllerConfig(a.vsds_config);
  VirtualLaw laws[2] = {s.plunge, s.pitch};
  const char* names[2] = {"plunge", "pitch"};
  for (int i = 0; i < 2; ++i) {
    const auto it = cfg.dofs.find(names[i]);
    if (it != cfg.dofs.end() && it->second.law) laws[i] = *it->second.law;  // as the run does
  }
  const synthesis::VsdsLoop loop = synthesis::VsdsLoopOnRig(cfg, rig, s, laws, !a.lqg);
  const synthesis::VsdsOnset o = synthesis::FindVsdsOnset(
      loop, a.options.speed_min_mps, a.options.speed_max_mps, a.options.sweep_points);
  Json j = {{"config", a.vsds_config},
            {"rig_parameters", rig.source_path},
            {"controller", a.lqg ? "lqg" : "uie-lqg"},
            {"rate_hz", cfg.rate_hz},
            {"onset_found", o.found},
            {"onset_speed_mps", o.found ? Json(o.speed_mps) : Json()},
            {"onset_frequency_hz", o.found ? Json(o.frequency_hz) : Json()},
            {"onset_aeroelastic", o.aeroelastic},
            {"onset_relative_to_ideal",
             o.found && ideal.found ? Json(o.speed_mps / ideal.flutter_speed_mps - 1) : Json()}};
  Json pts = Json::array();
  if (ideal.found) {
    for (double f : a.factors) {
      const double u = f * ideal.flutter_speed_mps;
      const synthesis::VsdsLoopPoint p = synthesis::AnalyzeVsdsLoop(loop, u);
      Json q = {{"factor", f}, {"airspeed_mps", u}, {"spectral_radius", p.spectral_radius}};
      if (p.flutter_mode >= 0) {
        const synthesis::VsdsMode& m = p.modes[p.flutter_mode];
        q["vsds"] = {{"damping_ratio", m.damping_ratio}, {"frequency_hz", m.frequency_hz}};
        q["ideal"] = {{"damping_ratio", -m.ideal.real() / std::abs(m.ideal)},
                      {"frequency_hz", std::abs(m.ideal.imag()) / (2 * M_PI)}};
      }
      pts.push_back(q);
    }
  }
  j["points"] = pts;
  return j;
}

// The flags' ranges beyond what FlutterOptions checks (InputError naming the flag).
void CheckFlutterArgs(const FlutterArgs& a) {
  std::string why;
  if (!a.options.IsValid(&why)) throw InputError("vsds flutter: " + why);
  if (a.simulate_s < 0.0 || a.simulate_s > 3600.0) {
    throw InputError("vsds flutter: --simulate: expected a duration in [0, 3600] s");
  }
  if (!(a.sim_rate_hz >= 10.0 && a.sim_rate_hz <= 1e6)) {
    throw InputError("vsds flutter: --sim-rate: expected 10..1e6 Hz");
  }
  if (!a.trajectory_path.empty() && a.simulate_s <= 0.0) {
    throw InputError("vsds flutter: --trajectory needs --simulate S");
  }
  for (double f : a.factors) {
    if (!(f > 0.0 && f <= 2.0)) {
      throw InputError("vsds flutter: --vsds-factors: expected factors in (0, 2]");
    }
  }
}

// Everything `vsds flutter` computes: the linear boundary, the --vsds loop, the --simulate LCO.
struct FlutterOutcome {
  sim::Scenario scenario;
  sim::RigParameters rig;
  analysis::FlutterResult boundary;
  Json vsds;  // null without --vsds
  analysis::LcoMetrics lco;
};

FlutterOutcome AnalyseFlutter(FlutterArgs& a) {
  FlutterOutcome out;
  out.scenario = sim::LoadScenario(a.scenario);
  if (a.uncompensated || !a.vsds_config.empty()) {
    out.rig =
        a.rig_params.empty() ? sim::DefaultRigParameters() : sim::LoadRigParameters(a.rig_params);
  }
  if (a.uncompensated) {
    a.options.added_mass << out.rig.plunge.moving_inertia, out.rig.pitch.moving_inertia;
  }
  out.boundary = analysis::FindFlutterBoundary(out.scenario, a.options);
  if (!a.vsds_config.empty()) out.vsds = VsdsLinear(a, out.scenario, out.rig, out.boundary);
  if (!a.vg_path.empty()) analysis::WriteVgCsv(a.vg_path, out.boundary);
  if (a.simulate_s > 0.0) {
    const sim::Trajectory tr =
        a.uncompensated
            ? sim::SimulateUncompensatedRig(out.scenario, out.rig, a.simulate_s, a.sim_rate_hz)
            : sim::SimulateIdealSprings(out.scenario, a.simulate_s, a.sim_rate_hz);
    out.lco = analysis::MeasureLco(tr.t, tr.h, tr.alpha);
    if (!a.trajectory_path.empty()) {
      sim::WriteTrajectoryCsv(a.trajectory_path, tr,
                              std::string(a.uncompensated ? "uncompensated rig" : "ideal springs") +
                                  ", scenario " + a.scenario);
    }
  }
  return out;
}

// --json: the boundary's JSON with the simulation and the VSDS loop.
void PrintFlutterJson(const FlutterArgs& a, const FlutterOutcome& out) {
  const analysis::FlutterResult& r = out.boundary;
  const analysis::LcoMetrics& lco = out.lco;
  const Json& vsds = out.vsds;
  Json j = Json::parse(r.ToJson());
  j["rig_inertia_felt"] = a.uncompensated;
  if (a.simulate_s > 0.0) {
    j["simulation"] = {{"duration_s", a.simulate_s},
                       {"springs", a.uncompensated ? "uncompensated rig" : "ideal"},
                       {"lco", lco.lco},
                       {"h_amplitude_m", lco.h_amplitude_m},
                       {"alpha_amplitude_rad", lco.alpha_amplitude_rad},
                       {"frequency_hz", lco.frequency_hz}};
  }
  if (!vsds.is_null()) j["vsds_linear"] = vsds;
  std::printf("%s\n", j.dump(2).c_str());
}

void PrintFlutterText(const FlutterArgs& a, const FlutterOutcome& out) {
  const sim::Scenario& scenario = out.scenario;
  const analysis::FlutterResult& r = out.boundary;
  const analysis::LcoMetrics& lco = out.lco;
  const Json& vsds = out.vsds;
  const sim::RigParameters& rig = out.rig;
  std::printf("scenario %s (%s): airspeed %.4g m/s\n", scenario.name.c_str(), a.scenario.c_str(),
              scenario.airspeed_mps);
  std::printf("%s\n", r.BriefReport().c_str());
  if (r.found) {
    const double margin = scenario.airspeed_mps / r.flutter_speed_mps - 1.0;
    std::printf("scenario airspeed is %s %% %s the flutter boundary\n",
                FormatNumber("%.2f", 100.0 * std::abs(margin)).c_str(),
                margin >= 0.0 ? "above" : "below");
  }
  if (a.uncompensated) {
    std::printf("(with the rig's moving inertia felt: +%.4g kg plunge, +%.4g kg m^2 pitch)\n",
                a.options.added_mass(0), a.options.added_mass(1));
  }
  if (a.simulate_s > 0.0) {
    std::printf("%s, %.4g s at %.6g Hz: %s\n",
                a.uncompensated ? "uncompensated rig" : "ideal springs", a.simulate_s,
                a.sim_rate_hz, lco.BriefReport().c_str());
  }
  if (!vsds.is_null()) {
    std::printf("linearized VSDS loop (%s, %s, rig %s):", a.vsds_config.c_str(),
                vsds["controller"].get<std::string>().c_str(), rig.source_path.c_str());
    if (vsds["onset_found"].get<bool>()) {
      std::printf(" onset %.6g m/s (%s %% of the ideal springs'), %.4g Hz%s\n",
                  vsds["onset_speed_mps"].get<double>(),
                  FormatNumber("%+.3f", vsds["onset_relative_to_ideal"].is_null()
                                            ? 0.0
                                            : 100 * vsds["onset_relative_to_ideal"].get<double>())
                      .c_str(),
                  vsds["onset_frequency_hz"].get<double>(),
                  vsds["onset_aeroelastic"].get<bool>() ? "" : " (not an aeroelastic mode)");
    } else {
      std::printf(" stable up to %.4g m/s\n", a.options.speed_max_mps);
    }
    for (const Json& q : vsds["points"]) {
      if (!q.contains("vsds")) continue;
      std::printf(
          "  %.3g x onset (%.4g m/s): flutter mode damping %s (ideal %s), %.5g Hz "
          "(ideal %.5g Hz)\n",
          q["factor"].get<double>(), q["airspeed_mps"].get<double>(),
          FormatNumber("%.5f", q["vsds"]["damping_ratio"].get<double>()).c_str(),
          FormatNumber("%.5f", q["ideal"]["damping_ratio"].get<double>()).c_str(),
          q["vsds"]["frequency_hz"].get<double>(), q["ideal"]["frequency_hz"].get<double>());
    }
  }
  if (!a.vg_path.empty()) {
    std::printf("V-g/V-f data: %s (%zu speeds)\n", a.vg_path.c_str(), r.vg.size());
  }
}

void AddFlutter(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<FlutterArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--scenario", args->scenario, "Scenario file (vsds.scenario/1)")->required();
  sub->add_flag(
      "--json", args->json,
      "Print {\"flutter_speed_mps\", \"flutter_frequency_hz\", \"divergence_speed_mps\"}");
  sub->add_option("--vg", args->vg_path, "Write the V-g / V-f sweep (eigenvalues vs speed) as CSV");
  sub->add_option("--speed-min", args->options.speed_min_mps, "Sweep start, m/s")
      ->capture_default_str();
  sub->add_option("--speed-max", args->options.speed_max_mps, "Sweep end, m/s")
      ->capture_default_str();
  sub->add_option("--points", args->options.sweep_points, "Coarse sweep points before bisection")
      ->capture_default_str();
  sub->add_option("--simulate", args->simulate_s,
                  "Also integrate the nonlinear airfoil on ideal springs for this many seconds "
                  "and report the limit cycle (last quarter)");
  sub->add_option("--sim-rate", args->sim_rate_hz, "RK4 rate of --simulate, Hz")
      ->capture_default_str();
  sub->add_option("--trajectory", args->trajectory_path, "Write the --simulate trajectory as CSV");
  sub->add_flag("--uncompensated", args->uncompensated,
                "Simulate (and find the boundary) with the rig's own inertia and friction felt "
                "by the airfoil, as a VSDS that does not compensate them");
  sub->add_option("--rig-params", args->rig_params,
                  "Rig parameters for --uncompensated and --vsds (default data/rig/default.json)");
  CLI::Option* vsds_opt = sub->add_option(
      "--vsds", args->vsds_config,
      "Also analyse the linearized sampled-data VSDS loop of this controller config "
      "(vsds.controller/1) on the rig's drives: its onset, and the flutter mode's damping and "
      "frequency beside the ideal springs' at --vsds-factors");
  sub->add_flag("--lqg", args->lqg, "With --vsds: the standard LQG (no UIE)")->needs(vsds_opt);
  sub->add_option("--vsds-factors", args->factors,
                  "With --vsds: airspeeds as factors of the ideal onset (default 0.8 0.9 0.97)")
      ->delimiter(',')
      ->needs(vsds_opt);
  sub->callback([args]() {
    CheckFlutterArgs(*args);
    const FlutterOutcome out = AnalyseFlutter(*args);
    if (args->json) {
      PrintFlutterJson(*args, out);
    } else {
      PrintFlutterText(*args, out);
    }
  });
}

const CommandRegistration kRegistration{"flutter", &AddFlutter};

}  // namespace
}  // namespace vsds::cli
