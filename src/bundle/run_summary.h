#pragma once
// The typed summary of one `vsds run` (interfaces.md: the `--summary` JSON, `vsds.run-summary/1`),
// with its one JSON writer and its one reader. Results plus diagnostics; a default-constructed
// summary says "not run" (Ceres' Solver::Summary is the model). ExecuteRun fills it; the demo
// report reads it back from results.json with RunSummaryFromJson, so a renamed or missing field is
// an InputError naming the key, never a "nan" in a report.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/lco.h"
#include "common/json_io.h"
#include "runtime/log_writer.h"
#include "runtime/metrics.h"
#include "runtime/rig_backend.h"
#include "runtime/timing.h"

namespace vsds::bundle {

// Percentiles of one duration histogram [ns].
struct DurationFigures {
  double p50 = 0, p99 = 0, max = 0, mean = 0;
  uint64_t count = 0;
};

// The timing block (also the benchmark's report).
struct TimingSummary {
  uint64_t deadline_misses = 0;      // = overruns_total (the contract's name)
  uint64_t overruns_total = 0;       // periods whose work ended after the next deadline
  uint64_t longest_consecutive = 0;  // longest run of consecutive overruns
  double worst_overrun_ns = 0;
  uint64_t missed_periods = 0;  // deadlines skipped entirely
  DurationFigures step_time_ns, control_time_ns;
  std::optional<DurationFigures> wake_latency_ns;  // real-time runs only (null in lock-step)
};
TimingSummary SummarizeTiming(const runtime::TimingStats& timing, bool realtime);

struct SafeStop {
  std::string reason;  // a FaultReasonName, "signal" or "start_failed"
  double time_s = 0;
};

// A backend's own counters (RigBackend::Diagnostics), e.g. the UDP link's under "udp".
struct BackendDiagnostics {
  std::string key;
  std::vector<std::pair<std::string, uint64_t>> counters;
};

// The stop sequence (runtime/safety.h) and what the airfoil did during it. Times are loop times in
// s, null when that step did not happen.
struct StopSummary {
  std::string path = "none";   // "restrain", "zero_and_brake" or "none" (StopPathName)
  std::string cause = "none";  // StopCauseName: duration, signal, operator, fault
  std::optional<double> request_s, restrained_s, wind_off_s, released_s, brake_s, tunnel_stop_s;
  double held_s = 0;                      // time in RESTRAINED, waiting for the wind to go off
  double peak_h_m = 0;                    // largest |h| from the stop request on
  double peak_alpha_rad = 0;              // largest |alpha| from the stop request on
  std::optional<double> at_rest_after_s;  // from the request until |q| stays within the rest
                                          // tolerance (null: not at rest when the run ended)
};

struct RunSummary {
  // False: arming was refused (config hash) and only the identification fields, safe_stop and
  // periods = 0 are meaningful (and written).
  bool armed = false;
  std::string vsds_version;
  std::string config_hash;
  std::string expected_config_hash;  // written only when arming was refused
  std::string scenario, rig, controller;
  double rate_hz = 0, duration_s = 0;
  bool realtime = false;
  uint64_t periods = 0;          // loop periods executed
  uint64_t running_samples = 0;  // RUNNING periods in the trace
  std::string final_state = "not run";
  std::optional<SafeStop> safe_stop;  // none: the run ended by its duration
  StopSummary stop;
  std::vector<std::string> warnings;  // every warning of the run (law mismatch, real-time set-up)
  runtime::RealtimeSetupReport realtime_setup;
  TimingSummary timing;
  runtime::DofMetrics dofs[2];                   // [plunge, pitch]
  std::string tracking_against;                  // "true_state" or "encoder_and_observer"
  analysis::LcoMetrics flutter;                  // over the last quarter of the run
  std::optional<runtime::LogWriterSummary> log;  // none: no --log
  std::optional<BackendDiagnostics> backend;
  // The backend's end-stop contacts (runtime/rig_backend.h): the simulated rig's, for one.
  std::optional<runtime::EndStopReport> end_stops;
  // The live changes of the virtual laws, in the order the loop took them (written only when there
  // were any): {"id", "t_s", "ramp_s", "plunge": {"from", "to"}, "pitch": {...}}.
  std::vector<Json> live_changes;
};

// The `--summary` document (interfaces.md).
Json RunSummaryToJson(const RunSummary& summary);
// The reader: InputError naming `source` and the key for a missing or ill-typed field. Extra keys
// are ignored (results.json adds "summary_file").
RunSummary RunSummaryFromJson(const Json& j, const std::string& source);

}  // namespace vsds::bundle
