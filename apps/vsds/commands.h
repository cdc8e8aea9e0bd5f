#pragma once
// Subcommand registration for the vsds CLI. Each cmd_<name>.cc defines its subcommand and registers
// it with a file-scope `const CommandRegistration kRegistration{"name", &AddFoo};`. The dispatcher
// (main.cc) owns the list of planned commands with their one-line purpose and asks the registry for
// each; commands without a registration answer "not implemented yet" (exit 2).
//
// An Add function creates its CLI11 subcommand with `app.add_subcommand(name, purpose)` and sets a
// callback. Callbacks throw vsds::InputError for bad usage or input (exit 2) and
// vsds::ComputationError when the computation fails (exit 1); they print reports to stdout.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

#include "apps/vsds/enum_choice.h"

namespace vsds::cli {

using CommandRegistrar = void (*)(CLI::App& app, const char* name, const char* purpose);

struct CommandRegistration {
  CommandRegistration(const char* name, CommandRegistrar add);
};

// The registrar for `name`, or nullptr.
CommandRegistrar FindCommand(const char* name);

// Flushes the standard output now (a run's report before its exit message), remembering the
// first write error: main() then exits non-zero naming the standard output.
void FlushStandardOutput();

// The noise seed every simulating command takes: a non-negative integer (CLI11 alone reads "-1"
// into the unsigned seed as 2^64 - 1, a silently different run).
inline CLI::Option* AddSeedOption(CLI::App* sub, uint64_t* seed, const std::string& help) {
  return sub->add_option("--seed", *seed, help)
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace vsds::cli
