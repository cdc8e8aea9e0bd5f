// vsds riccati: solve a CARE or DARE given as JSON, print the solution and diagnostics as JSON.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/vsds/commands.h"
#include "common/json_io.h"
#include "riccati/riccati.h"
#include "riccati/riccati_io.h"

namespace vsds::cli {
namespace {

struct RiccatiArgs {
  std::string problem;
  riccati::RiccatiEquation equation = riccati::RiccatiEquation::kCare;
  bool discrete = false;  // --discrete: shorthand for --equation dare
  bool no_balance = false;
  bool require_detectable = false;
  bool extended_pencil = false;
};

// --equation through the enum's own parse (riccati/riccati.h: "care" or "dare", any case); the
// option then holds the enum's value.
CLI::Validator EquationName() {
  return CLI::Validator(
      [](std::string& value) {
        riccati::RiccatiEquation e = riccati::RiccatiEquation::kCare;
        if (!riccati::StringToRiccatiEquation(value, &e)) {
          return "expected care or dare, got \"" + value + "\"";
        }
        value = std::to_string(static_cast<int>(e));
        return std::string();
      },
      "");
}

void AddRiccati(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<RiccatiArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--problem", args->problem, "Problem JSON: {A, Q, B, R[, S]} or {A, G, Q}")
      ->required();
  CLI::Option* equation =
      sub->add_option("--equation", args->equation,
                      "Which equation: care (continuous, the default) or dare (discrete)")
          ->transform(EquationName());
  sub->add_flag("--discrete", args->discrete,
                "Solve the DARE instead of the CARE (= --equation dare)")
      ->excludes(equation);
  sub->add_flag("--no-balance", args->no_balance, "Skip the scaling step (for experiments)");
  sub->add_flag("--require-detectable", args->require_detectable,
                "Also fail (exit 1) when an unstable mode is unobservable from Q (an opt-in design "
                "check: the stabilizing solution exists without it)");
  sub->add_flag("--extended-pencil", args->extended_pencil,
                "Always use the (2n+m) extended pencil, even when R is well conditioned");
  sub->callback([args]() {
    Json storage;
    const JsonReader r = JsonReader::FromFile(args->problem, &storage);
    const riccati::RiccatiProblem p = riccati::RiccatiProblemFromJson(r);
    riccati::RiccatiOptions o;
    o.balance = !args->no_balance;
    o.require_detectable = args->require_detectable;
    o.force_extended_pencil = args->extended_pencil;
    const riccati::RiccatiSummary s = riccati::SolveRiccati(
        args->discrete ? riccati::RiccatiEquation::kDare : args->equation, p, o);
    std::printf("%s\n", riccati::RiccatiSummaryToJson(s).dump(2).c_str());
  });
}

const CommandRegistration kRegistration{"riccati", &AddRiccati};

}  // namespace
}  // namespace vsds::cli
