#pragma once
// The runtime loop. Per period:
//   Read sensors -> safety checks (watchdogs, envelopes, NaN) -> estimator (MESO) ->
//   reference w_v F_virtual(q_hat, q_dot_hat) + w_r F_restrain(q_hat, q_dot_hat) with the
//   supervisor's blend weights -> force controller per DOF -> limits (saturation, slew, NaN ->
//   FAULT), brake and tunnel outputs -> Write -> log record + the summary's figures (metrics.h:
//   memory fixed at Prepare, whatever the duration) + the opt-in full in-memory trace.
// RuntimeLoop::Step() is the real-time part: no allocation, no exception, no printing (tested with
// a counting operator new). RunLoop() wraps it with the set-up, the timer and the teardown.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "common/velocity_gain_correction.h"
#include "runtime/control_law.h"
#include "runtime/encoder_cell.h"
#include "runtime/log_writer.h"
#include "runtime/metrics.h"
#include "runtime/param_slot.h"
#include "runtime/rig_backend.h"
#include "runtime/safety.h"
#include "runtime/timing.h"

namespace vsds::runtime {

struct LoopOptions {
  double rate_hz = 10000;  // loop rate (must equal the controller config's rate)
  double duration_s = 10;  // RUNNING time; then the stop sequence (safety.h) and the end
  bool realtime = false;   // absolute-deadline timer; otherwise lock-step, as fast as possible
  RealtimeOptions realtime_options;
  double post_fault_s = 0.01;  // after a FAULT keep commanding zero (and logging) this long
  // The summary's figures (metrics.h): tracking skips the soft-start ramp (skip_s); the tail they
  // keep is sized from the duration, the rate and the analysis window (at most max_analysis_s).
  MetricsOptions metrics;
  // Opt-in full in-memory trace (LoopResult::trace) of the first this many RUNNING periods, for
  // short in-process runs that analyse every sample (the sweep's modal fit, tests); 0 = none.
  // At most kMaxFullTraceSamples (Prepare refuses more): longer runs read the streamed log.
  size_t full_trace_samples = 0;
  // The airfoil is "at rest" within these of the rest position q = 0 (plunge m, pitch rad): 1 mm
  // and 0.5 deg, a tenth of the source's smallest LCO amplitudes.
  double rest_tolerance[2] = {1e-3, 0.5 * 3.14159265358979323846 / 180};
  // Live changes of the virtual laws a run records (LoopResult::live_changes, preallocated); the
  // writer of LoopComponents::live_changes accepts no more than this many.
  size_t max_live_changes = 256;
  // What the observer is fed from the encoder counts (encoder_cell.h): the counts' values, or the
  // sub-count estimate in each count's cell (the rig backend says how its encoders quantize).
  EncoderInterpolation encoder_interpolation = EncoderInterpolation::kNone;
  // Cutoff of the observer's velocity gain correction (common/velocity_gain_correction.h), Hz; 0:
  // off (the observer's velocity as it is). At most a quarter of the loop rate.
  double velocity_gain_correction_hz = 0.0;
  bool IsValid(std::string* error) const;
};

// The full trace's cap: 600 s at 10 kHz, 8 columns of doubles = 384 MB.
constexpr size_t kMaxFullTraceSamples = 6000001;
// The samples the full trace of a duration_s run at rate_hz holds (one at t = 0 and one per
// period), as a double so that an absurd duration compares instead of overflowing; and whether
// they fit kMaxFullTraceSamples. The callers that size a trace (vsds run, vsds sweep) check it
// before they write anything.
double FullTraceSamples(double duration_s, double rate_hz);
bool FullTraceFits(double duration_s, double rate_hz);

// Everything the loop drives. Pointers are not owned; controllers[i] may not be null.
struct LoopComponents {
  RigBackend* rig = nullptr;
  StateEstimator* estimator = nullptr;
  ForceController* controllers[2] = {nullptr, nullptr};
  VirtualLaw laws[2];
  // The restrain law (controller config), anchored where the airfoil is at the first period (a
  // run starts by holding it there, then releases it into the virtual law: the scenario's initial
  // state is the classic hold-and-release tap) and moved to the rest position q = 0 during the
  // stop's blend, in step with the virtual law's weight, so the stop ends holding q = 0.
  VirtualLaw restrain[2];
  SafetySupervisor* safety = nullptr;
  LogWriter* log = nullptr;                         // optional
  const std::atomic<bool>* stop_request = nullptr;  // optional: set by SIGINT/SIGTERM
  // Optional: the operator's "the wind is off" (SIGUSR1 in `vsds run`), for rigs without an
  // airspeed signal.
  const std::atomic<bool>* wind_off_confirmed = nullptr;
  // Optional: the live side (src/monitor). Changes of the virtual laws, taken once per period and
  // ramped in (param_slot.h); the operator's stop (StopCause::kOperator) and wind-off confirmation.
  ParamSlot* live_changes = nullptr;
  // Optional: changes taken at their periods instead (a replay; sorted by period, not owned).
  const std::vector<ScheduledChange>* scheduled_changes = nullptr;
  const std::atomic<bool>* operator_stop = nullptr;
  const std::atomic<bool>* operator_wind_off = nullptr;
};

// The airfoil's motion from the stop request on (true state when the rig knows it, else encoders).
struct StopMotion {
  double peak_abs_q[2] = {0, 0};    // largest |h|, |alpha| after the stop request
  double last_outside_rest_s = -1;  // last time |q| exceeded the rest tolerance (-1: never)
  double at_rest_after_s = -1;      // last_outside_rest_s - stop request (0: at rest throughout)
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
  StopRecord stop;            // the stop sequence (safety.h)
  StopMotion stop_motion;     // what the airfoil did meanwhile
  uint64_t held_periods = 0;  // periods in RESTRAINED (waiting for the wind to go off)
  uint64_t log_records_pushed = 0;
  std::vector<LiveChangeEvent> live_changes;  // in the order taken (capacity max_live_changes)
  StreamingFigures figures;                   // every RUNNING period, in memory fixed at Prepare
  bool has_truth = false;  // the figures' q is the true state (else the encoders)
  RunTrace trace;          // the first LoopOptions::full_trace_samples RUNNING periods (opt-in)
};

class RuntimeLoop {
 public:
  RuntimeLoop(const LoopOptions& options, const LoopComponents& components);

