// vsds identify: chirp logs → vsds.model/1 (interfaces.md "vsds identify"). The flags and the
// run are in identify_flags.cc (shared with the Python module).
#include <iostream>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "apps/vsds/identify_flags.h"

namespace vsds::cli {

namespace {

void AddIdentify(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<IdentifyArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  AddIdentifyFlags(sub, args.get(), true);
  sub->callback([args]() {
    const identify::IdentifyResult r = RunIdentify(*args);
    std::cout << (args->verbose ? r.summary.FullReport() : r.summary.BriefReport());
    std::cout << "wrote " << args->out << "\n";
  });
}

const CommandRegistration kRegistration{"identify", &AddIdentify};

}  // namespace
}  // namespace vsds::cli
