// vsds view: the monitor page over a finished run log (plots with zoom, the live changes).
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <thread>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "monitor/monitor.h"

namespace vsds::cli {
namespace {

std::atomic<bool> g_view_stop{false};
extern "C" void OnViewStop(int) { g_view_stop.store(true); }  // async-signal-safe

struct ViewOptions {
  std::string log_path;
  std::string endpoint = "127.0.0.1:8716";
  double duration_s = 0;  // 0: until SIGINT/SIGTERM
};

void AddViewCommand(CLI::App& app, const char* name, const char* purpose) {
  auto o = std::make_shared<ViewOptions>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("log", o->log_path, "Run log (CSV) written by vsds run --log")->required();
  sub->add_option("--monitor", o->endpoint, "Serve on ADDR:PORT (port 0: any free one)")
      ->capture_default_str();
  sub->add_option("--duration", o->duration_s,
                  "Serve this many seconds, then exit (default: until Ctrl-C)")
      ->check(CLI::Range(0.0, 86400.0));
  sub->callback([o]() {
    monitor::MonitorOptions mo;
    mo.endpoint = monitor::ParseEndpoint(o->endpoint, "--monitor");
    mo.token = monitor::NewToken();  // nothing to change on a finished log: POSTs are refused
    monitor::Monitor mon(mo);
    mon.LoadFinishedLog(o->log_path);
    std::string error;
    if (!mon.Start(&error)) throw InputError(error);
    struct sigaction sa {};
    sa.sa_handler = OnViewStop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::fprintf(stderr, "vsds view: %s at http://%s:%d/ (Ctrl-C ends)\n", o->log_path.c_str(),
                 mo.endpoint.host.c_str(), mon.port());
    std::fflush(stderr);
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(o->duration_s);
    while (!g_view_stop.load() && (o->duration_s <= 0 || std::chrono::steady_clock::now() < end)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    mon.Stop();
  });
}

const CommandRegistration kRegistration{"view", &AddViewCommand};

}  // namespace
}  // namespace vsds::cli
