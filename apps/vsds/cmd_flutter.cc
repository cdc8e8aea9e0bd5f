// vsds flutter: linear flutter and divergence boundaries of a scenario (src/analysis/flutter.h).
#include <cstdio>
#include <memory>
#include <string>

#include "analysis/flutter.h"
#include "analysis/lco.h"
#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/json_io.h"
#include "sim/rig.h"
#include "sim/scenario.h"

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
};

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
                  "Rig parameters for --uncompensated (default data/rig/default.json)");
  sub->callback([args]() {
    std::string why;
    if (!args->options.IsValid(&why)) throw InputError("vsds flutter: " + why);
    if (args->simulate_s < 0.0 || args->simulate_s > 3600.0) {
      throw InputError("vsds flutter: --simulate: expected a duration in [0, 3600] s");
    }
    if (!(args->sim_rate_hz >= 10.0 && args->sim_rate_hz <= 1e6)) {
      throw InputError("vsds flutter: --sim-rate: expected 10..1e6 Hz");
    }
    if (!args->trajectory_path.empty() && args->simulate_s <= 0.0) {
      throw InputError("vsds flutter: --trajectory needs --simulate S");
    }
    const sim::Scenario scenario = sim::LoadScenario(args->scenario);
    sim::RigParameters rig;
    if (args->uncompensated) {
      rig = args->rig_params.empty() ? sim::DefaultRigParameters()
                                     : sim::LoadRigParameters(args->rig_params);
      args->options.added_mass << rig.plunge.moving_inertia, rig.pitch.moving_inertia;
    }
    const analysis::FlutterResult r = analysis::FindFlutterBoundary(scenario, args->options);
    if (!args->vg_path.empty()) analysis::WriteVgCsv(args->vg_path, r);
    analysis::LcoMetrics lco;
    if (args->simulate_s > 0.0) {
      const sim::Trajectory tr =
          args->uncompensated
              ? sim::SimulateUncompensatedRig(scenario, rig, args->simulate_s, args->sim_rate_hz)
              : sim::SimulateIdealSprings(scenario, args->simulate_s, args->sim_rate_hz);
      lco = analysis::MeasureLco(tr.t, tr.h, tr.alpha);
      if (!args->trajectory_path.empty()) {
        sim::WriteTrajectoryCsv(
            args->trajectory_path, tr,
            std::string(args->uncompensated ? "uncompensated rig" : "ideal springs") +
                ", scenario " + args->scenario);
      }
    }
    if (args->json) {
      Json j = Json::parse(r.ToJson());
      j["rig_inertia_felt"] = args->uncompensated;
      if (args->simulate_s > 0.0) {
        j["simulation"] = {{"duration_s", args->simulate_s},
                           {"springs", args->uncompensated ? "uncompensated rig" : "ideal"},
                           {"lco", lco.lco},
                           {"h_amplitude_m", lco.h_amplitude_m},
                           {"alpha_amplitude_rad", lco.alpha_amplitude_rad},
                           {"frequency_hz", lco.frequency_hz}};
      }
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    std::printf("scenario %s (%s): airspeed %.4g m/s\n", scenario.name.c_str(),
                args->scenario.c_str(), scenario.airspeed_mps);
    std::printf("%s\n", r.BriefReport().c_str());
    if (r.found) {
      const double margin = scenario.airspeed_mps / r.flutter_speed_mps - 1.0;
      std::printf("scenario airspeed is %.2f %% %s the flutter boundary\n",
                  100.0 * std::abs(margin), margin >= 0.0 ? "above" : "below");
    }
    if (args->uncompensated) {
      std::printf("(with the rig's moving inertia felt: +%.4g kg plunge, +%.4g kg m^2 pitch)\n",
                  args->options.added_mass(0), args->options.added_mass(1));
    }
    if (args->simulate_s > 0.0) {
      std::printf("%s, %.4g s at %.6g Hz: %s\n",
                  args->uncompensated ? "uncompensated rig" : "ideal springs", args->simulate_s,
                  args->sim_rate_hz, lco.BriefReport().c_str());
    }
    if (!args->vg_path.empty()) {
      std::printf("V-g/V-f data: %s (%zu speeds)\n", args->vg_path.c_str(), r.vg.size());
    }
  });
}

const CommandRegistration kRegistration{"flutter", &AddFlutter};

}  // namespace
}  // namespace vsds::cli
