// vsds run: execute a controller config on a rig backend of the registry (bundle/backends.h).
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <thread>

#include "apps/vsds/commands.h"
#include "bundle/backends.h"
#include "bundle/run.h"
#include "common/error.h"
#include "monitor/monitor.h"

namespace vsds::cli {
namespace {

std::atomic<bool> g_stop_request{false};
std::atomic<bool> g_wind_off{false};

extern "C" void OnStopSignal(int) { g_stop_request.store(true); }  // async-signal-safe
extern "C" void OnWindOffSignal(int) { g_wind_off.store(true); }   // async-signal-safe

// --rig SPEC: any backend the registry knows (the check and the help both read it).
CLI::Validator RigCheck() {
  return CLI::Validator([](std::string& spec) { return bundle::RunBackends().Check(spec); },
                        bundle::RunBackends().UsageList(), "RIG");
}

// `--monitor [ADDR:PORT]`: the live page (src/monitor) and its controls, for one run.
struct MonitorFlags {
  bool enabled = false;
  std::string endpoint;    // "" = the default
  std::string token_file;  // also write the token here (mode 0600)
  double linger_s = 0;     // keep serving the final state this long after the run
  double sample_rate_hz = 200;
};

// Runs `options` with the monitor serving it; the monitor outlives the run by linger_s.
bundle::RunReport RunMonitored(bundle::RunOptions options, const MonitorFlags& f) {
  monitor::MonitorOptions mo;
  mo.endpoint =
      monitor::ParseEndpoint(f.endpoint.empty() ? "127.0.0.1:8716" : f.endpoint, "--monitor");
  mo.token = monitor::NewToken();
  mo.sample_rate_hz = f.sample_rate_hz;
  mo.default_ramp_s = options.ramp_s;
  mo.housekeeping = options.Housekeeping();
  runtime::ParamSlot slot;
  std::atomic<bool> stop{false}, wind_off{false};
  monitor::Monitor mon(mo);
  mon.AttachLive({&slot, &stop, &wind_off});
  options.live_changes = &slot;
  options.operator_stop = &stop;
  options.operator_wind_off = &wind_off;
  options.record_tap = &mon;
  options.on_start = [&mon](const bundle::LiveRunInfo& info) { mon.OnRunStart(info); };
  // A run that would be refused serves no page and writes no token file.
  bundle::CheckRun(options);
  std::string error;
  if (!mon.Start(&error)) throw InputError(error);
  if (!monitor::IsLoopback(mo.endpoint.host)) {
    std::fprintf(stderr,
                 "vsds run: warning: the monitor listens on %s, not loopback: anyone who can "
                 "reach it sees the run (POSTs still need the token)\n",
                 mo.endpoint.host.c_str());
  }
  if (!f.token_file.empty()) monitor::WriteTokenFile(f.token_file, mo.token);
  std::fprintf(stderr, "vsds run: monitor at %s\n", mon.Url().c_str());
  std::fflush(stderr);
  try {
    const bundle::RunReport report = bundle::ExecuteRun(options);
    mon.OnRunEnd(bundle::RunSummaryToJson(report.summary));
    std::this_thread::sleep_for(std::chrono::duration<double>(f.linger_s));
    return report;
  } catch (...) {
    mon.OnRunEnd(Json{{"final_state", "not run"}});
    throw;
  }
}

// The monitor's flags (--monitor and its options).
void AddMonitorFlags(CLI::App* sub, MonitorFlags* mflags) {
  sub->add_option("--monitor", mflags->endpoint,
                  "Serve the live monitor page on ADDR:PORT (default 127.0.0.1:8716; port 0: any "
                  "free one): plots, state, live changes of the virtual law (vsds set), stop; "
                  "prints its URL with the run's token on stderr. Needs --log")
      ->expected(0, 1);
  sub->add_option("--monitor-token-file", mflags->token_file,
                  "Also write the monitor's token to this file (mode 0600; vsds set --token-file)");
  sub->add_option("--monitor-linger", mflags->linger_s,
                  "Keep serving the monitor page this many seconds after the run ended")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  sub->add_option("--monitor-rate", mflags->sample_rate_hz,
                  "Samples per second on the monitor's stream")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 10000.0));
}

