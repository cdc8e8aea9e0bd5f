// vsds export --mat: a model (vsds.model/1) or a controller config (vsds.controller/1) as a
// MATLAB/Octave MAT struct (src/matfile/mat_writer.h for the mapping). The file is first loaded
// with its own loader (a model validated, a config's content hash checked), so only a file vsds
// would accept is exported; the struct then holds the file's own values, bit for bit.
//   model:      variable `model`: every key of the file (name, time_domain, input/output names and
//               units, A, B, C, D, ...) plus Ts, MATLAB's sample-time convention (0 for a
//               continuous model), so that ss(m.A, m.B, m.C, m.D, m.Ts) is the model;
//   controller: variable `controller`: every key of the config, each gain under its name
//               (controller.dofs.plunge.discrete.Kx, ...).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/json_io.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "common/text.h"
#include "config/controller_config.h"
#include "matfile/mat_writer.h"

namespace vsds::cli {
namespace {

struct ExportArgs {
  std::string in, mat;
  std::string mat_version = "5";
};

// Returns the variable written ("model" or "controller").
std::string ExportToMat(const std::string& in, const std::string& out,
                        matfile::MatVersion version) {
  Json doc = ReadJsonFile(in);
  const std::string format = doc.is_object() && doc.contains("format") && doc["format"].is_string()
                                 ? doc["format"].get<std::string>()
                                 : std::string();
  std::string variable;
  if (format.rfind("vsds.model/", 0) == 0) {
    const StateSpaceModel m = LoadModel(in);
    doc["Ts"] = m.time_domain == TimeDomain::kDiscrete ? m.sample_time_s : 0.0;
    variable = "model";
  } else if (format.rfind("vsds.controller/", 0) == 0) {
    (void)config::LoadControllerConfig(in);
    variable = "controller";
  } else {
    throw InputError(
        in + ": key 'format': expected vsds.model/1 or vsds.controller/1, got " +
        (format.empty() ? std::string("none") : "'" + EscapeText(format, false) + "'"));
  }
  matfile::WriteJsonMat(out, version, variable, doc);
  return variable;
}

void AddExport(CLI::App& app, const char* name, const char* purpose) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("FILE", a->in, "Model (vsds.model/1) or controller config (vsds.controller/1)")
      ->required();
  sub->add_option("--mat", a->mat, "MAT file to write (variable 'model' or 'controller')")
      ->required();
  sub->add_option("--mat-version", a->mat_version, "MAT file version: 5 or 7.3")
      ->check(CLI::IsMember({"5", "7.3"}))
      ->capture_default_str();
  sub->callback([a]() {
    const std::string variable =
        ExportToMat(a->in, a->mat, matfile::ParseMatVersion(a->mat_version, "--mat-version"));
    std::printf("wrote %s (MAT v%s, variable '%s' from %s)\n", a->mat.c_str(),
                a->mat_version.c_str(), variable.c_str(), a->in.c_str());
  });
}

const CommandRegistration kRegistration{"export", &AddExport};

}  // namespace
}  // namespace vsds::cli