  // NOT real-time: starts the rig, arms the supervisor with `config_hash`, allocates the figures'
  // tail and the opt-in full trace.
  bool Prepare(const std::string& config_hash, std::string* error);
  // Real-time safe: one period at loop time t = period_index / rate. `wake_latency_ns` is recorded.
  void Step(double wake_latency_ns) noexcept;
  // True when the run is over (the stop sequence done, or post-fault time elapsed).
  bool Finished() const noexcept;

  LoopResult& result() noexcept { return result_; }
  const SafetySupervisor& safety() const noexcept { return *c_.safety; }
  uint64_t period_index() const noexcept { return k_; }
  const LogRecord& last_record() const noexcept { return rec_; }
  // The virtual law of DOF i in effect (after the live changes and their ramps so far).
  const VirtualLaw& law(int i) const noexcept { return c_.laws[i]; }

 private:
  LoopOptions options_;
  LoopComponents c_;
  double period_s_;
  uint64_t k_ = 0;
  bool estimator_initialized_ = false;
  SensorFrame frame_;
  LogRecord rec_;
  double scale_[2] = {0, 0};
  EncoderCellEstimate cells_[2];                   // options_.encoder_interpolation == kCell
  VelocityGainCorrection velocity_correction_[2];  // options_.velocity_gain_correction_hz > 0
  double q_hat_prev_[2] = {0, 0}, q_dot_hat_prev_[2] = {0, 0};  // the estimate one period ago
  void ObserverInput(double q[2]) noexcept;
  LoopResult result_;
  void TrackStopMotion(double t, const double q[2]) noexcept;
  void MoveRestrainAnchor() noexcept;
  void TakeLiveChange(double t) noexcept;
  LawChange change_;         // the change being ramped in (or the last one)
  VirtualLaw ramp_from_[2];  // laws in effect when it was taken
  uint64_t ramp_start_k_ = 0, ramp_periods_ = 0;
  bool ramping_ = false;
  size_t next_scheduled_ = 0;       // in scheduled_changes
  double anchor_[2] = {0, 0};       // restrain law's rest position now
  double anchor_stop_[2] = {0, 0};  // ... when the stop blend began
  double w_virtual_stop_ = -1;      // virtual weight when the stop blend began (-1: not yet)
};

// Runs the whole loop (Prepare, periods in lock-step or real time, rig Stop). Does not close the
// log. Lock-step waits for log space (no record is ever dropped); real time never waits and counts
// drops.
LoopResult RunLoop(const LoopOptions& options, const LoopComponents& components,
                   const std::string& config_hash);

}  // namespace vsds::runtime
