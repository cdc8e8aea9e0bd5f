// vsds demo: the whole workflow on the simulated rig, with the report.
#include <cstdio>
#include <iostream>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "demo/demo.h"

namespace vsds::cli {
namespace {

void AddDemoCommand(CLI::App& app, const char* name, const char* purpose) {
  auto opts = std::make_shared<demo::DemoOptions>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--out", opts->out_dir, "Output folder for every artifact and REPORT.md")
      ->capture_default_str();
  sub->add_option("--chirp-duration", opts->chirp_duration_s, "Seconds per chirp experiment")
      ->capture_default_str();
  sub->add_option("--run-duration", opts->run_duration_s,
                  "Seconds per closed-loop run (the LCO metrics use the last quarter)")
      ->capture_default_str();
  sub->add_option("--realtime-duration", opts->realtime_run_s,
                  "Seconds of the extra real-time run for the timing figures (0: skip it)")
      ->capture_default_str();
  sub->add_option("--rate-hz", opts->rate_hz, "Loop rate")->capture_default_str();
  AddSeedOption(sub, &opts->seed, "Rig noise seed");
  sub->add_option("--meso-evaluations", opts->meso_global_evaluations,
                  "Global NLopt evaluations of the MESO tuning")
      ->capture_default_str();
  sub->add_flag("!--no-figures", opts->make_figures, "Skip the matplotlib figures");
  sub->add_option("--python", opts->python, "Python with matplotlib for the figures")
      ->capture_default_str();
  sub->callback([opts]() {
    const demo::DemoSummary s =
        demo::RunDemo(*opts, [](const std::string& line) { std::cout << line << std::endl; });
    std::cout << s.BriefReport() << std::endl;
  });
}

const CommandRegistration kRegistration{"demo", &AddDemoCommand};

}  // namespace
}  // namespace vsds::cli
