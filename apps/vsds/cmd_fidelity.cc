// vsds fidelity LOG: the springs a run realized, identified from its log (src/campaign/fidelity.h).
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "campaign/fidelity.h"
#include "common/error.h"
#include "common/json_io.h"

namespace vsds::cli {
namespace {

struct FidelityArgs {
  campaign::FidelityOptions options;
  std::string out;
};

void AddFidelity(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<FidelityArgs>();
  campaign::FidelityOptions& o = args->options;
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("log", o.log_path, "Run log (CSV of vsds run --log)")->required();
  sub->add_option("--config", o.config_path, "Controller config (default: the log's metadata)");
  sub->add_option("--scenario", o.scenario_path,
                  "Scenario for the law when the config carries none (default: the log's "
                  "metadata)");
  const std::map<std::string, campaign::StateSource> states{
      {"auto", campaign::StateSource::kAuto},
      {"true", campaign::StateSource::kTrue},
      {"encoder", campaign::StateSource::kEncoder}};
  sub->add_option("--state", o.state,
                  "auto (the true state when the log has it) | true | encoder (encoders and a "
                  "Savitzky-Golay differentiator)")
      ->transform(CLI::CheckedTransformer(states, CLI::ignore_case))
      ->default_str("auto");
  sub->add_option("--differentiator-half-window", o.differentiator_half_window_s,
                  "Half window of the encoder differentiator, s")
      ->capture_default_str();
  sub->add_option("--tracking-band", o.tracking_band_hz,
                  "The tracking NRMSE's in-band part is its spectrum at or below this, Hz")
      ->capture_default_str();
  sub->add_option("--out", args->out, "Write the report as JSON (vsds.fidelity/1)");
  sub->callback([args]() {
    const campaign::FidelityReport r = campaign::IdentifyRealizedSprings(args->options);
    if (!args->out.empty()) WriteJsonFileAtomically(args->out, campaign::FidelityToJson(r));
    std::printf("%s\n", r.BriefReport().c_str());
  });
}

const CommandRegistration kRegistration{"fidelity", &AddFidelity};

}  // namespace
}  // namespace vsds::cli
