// vsds sweep: an airspeed campaign on one rig, the ideal springs beside a simulated one
// (src/campaign/sweep.h; format vsds.sweep/1 in src/campaign/README.md).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "bundle/backends.h"
#include "campaign/sweep.h"
#include "common/error.h"

namespace vsds::cli {
namespace {

struct SweepArgs {
  campaign::SweepOptions options;
  std::string airspeeds;
  bool no_ideal = false, no_bisect = false;
};

void AddSweep(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<SweepArgs>();
  campaign::SweepOptions& o = args->options;
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--config", o.config_path, "Controller config (vsds.controller/1)")->required();
  sub->add_option("--scenario", o.scenario_path,
                  "Scenario (vsds.scenario/1); its airspeed is replaced by each of --airspeeds")
      ->required();
  sub->add_option("--airspeeds", args->airspeeds,
                  "START:STEP:STOP (e.g. 12:0.5:16, inclusive) or a list 13,14.5,15, m/s")
      ->required();
  sub->add_option("--rig", o.rig, "Rig backend:\n" + bundle::RunBackends().HelpText())
      ->check(CLI::Validator([](std::string& spec) { return bundle::RunBackends().Check(spec); },
                             bundle::RunBackends().UsageList(), "RIG"))
      ->capture_default_str();
  sub->add_option("--rig-params", o.rig_params_path, "Simulated rig parameters (vsds.rig/1)");
  sub->add_option_function<std::string>(
         "--controller",
         [args](const std::string& n) {
           control::StringToControllerKind(n, &args->options.controller);
         },
         "uie-lqg | lqg")
      ->check(CLI::IsMember(control::ControllerKindNames()))
      ->default_str(control::ToString(o.controller));
  sub->add_option("--duration", o.duration_s, "Running time of each run, s")->capture_default_str();
  AddSeedOption(sub, &o.seed,
                "Rig noise seed of the grid and bisection runs (the taps' and onset seeds' "
                "derive from it)");
  sub->add_option("--taps", o.taps,
                  "Free-decay taps per airspeed below flutter, each with its own seed (1 = the "
                  "grid run alone)")
      ->capture_default_str();
  sub->add_option("--tap-counts", o.tap_counts,
                  "The tap: the scenario's initial state scaled so that its largest displacement "
                  "is this many encoder counts of the rig (0 = as written)")
      ->capture_default_str();
  sub->add_option("--tap-duration", o.tap_duration_s,
                  "Running time of the extra taps and the record every tap is fitted over, s (at "
                  "most --duration)")
      ->capture_default_str();
  sub->add_option("--jobs", o.jobs, "Parallel runs (0 = one per core)")->capture_default_str();
  sub->add_flag("--no-ideal", args->no_ideal, "Do not run the ideal springs beside --rig sim");
  sub->add_flag("--no-bisect", args->no_bisect, "Grid only: no bisection of the onset speed");
  sub->add_option("--onset-seeds", o.onset_seeds,
                  "Onset bisections per seeded rig, each with its own seed (the first: --seed); "
                  "their mean and standard error beside the first's (the ideal springs: one)")
      ->capture_default_str();
  sub->add_option("--bisection-tolerance", o.bisection_relative_tolerance,
                  "Relative bracket width at which the onset bisection stops")
      ->capture_default_str();
  sub->add_option("--fit-window", o.modal.window_s, "Free-decay window of the modal fit, s")
      ->capture_default_str();
  sub->add_option("--fit-rate", o.modal.fit_rate_hz, "Sample rate of the modal fit, Hz")
      ->capture_default_str();
  sub->add_option("--out", o.out_dir, "Output folder: sweep.json, sweep.csv, scenarios/")
      ->required();
  sub->callback([args]() {
    campaign::SweepOptions& so = args->options;
    so.airspeeds = campaign::ParseAirspeeds(args->airspeeds, "vsds sweep: --airspeeds");
    if (args->no_ideal) so.with_ideal = false;
    so.bisect = !args->no_bisect;
    const campaign::SweepResult r = campaign::RunSweep(
        so, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    std::printf("%s\nwrote %s/sweep.json and %s/sweep.csv\n", r.BriefReport().c_str(),
                so.out_dir.c_str(), so.out_dir.c_str());
  });
}

const CommandRegistration kRegistration{"sweep", &AddSweep};

}  // namespace
}  // namespace vsds::cli
