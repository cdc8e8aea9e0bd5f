// vsds synthesize: design file -> UIE-LQG gains per DOF (continuous + discrete at rate_hz,
// sampled-data check) -> vsds.controller/1 config; prints the design report.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "config/controller_config.h"
#include "config/discretization.h"
#include "synthesis/design.h"

namespace vsds::cli {
namespace {

struct SynthesizeArgs {
  std::string design, out;
  double rate_hz = 0.0;  // 0: the design's rate_hz
  // Replaces the design's "discretization" when --discretization is given.
  config::Discretization discretization = config::Discretization::kDare;
};

// --discretization through the enum's own parse (config/discretization.h): the accepted names and
// the refusal message are the design file's; the option then holds the enum's value.
CLI::Validator DiscretizationName() {
  return CLI::Validator(
      [](std::string& value) {
        config::Discretization d = config::Discretization::kDare;
        if (!config::StringToDiscretization(value, &d)) {
          return config::UnknownDiscretizationMessage(value);
        }
        value = std::to_string(static_cast<int>(d));
        return std::string();
      },
      "");
}

void AddSynthesize(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<SynthesizeArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--design", args->design, "Design file (vsds.design/1)")->required();
  sub->add_option("--out", args->out, "Controller config to write (vsds.controller/1)")->required();
  sub->add_option("--rate-hz", args->rate_hz, "Override the design's rate_hz")
      ->check(CLI::PositiveNumber);
  CLI::Option* discretization =
      sub->add_option("--discretization", args->discretization,
                      "Override the design's discretization: dare (default), zoh or tustin")
          ->transform(DiscretizationName());
  sub->callback([args, discretization]() {
    synthesis::Design design = synthesis::LoadDesign(args->design);
    if (args->rate_hz > 0.0) synthesis::OverrideRate(&design, args->rate_hz);
    if (discretization->count() > 0) design.method = args->discretization;
    const synthesis::SynthesisResult result = synthesis::Synthesize(design);
    config::SaveControllerConfig(args->out, result.config);
    const config::ControllerConfig written = config::LoadControllerConfig(args->out);
    std::printf("%s", result.FullReport().c_str());
    std::printf("wrote %s (content hash %s)\n", args->out.c_str(), written.content_hash.c_str());
  });
}

const CommandRegistration kRegistration{"synthesize", &AddSynthesize};

}  // namespace
}  // namespace vsds::cli
