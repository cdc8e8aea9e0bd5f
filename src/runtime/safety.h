#pragma once
// Safety supervisor of the runtime: the state machine every period passes through, the command
// limiters and the watchdogs. Modeled on LinuxCNC's estop_latch (start faulted/safe, latch every
// fault, leave FAULT only on an explicit reset) and limit3 (saturation and slew limits that keep
// NaN as NaN so a non-finite command is caught instead of turned into a plausible number).
//
//   SAFE --Arm(hash ok)--> ARMED --Start()--> RUNNING --RequestStop()--> STOPPING --ramp done-->
//   SAFE
//     any state --fault--> FAULT (latched; zero command in the same period; ResetFault() -> SAFE)
//
// In RUNNING the virtual stiffness/damping are multiplied by law_scale(), which ramps 0 -> 1 over
// ramp_up_s after Start() and 1 -> 0 over ramp_down_s after RequestStop() (soft start/stop).
// All per-period methods are real-time safe (noexcept, no allocation, no printing).
#include <cstdint>
#include <string>

#include "common/limits.h"
#include "runtime/rig_backend.h"

namespace vsds::runtime {

enum class SafetyState : int32_t { kSafe = 0, kArmed = 1, kRunning = 2, kStopping = 3, kFault = 4 };

// Reason codes of a FAULT (stable numbers: they appear in logs).
enum class FaultReason : int32_t {
  kNone = 0,
  kNonFiniteSensor = 1,      // NaN/Inf from a sensor
  kNonFiniteEstimate = 2,    // NaN/Inf in the observer state or the reference
  kNonFiniteCommand = 3,     // NaN/Inf from a controller (caught after the limiters)
  kStaleSensor = 4,          // no new sample for more than stale_sensor_periods periods
  kSequenceGap = 5,          // sample sequence jumped by more than max_sequence_gap
  kFrozenSensor = 6,         // new samples but bit-identical force and torque for too long
  kPositionEnvelope = 7,     // h or alpha outside [position_min, position_max]
  kForceEnvelope = 8,        // |force| or |torque| above force_max
  kOverrunConsecutive = 9,   // overrun budget: N consecutive
  kOverrunTotal = 10,        // overrun budget: M in total
  kBackendIo = 11,           // the rig backend reported an I/O error
  kConfigHashMismatch = 12,  // config content hash differs from the expected one: arming refused
};

// "stale_sensor", "position_envelope", ... (static strings, real-time safe).
const char* FaultReasonName(FaultReason reason) noexcept;
const char* SafetyStateName(SafetyState state) noexcept;

constexpr int kDofs = 2;  // [plunge, pitch]

struct SafetyOptions {
  double rate_hz = 10000;    // loop rate: converts slew limits and ramp times to periods
  double ramp_up_s = 0.5;    // soft start of the virtual laws after Start()
  double ramp_down_s = 0.5;  // soft stop after RequestStop()
  // Per DOF [plunge, pitch] (common/limits.h; the run takes them from the controller config).
  Limits dof[kDofs] = {DefaultPlungeLimits(), DefaultPitchLimits()};
  int stale_sensor_periods = 20;  // consecutive periods without a new sample before FAULT (2 ms)
  // Largest accepted jump of the sample sequence (lost samples + 1), not counting samples the
  // backend received and superseded (SensorFrame::superseded). 0 = stale_sensor_periods: losing
  // that many samples in a row is the same loss of information as that many stale periods.
  int max_sequence_gap = 0;
  int frozen_sensor_periods = 0;     // bit-identical force AND torque this long -> FAULT; 0 = off
                                     // (off by default: a quiet quantized transducer may repeat)
  int overrun_consecutive_max = 10;  // this many overruns in a row -> FAULT
  int overrun_total_max = 1000;      // this many overruns in total -> FAULT
  std::string expected_config_hash;  // Arm() refuses any other hash; empty = refuse all
  bool IsValid(std::string* error) const;
};

class SafetySupervisor {
 public:
  explicit SafetySupervisor(const SafetyOptions& options);

  // NOT real-time: SAFE -> ARMED when `config_hash` equals the expected hash (FAULT
  // kConfigHashMismatch otherwise, with the reason in *error).
  bool Arm(const std::string& config_hash, std::string* error);
  // ARMED -> RUNNING at time t_s; the soft-start ramp begins. No effect in other states.
  void Start(double t_s) noexcept;
  // RUNNING -> STOPPING (ramped stop). Safe to call every period; idempotent.
  void RequestStop(double t_s) noexcept;
  // Latches a FAULT (first reason wins). Real-time safe.
  void Fault(FaultReason reason, double t_s) noexcept;
  // FAULT -> SAFE (the explicit reset edge). Returns false when not in FAULT.
  bool ResetFault() noexcept;

  // Per period, in this order: CheckSensors, CheckFinite (estimates), [controllers], LimitCommand,
  // ReportOverrun. Each returns false once the supervisor is in FAULT.
  bool CheckSensors(ReadStatus status, const SensorFrame& frame, const double q_measured[kDofs],
                    double t_s) noexcept;
  bool CheckFinite(const double* values, int n, FaultReason reason, double t_s) noexcept;
  // Saturation, slew limit, non-finite check; zero in FAULT, slewed to zero in SAFE/ARMED.
  // Advances the soft start/stop ramp by one period.
  void LimitCommand(const double u_raw_v[kDofs], double u_out_v[kDofs], double t_s) noexcept;
  // Overrun budget accounting for the period just finished.
  void ReportOverrun(bool overrun, double t_s) noexcept;

  SafetyState state() const noexcept { return state_; }
  FaultReason fault() const noexcept { return fault_; }
  double fault_time_s() const noexcept { return fault_time_s_; }
  double law_scale() const noexcept { return law_scale_; }
  // True once a ramped stop has completed (state back to SAFE after RUNNING).
  bool stopped() const noexcept { return stopped_; }
  double stop_request_time_s() const noexcept { return stop_request_time_s_; }
  const SafetyOptions& options() const noexcept { return options_; }

 private:
  SafetyOptions options_;
  double period_s_;
  SafetyState state_ = SafetyState::kSafe;
  FaultReason fault_ = FaultReason::kNone;
  double fault_time_s_ = 0;
  double law_scale_ = 0;
  double ramp_t_s_ = 0;   // time into the current ramp
  double ramp_from_ = 0;  // scale at the start of the stop ramp
  bool stopped_ = false;
  double stop_request_time_s_ = -1;
  double u_prev_v_[kDofs] = {0, 0};
  bool have_sequence_ = false;
  uint64_t last_sequence_ = 0;
  int stale_periods_ = 0;
  int max_sequence_gap_ = 0;  // the effective budget (options or the stale budget)
  int frozen_periods_ = 0;
  double last_force_ = 0, last_torque_ = 0;
  int overrun_consecutive_ = 0;
  int overrun_total_ = 0;
};

}  // namespace vsds::runtime
