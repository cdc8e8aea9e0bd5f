#pragma once
// `vsds run` as a library call: verify the controller config's hash, assemble the run from typed
// parts (a backend from the registry, MESO, the two DOF controllers, the laws, the supervisor),
// run the loop, write the log and the summary (run_summary.h, interfaces.md).
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bundle/run_summary.h"
#include "config/controller_config.h"
#include "control/controller_kind.h"
#include "runtime/loop.h"
#include "runtime/timing.h"

namespace vsds::bundle {

using runtime::LiveRunInfo;

struct RunOptions {
  std::string config_path;      // vsds.controller/1 (required)
  std::string scenario_path;    // vsds.scenario/1 (required: airfoil, laws, initial state)
  std::string rig = "sim";      // a backend of RunBackends() (backends.h): sim, ideal, udp://...
  std::string rig_params_path;  // vsds.rig/1 for the simulated rigs; "" = the default
  control::ControllerKind controller = control::ControllerKind::kUieLqg;
  double duration_s = 10;                     // RUNNING time before the ramped stop
  bool realtime = false;                      // absolute-deadline timer; else lock-step
  runtime::RealtimeOptions realtime_options;  // mlockall / SCHED_FIFO / CPU, each when permitted
  // The loop's CPU in a real-time run (runtime::ResolveLoopCpu of realtime_options.cpu); -1 when
  // it floats or the run is lock-step.
  int LoopCpu() const { return realtime ? runtime::ResolveLoopCpu(realtime_options.cpu) : -1; }
  // Where the run's other threads (log writer, monitor) go: off the loop's CPU, below it.
  runtime::HousekeepingOptions Housekeeping() const { return {realtime, LoopCpu()}; }
  std::string log_path;              // CSV log ("" = none)
  std::string summary_path;          // summary JSON ("" = none; the report still has it)
  std::string expected_config_hash;  // "" = the hash stored in the config (verified)
  uint64_t seed = 1;                 // simulated rig noise seed
  double ramp_s = 0.2;  // blends restrain -> virtual law at the start, back at the stop, release
  int stale_sensor_periods = 20;  // watchdog: 2 ms at 10 kHz
  int max_sequence_gap = 0;  // watchdog: largest sequence jump from lost samples; 0 = stale budget
  int overrun_consecutive_max = 10;  // overrun budget N consecutive
  int overrun_total_max = 1000;      // overrun budget M total
  // Lock-step wait for a remote rig's answer. Generous: lock-step is about reproducing the
  // in-process run exactly, and a loaded machine can stall the server thread for tens of ms.
  double udp_read_timeout_s = 0.5;
  const std::atomic<bool>* stop_request = nullptr;  // set by the app's SIGINT/SIGTERM handler
  // The operator's "the wind is off" (SIGUSR1 in the app): releases a restrained airfoil on a rig
  // without an airspeed signal.
  const std::atomic<bool>* wind_off_confirmed = nullptr;
  // Decorates the rig backend (fault injection in tests, like ros2_control's mock hardware): called
  // with the built backend, returns the one the loop drives (not owned; must outlive the run).
  std::function<runtime::RigBackend*(runtime::RigBackend* built)> decorate_rig;
  // The live side (all optional; not owned): changes of the virtual laws (the loop takes them once
  // per period), the operator's stop and wind-off confirmation, a tap on the log writer thread
  // (needs log_path), and on_start, called once the run is assembled, before the loop.
  runtime::ParamSlot* live_changes = nullptr;
  const std::atomic<bool>* operator_stop = nullptr;
  const std::atomic<bool>* operator_wind_off = nullptr;
  runtime::RecordTap* record_tap = nullptr;
  std::function<void(const LiveRunInfo&)> on_start;
  // When set, receives the run's in-memory trace (moved out after the summary is computed): the
  // per-period samples for analyses beyond the summary (campaign/sweep.h's modal fit).
  runtime::RunTrace* trace_out = nullptr;
  // A run log whose live changes (its `# live_change:` trailer lines) this run takes at the same
  // periods: with the same config, scenario, rig and seed, a lock-step replay of that run.
  std::string replay_changes_path;
  bool IsValid(std::string* error) const;
};

struct RunReport {
  RunSummary summary;  // what --summary writes (RunSummaryToJson)
  bool started = false;
  std::string final_state = "not run";
  std::string fault = "none";  // FaultReasonName
  double fault_time_s = 0;
  std::vector<std::string> warnings;  // real-time set-up refusals etc. (the app prints them)
  std::string BriefReport() const;
  std::string FullReport() const;  // BriefReport and the summary JSON, pretty-printed
};

// Throws InputError for bad options/files (a config whose hash does not match is refused before
// anything is written); returns the report otherwise, also when the run ended in FAULT (the caller
// maps that to exit status 1).
RunReport ExecuteRun(const RunOptions& options);

// The checks ExecuteRun makes before it starts anything (options, config hash, scenario, both
// DOFs, the restrain law's coverage), for a caller that starts something of its own first (the
// monitor's server): InputError as ExecuteRun would throw it.
void CheckRun(const RunOptions& options);

// The live changes logged in a run log's trailer, as the loop takes them at `rate_hz`. Throws
// InputError naming the file and line for a malformed change or one out of order.
std::vector<runtime::ScheduledChange> ReadLoggedChanges(const std::string& log_path,
                                                        double rate_hz);

// The virtual law a run uses for one DOF: the config's when it carries one, else the scenario's.
VirtualLaw LawFor(const config::DofConfig& dof, const VirtualLaw& scenario_law);

// The supervisor's options for a config: its rate and per-DOF limits, the expected hash.
runtime::SafetyOptions SafetyOptionsFor(const config::ControllerConfig& config);

}  // namespace vsds::bundle
