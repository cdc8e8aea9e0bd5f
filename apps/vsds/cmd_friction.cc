// vsds friction --log LOG...: the rig's friction per DOF from run logs (src/campaign/friction.h),
// written as vsds.friction/1 for `vsds synthesize` (design key "friction_compensation").
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "campaign/friction.h"
#include "synthesis/friction.h"

namespace vsds::cli {
namespace {

struct FrictionArgs {
  campaign::FrictionOptions options;
  std::string out;
};

void AddFriction(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<FrictionArgs>();
  campaign::FrictionOptions& o = args->options;
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--log", o.log_paths, "Run log with the rig moving (vsds run --log); repeatable")
      ->required();
  sub->add_option("--plunge-model", o.plunge_model_path,
                  "Identified plunge drive model (vsds.model/1 from the chirp logs)");
  sub->add_option("--pitch-model", o.pitch_model_path,
                  "Identified pitch drive model (vsds.model/1 from the chirp logs)");
  sub->add_option("--differentiator-half-window", o.differentiator_half_window_s,
                  "Half window of the encoder differentiator, s")
      ->capture_default_str();
  sub->add_option("--out", args->out, "Friction estimate to write (vsds.friction/1)")->required();
  sub->callback([args]() {
    const synthesis::FrictionEstimate e = campaign::EstimateFriction(args->options);
    synthesis::SaveFrictionEstimate(args->out, e);
    std::printf("%s\nwritten: %s\n", e.BriefReport().c_str(), args->out.c_str());
  });
}

const CommandRegistration kRegistration{"friction", &AddFriction};

}  // namespace
}  // namespace vsds::cli
