// vsds export --mat: a model or a controller config as a MATLAB/Octave MAT struct
// (src/matfile/export.h).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "matfile/export.h"

namespace vsds::cli {
namespace {

struct ExportArgs {
  std::string in, mat;
  std::string mat_version = "5";
};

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
    const matfile::ExportResult r = matfile::ExportToMat(
        a->in, a->mat, matfile::ParseMatVersion(a->mat_version, "--mat-version"));
    std::printf("wrote %s (MAT v%s, variable '%s' from %s, %s)\n", a->mat.c_str(),
                a->mat_version.c_str(), r.variable.c_str(), a->in.c_str(), r.format.c_str());
  });
}

const CommandRegistration kRegistration{"export", &AddExport};

}  // namespace
}  // namespace vsds::cli
