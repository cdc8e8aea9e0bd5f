// vsds: command-line entry point and subcommand dispatcher.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <map>
#include <string>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/version.h"

namespace vsds::cli {

namespace {
std::map<std::string, CommandRegistrar>& Registry() {
  static std::map<std::string, CommandRegistrar> registry;
  return registry;
}
// The first error writing the standard output (errno), 0 while every write went through.
int g_stdout_error = 0;
}  // namespace

CommandRegistration::CommandRegistration(const char* name, CommandRegistrar add) {
  Registry()[name] = add;
}

void FlushStandardOutput() {
  errno = 0;
  if ((std::fflush(stdout) != 0 || std::ferror(stdout)) && g_stdout_error == 0) {
    g_stdout_error = errno != 0 ? errno : EIO;
  }
}

CommandRegistrar FindCommand(const char* name) {
  auto it = Registry().find(name);
  return it == Registry().end() ? nullptr : it->second;
}

namespace {

struct PlannedCommand {
  const char* name;
  const char* purpose;
};

// The planned subcommands, in workflow order. A command that no cmd_*.cc registers is the only
// placeholder allowed in vsds: the dispatcher answers "not implemented yet" with exit status 2.
const PlannedCommand kCommands[] = {
    {"chirp", "Run a chirp identification experiment on the rig (airfoil restrained) and log it"},
    {"identify", "Identify a state-space drive model from chirp logs (fit %, validation)"},
    {"riccati", "Solve a continuous or discrete algebraic Riccati equation (JSON in, JSON out)"},
    {"meso", "Evaluate and tune the MESO velocity observer for the rig's encoders"},
    {"synthesize", "Synthesize UIE-LQG gains from a design file and emit the controller config"},
    {"flutter", "Find the linear flutter and divergence boundaries of a scenario"},
    {"sweep", "Run an airspeed campaign: modal damping, LCO amplitudes and the onset speed"},
    {"fidelity", "Identify the springs a run realized from its log, against the commanded law"},
    {"friction", "Estimate the rig's friction per DOF from run logs, for the friction feedforward"},
    {"run",
     "Execute a controller config on the rig (sim, ideal springs or UDP) with safety limits"},
    {"export", "Export a model or a controller config as a MATLAB/Octave MAT struct"},
    {"rig-server", "Serve the simulated rig over the vsds UDP rig protocol"},
    {"demo", "Run the whole workflow on the simulated rig and write the report"},
    {"set",
     "Change the virtual law of a run live (vsds run --monitor), within the config's bounds"},
    {"view", "Serve the monitor page over a finished run log (plots, zoom, live changes)"},
};

int Main(int argc, char** argv) {
  CLI::App app{
      "vsds: system identification, controller design and a real-time runtime for "
      "virtual stiffness-damping wind-tunnel rigs",
      "vsds"};
  app.set_version_flag("--version", std::string("vsds ") + kVersion);
  app.require_subcommand(1, 1);
  app.fallthrough(false);
  for (const PlannedCommand& c : kCommands) {
    if (CommandRegistrar add = FindCommand(c.name)) {
      add(app, c.name, c.purpose);
    } else {
      CLI::App* sub = app.add_subcommand(c.name, c.purpose);
      sub->allow_extras();
      const std::string name = c.name;
      sub->callback([name]() { throw InputError("vsds " + name + ": not implemented yet"); });
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, version or the usage error
    return code == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vsds: error: %s\n", e.what());
    return ExitStatusFor(e);
  }
  return 0;
}

// What a command printed must have reached standard output: a full disk or a reader that quit
// (`vsds identify ... | head -1`) is an error naming stdout, never a silent exit 0.
int FinishStandardOutput(int status) {
  FlushStandardOutput();
  if (g_stdout_error == 0) return status;
  std::fprintf(stderr, "vsds: error: cannot write the standard output: %s\n",
               std::strerror(g_stdout_error));
  return status == 0 ? 1 : status;
}

}  // namespace
}  // namespace vsds::cli

int main(int argc, char** argv) {
  // A closed standard output must not kill vsds by SIGPIPE: a run would end without its safe stop
  // and its summary (the loop's own threads never print). Writes to it fail with EPIPE instead,
  // and FinishStandardOutput reports them. A monitor page closed mid-send likewise fails the
  // send (EPIPE) instead of ending the process.
  std::signal(SIGPIPE, SIG_IGN);
  return vsds::cli::FinishStandardOutput(vsds::cli::Main(argc, argv));
}
