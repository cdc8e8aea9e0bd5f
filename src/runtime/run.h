#pragma once
// `vsds run` as a library call: load and verify the controller config, build the rig backend
// (sim | ideal | udp://HOST:PORT), MESO, the two DOF controllers and the supervisor, run the loop,
// write the log and the summary JSON (interfaces.md).
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "runtime/loop.h"
#include "runtime/timing.h"

namespace vsds::runtime {

struct RunOptions {
  std::string config_path;             // vsds.controller/1 (required)
  std::string scenario_path;           // vsds.scenario/1 (required: airfoil, laws, initial state)
  std::string rig = "sim";             // sim | ideal | udp://HOST:PORT | comedi:CONFIG.json
  std::string rig_params_path;         // vsds.rig/1 for the simulated rig; "" = the default
  std::string controller = "uie-lqg";  // uie-lqg | lqg (d_e = 0)
  double duration_s = 10;              // RUNNING time before the ramped stop
  bool realtime = false;               // absolute-deadline timer; else lock-step
  RealtimeOptions realtime_options;    // mlockall / SCHED_FIFO / CPU, each when permitted
  std::string log_path;                // CSV log ("" = none)
  std::string summary_path;            // summary JSON ("" = none; the report is still returned)
  std::string expected_config_hash;    // "" = the hash stored in the config (verified)
  uint64_t seed = 1;                   // simulated rig noise seed
  double ramp_s = 0.2;                 // soft start and soft stop of the virtual laws
  int stale_sensor_periods = 20;       // watchdog: 2 ms at 10 kHz
  int max_sequence_gap = 0;  // watchdog: largest sequence jump from lost samples; 0 = stale budget
  int overrun_consecutive_max = 10;  // overrun budget N consecutive
  int overrun_total_max = 1000;      // overrun budget M total
  // Lock-step wait for the rig server's answer. Generous: lock-step is about reproducing the
  // in-process run exactly, and a loaded machine can stall the server thread for tens of ms.
  double udp_read_timeout_s = 0.5;
  const std::atomic<bool>* stop_request = nullptr;  // set by the app's SIGINT/SIGTERM handler
  // Decorates the rig backend (fault injection in tests, like ros2_control's mock hardware): called
  // with the built backend, returns the one the loop drives (not owned; must outlive the run).
  std::function<RigBackend*(RigBackend* built)> decorate_rig;
  bool IsValid(std::string* error) const;
};

struct RunReport {
  Json summary = Json::object();  // what --summary writes
  bool started = false;
  std::string final_state = "not run";
  std::string fault = "none";  // FaultReasonName
  double fault_time_s = 0;
  std::vector<std::string> warnings;  // real-time set-up refusals etc. (the app prints them)
  std::string BriefReport() const;
  std::string FullReport() const;  // the summary JSON, pretty-printed
};

// Throws InputError for bad options/files (a config whose hash does not match is logged as a
// config_hash_mismatch FAULT first, then reported as InputError); returns the report otherwise,
// also when the run ended in FAULT (the caller maps that to exit status 1).
RunReport ExecuteRun(const RunOptions& options);

// The timing block of the summary (also used by the benchmark's report).
Json TimingToJson(const TimingStats& timing, bool realtime);

}  // namespace vsds::runtime
