// vsds rig-server: serve the simulated rig over the vsds UDP rig protocol (loopback by default).
#include <csignal>
#include <cstdio>
#include <memory>

#include "apps/vsds/commands.h"
#include "bundle/sim_backend.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "runtime/udp_rig.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::cli {
namespace {

struct RigServerArgs {
  std::string scenario_path;
  std::string rig_params_path;
  std::string bind = "127.0.0.1";
  int port = 5555;
  double rate_hz = 10000;
  uint64_t seed = 1;
  bool once = false;
  std::string port_file;
  std::string key_path;
  double command_timeout_s = 0.2;
  double session_timeout_s = 2.0;
};

runtime::RigServer* g_server = nullptr;
extern "C" void OnServerStopSignal(int) {
  if (g_server != nullptr) g_server->RequestStop();  // an atomic store: async-signal-safe
}

void AddRigServerCommand(CLI::App& app, const char* name, const char* purpose) {
  auto a = std::make_shared<RigServerArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--scenario", a->scenario_path, "Scenario (vsds.scenario/1)")->required();
  sub->add_option("--rig-params", a->rig_params_path,
                  "Rig parameters (vsds.rig/1); default: data/rig/default.json");
  sub->add_option("--bind", a->bind,
                  "Address to bind (loopback unless you mean it: any other address is warned "
                  "about)")
      ->capture_default_str();
  sub->add_option("--port", a->port, "UDP port (0 = any free port, printed)")
      ->capture_default_str();
  sub->add_option("--rate-hz", a->rate_hz, "Loop rate the served rig steps at")
      ->capture_default_str();
  AddSeedOption(sub, &a->seed, "Noise seed");
  sub->add_option("--key", a->key_path,
                  "Shared key file of the pair (hex, e.g. `openssl rand -hex 32 > rig.key`); the "
                  "client names the same file: --rig udp://HOST:PORT?key=FILE")
      ->required();
  sub->add_option("--command-timeout", a->command_timeout_s,
                  "Zero the outputs after this long without a valid command (s)")
      ->capture_default_str();
  sub->add_option("--session-timeout", a->session_timeout_s,
                  "End a session after this long without a datagram from its client (s)")
      ->capture_default_str();
  sub->add_flag("--once", a->once, "Exit after the first client session ends");
  sub->add_option("--port-file", a->port_file,
                  "Write the bound port to this file once listening (for scripts using --port 0)");
  sub->callback([a]() {
    const sim::Scenario scenario = sim::LoadScenario(a->scenario_path);
    const sim::RigParameters params = a->rig_params_path.empty()
                                          ? sim::DefaultRigParameters()
                                          : sim::LoadRigParameters(a->rig_params_path);
    sim::RigOptions ro;
    ro.rate_hz = a->rate_hz;
    ro.seed = a->seed;
    bundle::SimRigBackend rig(params, scenario, ro);
    runtime::RigServerOptions so;
    so.bind_host = a->bind;
    so.port = a->port;
    so.rate_hz = a->rate_hz;
    so.rig_name = "sim:" + scenario.name.substr(0, 27);
    so.exit_after_session = a->once;
    std::string key_warning;
    so.key = runtime::udp::LoadKeyFile(a->key_path, &key_warning);
    if (!key_warning.empty())
      std::fprintf(stderr, "vsds rig-server: warning: %s\n", key_warning.c_str());
    so.voltage_limit_v[0] = params.plunge.voltage_limit_v;  // the served rig's own input range
    so.voltage_limit_v[1] = params.pitch.voltage_limit_v;
    so.command_timeout_s = a->command_timeout_s;
    so.session_timeout_s = a->session_timeout_s;
    so.log = [](const std::string& line) {
      std::fprintf(stderr, "vsds rig-server: %s\n", line.c_str());
      std::fflush(stderr);
    };
    runtime::RigServer server(&rig, so);
    server.Bind();
    g_server = &server;
    struct sigaction sa {};
    sa.sa_handler = OnServerStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::printf("vsds rig-server: serving the simulated rig (%s) on udp://%s:%d at %g Hz%s\n",
                scenario.name.c_str(), a->bind.c_str(), server.port(), a->rate_hz,
                server.loopback() ? "" : " (NOT loopback: reachable from the network)");
    FlushStandardOutput();
    if (!a->port_file.empty())
      WriteFileAtomically(a->port_file, std::to_string(server.port()) + "\n");
    const runtime::RigServerSummary summary = server.Serve();
    g_server = nullptr;
    std::printf("%s\n", summary.BriefReport().c_str());
  });
}

const CommandRegistration kRegistration{"rig-server", &AddRigServerCommand};

}  // namespace
}  // namespace vsds::cli
