#pragma once
// The runtime loop. Per period:
//   Read sensors -> safety checks (watchdogs, envelopes, NaN) -> estimator (MESO) ->
//   reference F_s(q_hat, q_dot_hat) scaled by the soft start/stop -> force controller per DOF ->
//   limits (saturation, slew, NaN -> FAULT) -> Write voltages -> log record + in-memory trace.
// RuntimeLoop::Step() is the real-time part: no allocation, no exception, no printing (tested with
// a counting operator new). RunLoop() wraps it with the set-up, the timer and the teardown.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/control_law.h"
#include "runtime/log_writer.h"
#include "runtime/rig_backend.h"
#include "runtime/safety.h"
#include "runtime/timing.h"

namespace vsds::runtime {

struct LoopOptions {
  double rate_hz = 10000;  // loop rate (must equal the controller config's rate)
  double duration_s = 10;  // RUNNING time; then the ramped stop (ramp_down_s) and the end
  bool realtime = false;   // absolute-deadline timer; otherwise lock-step, as fast as possible
  RealtimeOptions realtime_options;
  double post_fault_s = 0.01;  // after a FAULT keep commanding zero (and logging) this long
  size_t trace_capacity = 0;   // in-memory trace samples for the summary; 0 = duration * rate + 1
  bool IsValid(std::string* error) const;
};

// What the summary needs, one sample per RUNNING period (preallocated; fills up, never grows).
struct RunTrace {
  std::vector<double> t_s;
  std::vector<double> q[2];         // true position when the rig knows it, else the encoders
  std::vector<double> measured[2];  // force_n / torque_nm
  std::vector<double> target[2];    // law_scale * F_s on the true state (what a spring would give)
  std::vector<double> law_scale;
  bool has_truth = false;
  size_t size() const { return t_s.size(); }
  void Reserve(size_t n);
};

// Everything the loop drives. Pointers are not owned; controllers[i] may not be null.
struct LoopComponents {
  RigBackend* rig = nullptr;
  StateEstimator* estimator = nullptr;
  ForceController* controllers[2] = {nullptr, nullptr};
  VirtualLaw laws[2];
  SafetySupervisor* safety = nullptr;
  LogWriter* log = nullptr;                         // optional
  const std::atomic<bool>* stop_request = nullptr;  // optional: set by SIGINT/SIGTERM
};

struct LoopResult {
  bool started = false;     // the rig started and the supervisor armed
  std::string start_error;  // why not
  uint64_t periods = 0;
  TimingStats timing;
  RealtimeSetupReport realtime_setup;
  SafetyState final_state = SafetyState::kSafe;
  FaultReason fault = FaultReason::kNone;
  double fault_time_s = 0;
  bool stopped_by_request = false;  // SIGINT/SIGTERM
  double stop_time_s = -1;          // when the ramped stop began
  uint64_t log_records_pushed = 0;
  RunTrace trace;
};

class RuntimeLoop {
 public:
  RuntimeLoop(const LoopOptions& options, const LoopComponents& components);

  // NOT real-time: starts the rig, arms the supervisor with `config_hash`, allocates the trace.
  bool Prepare(const std::string& config_hash, std::string* error);
  // Real-time safe: one period at loop time t = period_index / rate. `wake_latency_ns` is recorded.
  void Step(double wake_latency_ns) noexcept;
  // True when the run is over (duration + ramp done, or post-fault time elapsed).
  bool Finished() const noexcept;

  LoopResult& result() noexcept { return result_; }
  const SafetySupervisor& safety() const noexcept { return *c_.safety; }
  uint64_t period_index() const noexcept { return k_; }
  const LogRecord& last_record() const noexcept { return rec_; }

 private:
  LoopOptions options_;
  LoopComponents c_;
  double period_s_;
  uint64_t k_ = 0;
  bool estimator_initialized_ = false;
  SensorFrame frame_;
  LogRecord rec_;
  double scale_[2] = {0, 0};
  LoopResult result_;
};

// Runs the whole loop (Prepare, periods in lock-step or real time, rig Stop). Does not close the
// log. Lock-step waits for log space (no record is ever dropped); real time never waits and counts
// drops.
LoopResult RunLoop(const LoopOptions& options, const LoopComponents& components,
                   const std::string& config_hash);

}  // namespace vsds::runtime
