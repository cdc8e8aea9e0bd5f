// vsds flutter: linear flutter and divergence boundaries of a scenario (src/analysis/flutter.h).
#include <cstdio>
#include <memory>
#include <string>

#include "analysis/flutter.h"
#include "apps/vsds/commands.h"
#include "common/error.h"
#include "sim/scenario.h"

namespace vsds::cli {
namespace {

struct FlutterArgs {
  std::string scenario;
  bool json = false;
  std::string vg_path;
  analysis::FlutterOptions options;
};

void AddFlutter(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<FlutterArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--scenario", args->scenario, "Scenario file (vsds.scenario/1)")->required();
  sub->add_flag("--json", args->json,
                "Print {\"flutter_speed_mps\", \"flutter_frequency_hz\", \"divergence_speed_mps\"}");
  sub->add_option("--vg", args->vg_path, "Write the V-g / V-f sweep (eigenvalues vs speed) as CSV");
  sub->add_option("--speed-min", args->options.speed_min_mps, "Sweep start, m/s")
      ->capture_default_str();
  sub->add_option("--speed-max", args->options.speed_max_mps, "Sweep end, m/s")
      ->capture_default_str();
  sub->add_option("--points", args->options.sweep_points, "Coarse sweep points before bisection")
      ->capture_default_str();
  sub->callback([args]() {
    std::string why;
    if (!args->options.IsValid(&why)) throw InputError("vsds flutter: " + why);
    const sim::Scenario scenario = sim::LoadScenario(args->scenario);
    const analysis::FlutterResult r = analysis::FindFlutterBoundary(scenario, args->options);
    if (!args->vg_path.empty()) analysis::WriteVgCsv(args->vg_path, r);
    if (args->json) {
      std::printf("%s\n", r.ToJson().c_str());
      return;
    }
    std::printf("scenario %s (%s): airspeed %.4g m/s\n", scenario.name.c_str(),
                args->scenario.c_str(), scenario.airspeed_mps);
    std::printf("%s\n", r.BriefReport().c_str());
    if (r.found) {
      const double margin = scenario.airspeed_mps / r.flutter_speed_mps - 1.0;
      std::printf("scenario airspeed is %.2f %% %s the flutter boundary\n", 100.0 * std::abs(margin),
                  margin >= 0.0 ? "above" : "below");
    }
    if (!args->vg_path.empty()) {
      std::printf("V-g/V-f data: %s (%zu speeds)\n", args->vg_path.c_str(), r.vg.size());
    }
  });
}

const CommandRegistration kRegistration{"flutter", &AddFlutter};

}  // namespace
}  // namespace vsds::cli
