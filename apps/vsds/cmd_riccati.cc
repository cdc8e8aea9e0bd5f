// vsds riccati: solve a CARE or DARE given as JSON, print the solution and diagnostics as JSON.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "common/json_io.h"
#include "synthesis/riccati.h"

namespace vsds::cli {
namespace {

struct RiccatiArgs {
  std::string problem;
  bool discrete = false;
  bool no_balance = false;
};

void AddRiccati(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<RiccatiArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--problem", args->problem,
                  "Problem JSON: {A, Q, B, R[, S]} or {A, G, Q}")->required();
  sub->add_flag("--discrete", args->discrete, "Solve the DARE instead of the CARE");
  sub->add_flag("--no-balance", args->no_balance, "Skip the scaling step (for experiments)");
  sub->callback([args]() {
    Json storage;
    const JsonReader r = JsonReader::FromFile(args->problem, &storage);
    const synthesis::RiccatiProblem p = synthesis::RiccatiProblemFromJson(r);
    synthesis::RiccatiOptions o;
    o.balance = !args->no_balance;
    const synthesis::RiccatiSummary s =
        args->discrete ? synthesis::SolveDare(p, o) : synthesis::SolveCare(p, o);
    std::printf("%s\n", synthesis::RiccatiSummaryToJson(s).dump(2).c_str());
  });
}

const CommandRegistration kRegistration{"riccati", &AddRiccati};

}  // namespace
}  // namespace vsds::cli