// `vsds run` once its flags are parsed: the stop and wind-off signals wired to the loop, the run
// (monitored or not), its brief report, and a non-zero status for a fault or a failed log.
void RunFromCli(bundle::RunOptions& options, MonitorFlags& mflags) {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  options.stop_request = &g_stop_request;
  // SIGUSR1: the operator confirms the wind is off (for rigs without an airspeed signal).
  struct sigaction wo {};
  wo.sa_handler = OnWindOffSignal;
  sigemptyset(&wo.sa_mask);
  sigaction(SIGUSR1, &wo, nullptr);
  options.wind_off_confirmed = &g_wind_off;
  const bundle::RunReport report =
      mflags.enabled ? RunMonitored(options, mflags) : bundle::ExecuteRun(options);
  for (const std::string& w : report.warnings)
    std::fprintf(stderr, "vsds run: warning: %s\n", w.c_str());
  std::printf("%s\n", report.BriefReport().c_str());
  FlushStandardOutput();
  if (report.fault != "none") {
    const bundle::StopSummary& st = report.summary.stop;
    throw ComputationError("run ended by fault " + report.fault + " at t = " +
                           std::to_string(report.fault_time_s) + " s (stop path " + st.path +
                           (st.path == "restrain" ? ": airfoil restrained until wind off)"
                                                  : ": zero volts, brake engaged)"));
  }
  // A run whose log could not be written completely is not a success: the lab would lose the
  // record without noticing (the summary says why; the incomplete log stays as .partial).
  if (report.summary.log && !report.summary.log->error.empty()) {
    throw ComputationError("run log failed: " + report.summary.log->error +
                           " (the run itself ended " + report.final_state + ")");
  }
}

void AddRunCommand(CLI::App& app, const char* name, const char* purpose) {
  auto options = std::make_shared<bundle::RunOptions>();
  auto mflags = std::make_shared<MonitorFlags>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->add_option("--config", options->config_path, "Controller config (vsds.controller/1)")
      ->required();
  sub->add_option("--scenario", options->scenario_path,
                  "Scenario (vsds.scenario/1): airfoil, virtual laws, initial state")
      ->required();
  sub->add_option("--rig", options->rig, "Rig backend:\n" + bundle::RunBackends().HelpText())
      ->check(RigCheck())
      ->capture_default_str();
  sub->add_option(
      "--rig-params", options->rig_params_path,
      "Simulated rig parameters (vsds.rig/1); default: the committed data/rig/default.json");
  // --controller NAME, checked and parsed by the enum's own name/parse pair.
  sub->add_option_function<std::string>(
         "--controller",
         [options](const std::string& name) {
           control::StringToControllerKind(name, &options->controller);
         },
         "uie-lqg (LQG + unknown-input estimator) | lqg (standard LQG, d_e = 0)")
      ->check(CLI::IsMember(control::ControllerKindNames()))
      ->default_str(control::ToString(options->controller));
  sub->add_option("--duration", options->duration_s,
                  "Running time in s; then the stop sequence: blend into the restrain law, hold it "
                  "until the rig's airspeed reads wind off (or SIGUSR1 confirms it), release")
      ->capture_default_str();
  sub->add_flag("--realtime", options->realtime,
                "Absolute-deadline periodic timer, mlockall, SCHED_FIFO (when permitted)");
  sub->add_option("--cpu", options->realtime_options.cpu,
                  "Pin the loop thread to this CPU (--realtime); the log writer and the monitor "
                  "then keep off it. -2: the last CPU the process may use, when it may use two "
                  "or more; -1: no pinning (the loop floats)")
      ->capture_default_str();
  sub->add_option("--priority", options->realtime_options.fifo_priority,
                  "SCHED_FIFO priority (--realtime; 0 = default scheduler)")
      ->capture_default_str();
  sub->add_option(
      "--log", options->log_path,
      "Log: CSV, or MAT v7.3 when it ends in .mat (written as OUT.partial, renamed when complete)");
  sub->add_option("--summary", options->summary_path, "Summary JSON");
  sub->add_option("--expect-hash", options->expected_config_hash,
                  "Refuse to arm unless the config's content hash is this one");
  AddSeedOption(sub, &options->seed, "Simulated rig noise seed");
  sub->add_option("--ramp", options->ramp_s,
                  "Blend time in s: restrain -> virtual law at the start, back at the stop, and "
                  "the release once the wind is off")
      ->capture_default_str();
  sub->add_option("--stale-periods", options->stale_sensor_periods,
                  "Watchdog: periods without a new sample before FAULT")
      ->capture_default_str();
  sub->add_option("--max-sequence-gap", options->max_sequence_gap,
                  "Watchdog: largest jump of the rig's sample sequence from samples actually lost "
                  "(0 = the stale budget, --stale-periods)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--overrun-consecutive", options->overrun_consecutive_max,
                  "Overrun budget: consecutive overruns before FAULT")
      ->capture_default_str();
  sub->add_option("--overrun-total", options->overrun_total_max,
                  "Overrun budget: total overruns before FAULT")
      ->capture_default_str();
  sub->add_option(
      "--replay-changes", options->replay_changes_path,
      "Take the live changes logged in this run log (vsds set, the monitor) at the "
      "same periods: with the same config, scenario, rig and seed, a replay of that run");
  AddMonitorFlags(sub, mflags.get());
  sub->callback([options, mflags, sub]() {
    if (sub->count("--monitor") > 0) mflags->enabled = true;
    RunFromCli(*options, *mflags);
  });
}

const CommandRegistration kRegistration{"run", &AddRunCommand};

}  // namespace
}  // namespace vsds::cli
