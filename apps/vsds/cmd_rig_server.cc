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
  sub->add_option("--bind", a->bind, "Address to bind (loopback unless you mean it)")
      ->capture_default_str();
  sub->add_option("--port", a->port, "UDP port (0 = any free port, printed)")
      ->capture_default_str();
  sub->add_option("--rate-hz", a->rate_hz, "Loop rate the served rig steps at")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "Noise seed")->capture_default_str();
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
    runtime::RigServer server(&rig, so);
    server.Bind();
    g_server = &server;
    struct sigaction sa {};
    sa.sa_handler = OnServerStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::printf("vsds rig-server: serving the simulated rig (%s) on udp://%s:%d at %g Hz\n",
                scenario.name.c_str(), a->bind.c_str(), server.port(), a->rate_hz);
    std::fflush(stdout);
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
