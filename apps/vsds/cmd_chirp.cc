// vsds chirp: the chirp identification experiment on the rig, airfoil restrained (src/sim/chirp.h).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "sim/chirp.h"
#include "sim/rig.h"

namespace vsds::cli {
namespace {

struct ChirpArgs {
  std::string rig = "sim";
  std::string rig_params;
  std::string dof;
  std::string sweep = "log";
  std::string out;
  sim::ChirpOptions options;
};

void AddChirp(CLI::App& app, const char* name, const char* purpose) {
  auto a = std::make_shared<ChirpArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--rig", a->rig, "Rig: sim (the bundled simulated rig) or udp://HOST:PORT")
      ->capture_default_str();
  sub->add_option("--rig-params", a->rig_params,
                  "Simulated rig parameters (vsds.rig/1); default data/rig/default.json");
  sub->add_option("--dof", a->dof, "Drive to excite: plunge or pitch")->required();
  sub->add_option("--amplitude", a->options.amplitude_v,
                  "Peak voltage, V (default: the rig file's chirp_amplitude_v for the DOF)");
  sub->add_option("--f0", a->options.f0_hz, "Start frequency, Hz")->capture_default_str();
  sub->add_option("--f1", a->options.f1_hz, "End frequency, Hz")->capture_default_str();
  sub->add_option("--sweep", a->sweep, "log or linear")->capture_default_str();
  sub->add_option("--duration", a->options.duration_s, "Duration, s")->capture_default_str();
  sub->add_option("--rate-hz", a->options.rate_hz, "Loop and log rate, Hz")->capture_default_str();
  sub->add_option("--seed", a->options.seed, "Noise seed")->capture_default_str();
  sub->add_option("--out", a->out, "Log CSV to write (t,u,y,y_true)")->required();
  sub->callback([a]() {
    a->options.dof = sim::ParseDof(a->dof, "vsds chirp: --dof");
    if (a->sweep == "log") {
      a->options.sweep = sim::Sweep::kLog;
    } else if (a->sweep == "linear") {
      a->options.sweep = sim::Sweep::kLinear;
    } else {
      throw InputError("vsds chirp: --sweep: expected 'log' or 'linear', got '" + a->sweep + "'");
    }
    if (a->rig.rfind("udp://", 0) == 0) {
      throw InputError("vsds chirp: --rig " + a->rig +
                       ": hardware rigs over UDP are served by the runtime stage, which this "
                       "build does not include; use --rig sim");
    }
    if (a->rig != "sim") {
      throw InputError("vsds chirp: --rig: expected 'sim' or udp://HOST:PORT, got '" + a->rig +
                       "'");
    }
    std::string why;
    if (!a->options.IsValid(&why)) throw InputError("vsds chirp: " + why);
    const sim::RigParameters rig =
        a->rig_params.empty() ? sim::DefaultRigParameters() : sim::LoadRigParameters(a->rig_params);
    sim::ChirpSummary summary;
    const sim::ChirpLog log = sim::RunChirp(rig, a->options, &summary);
    sim::WriteChirpLog(a->out, log);
    std::printf("%s chirp on the simulated rig (%s), %s sweep %.4g-%.4g Hz, %.4g s at %.6g Hz\n",
                sim::DofName(a->options.dof), log.metadata.at("rig_parameters").c_str(),
                a->sweep.c_str(), a->options.f0_hz, a->options.f1_hz, a->options.duration_s,
                a->options.rate_hz);
    std::printf("%s\n", summary.BriefReport().c_str());
    std::printf("wrote %s\n", a->out.c_str());
  });
}

const CommandRegistration kRegistration{"chirp", &AddChirp};

}  // namespace
}  // namespace vsds::cli
