// vsds chirp: the chirp identification experiment on the rig, airfoil restrained (src/sim/chirp.h).
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "matfile/mat_writer.h"
#include "sim/chirp.h"
#include "sim/rig.h"

namespace vsds::cli {
namespace {

struct ChirpArgs {
  std::string rig = "sim";
  std::string rig_params;
  std::string out;
  std::string mat_version = "5";
  sim::ChirpOptions options;
};

// --rig: the chirp drives the in-process simulated rig only (a remote rig is `vsds run`'s).
CLI::Validator ChirpRigCheck() {
  return CLI::Validator(
      [](std::string& rig) -> std::string {
        if (rig == "sim") return "";
        if (rig.rfind("udp://", 0) == 0) {
          return "--rig " + rig +
                 ": chirp experiments over UDP are not implemented; run the chirp on the rig "
                 "server's machine, or use --rig sim";
        }
        return "--rig: expected 'sim', got '" + rig + "'";
      },
      "sim", "RIG");
}

const std::map<std::string, sim::Sweep> kSweeps = {{"log", sim::Sweep::kLog},
                                                   {"linear", sim::Sweep::kLinear}};

std::vector<std::string> Keys(const std::map<std::string, sim::Sweep>& m) {
  std::vector<std::string> k;
  for (const auto& [name, value] : m) k.push_back(name);
  return k;
}

// The chirp log as a MAT file: the CSV's columns as named vectors with their units, the CSV's
// metadata lines as the metadata struct (src/matfile/mat_writer.h).
void WriteChirpMat(const std::string& path, matfile::MatVersion version, sim::Dof dof,
                   const sim::ChirpLog& log) {
  const char* y_unit =
      dof == sim::Dof::kPlunge ? "N" : "N*m";  // the CSV's own spelling (its columns metadata)
  matfile::MatWriter w(path, version);
  w.WriteLog({{"t", "s", &log.t},
              {"u", "V", &log.u},
              {"y", y_unit, &log.y},
              {"y_true", y_unit, &log.y_true}},
             {log.metadata.begin(), log.metadata.end()});
  w.Commit();
}

void AddChirp(CLI::App& app, const char* name, const char* purpose) {
  auto a = std::make_shared<ChirpArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--rig", a->rig, "Rig: sim (the bundled simulated rig)")
      ->check(ChirpRigCheck())
      ->capture_default_str();
  sub->add_option("--rig-params", a->rig_params,
                  "Simulated rig parameters (vsds.rig/1); default data/rig/default.json");
  sub->add_option_function<std::string>(
         "--dof", [a](const std::string& name) { a->options.dof = sim::ParseDof(name, "--dof"); },
         "Drive to excite: plunge or pitch")
      ->check(CLI::IsMember({sim::DofName(sim::Dof::kPlunge), sim::DofName(sim::Dof::kPitch)}))
      ->required();
  sub->add_option("--amplitude", a->options.amplitude_v,
                  "Peak voltage, V (default: the rig file's chirp_amplitude_v for the DOF)");
  sub->add_option("--f0", a->options.f0_hz, "Start frequency, Hz")->capture_default_str();
  sub->add_option("--f1", a->options.f1_hz, "End frequency, Hz")->capture_default_str();
  sub->add_option_function<std::string>(
         "--sweep", [a](const std::string& name) { a->options.sweep = kSweeps.at(name); },
         "log or linear")
      ->check(CLI::IsMember(Keys(kSweeps)))
      ->default_str("log");
  sub->add_option("--duration", a->options.duration_s, "Duration, s")->capture_default_str();
  sub->add_option("--rate-hz", a->options.rate_hz, "Loop and log rate, Hz")->capture_default_str();
  AddSeedOption(sub, &a->options.seed, "Noise seed");
  sub->add_option(
         "--out", a->out,
         "Log to write (t,u,y,y_true): CSV, or a MATLAB/Octave MAT file when it ends in .mat")
      ->required();
  sub->add_option("--mat-version", a->mat_version, "MAT file version for a .mat --out: 5 or 7.3")
      ->check(CLI::IsMember({"5", "7.3"}))
      ->capture_default_str();
  sub->callback([a]() {
    std::string why;
    if (!a->options.IsValid(&why)) throw InputError("vsds chirp: " + why);
    const sim::RigParameters rig =
        a->rig_params.empty() ? sim::DefaultRigParameters() : sim::LoadRigParameters(a->rig_params);
    sim::ChirpSummary summary;
    const sim::ChirpLog log = sim::RunChirp(rig, a->options, &summary);
    if (matfile::IsMatPath(a->out)) {
      WriteChirpMat(a->out, matfile::ParseMatVersion(a->mat_version, "--mat-version"),
                    a->options.dof, log);
    } else {
      sim::WriteChirpLog(a->out, log);
    }
    std::printf("%s chirp on the simulated rig (%s), %s sweep %.4g-%.4g Hz, %.4g s at %.6g Hz\n",
                sim::DofName(a->options.dof), log.metadata.at("rig_parameters").c_str(),
                a->options.sweep == sim::Sweep::kLog ? "log" : "linear", a->options.f0_hz,
                a->options.f1_hz, a->options.duration_s, a->options.rate_hz);
    std::printf("%s\n", summary.BriefReport().c_str());
    std::printf("wrote %s\n", a->out.c_str());
  });
}

const CommandRegistration kRegistration{"chirp", &AddChirp};

}  // namespace
}  // namespace vsds::cli
