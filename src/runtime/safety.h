#pragma once
// Safety supervisor of the runtime: the state machine every period passes through, the command
// limiters and the watchdogs. Modeled on LinuxCNC's estop_latch (start faulted/safe, latch every
// fault, leave FAULT only on an explicit reset) and limit3 (saturation and slew limits that keep
// NaN as NaN so a non-finite command is caught instead of turned into a plausible number).
//
// On a VSDS the drives are the springs (system.md 7.2): zero volts with the wind on releases the
// airfoil into flutter or into its end stops. So every stop, and every fault in which the sensors
// can still be trusted, ends in the RESTRAIN law (a stiff, well-damped spring to the rest position,
// designed and checked by `vsds synthesize`), held until the wind is off:
//
//   SAFE --Arm(hash ok)--> ARMED --Start()--> RUNNING (restrain law blended into the virtual law)
//   RUNNING --stop (duration, signal, operator) or restrain-class fault--> STOPPING
//   STOPPING (virtual law blended into the restrain law; tunnel stop requested) --> RESTRAINED
//   RESTRAINED (restrain law held) --airspeed <= wind_off_mps, or the operator says so--> RELEASING
//   RELEASING (restrain law ramped to zero, wind off) --> SAFE
//   any state --zero-and-brake fault--> FAULT (latched; zero volts, brake and tunnel stop in the
//   same period; ResetFault() -> SAFE)
//
// The reference force is virtual_weight() * F_virtual + restrain_weight() * F_restrain; the two
// weights always sum to 1 from Start() until RELEASING, so no blend passes through zero stiffness.
// All per-period methods are real-time safe (noexcept, no allocation, no printing).
#include <cstdint>
#include <string>

#include "common/limits.h"
#include "runtime/rig_backend.h"

namespace vsds::runtime {

// Stable numbers: they appear in logs.
enum class SafetyState : int32_t {
  kSafe = 0,
  kArmed = 1,
  kRunning = 2,
  kStopping = 3,    // blending the virtual law into the restrain law
  kFault = 4,       // zero volts + brake: the loop cannot act
  kRestrained = 5,  // restrain law held while the wind may be on
  kReleasing = 6,   // wind off: the restrain law ramps out
};

// Reason codes of a fault (stable numbers: they appear in logs).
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
constexpr int kFaultReasonCount = 13;

// What the supervisor does about a fault: the fault classes (README's safety table).
enum class FaultReaction : int32_t {
  kNone = 0,
  kRefuseToArm = 1,   // before the run: the rig is never driven
  kRestrain = 2,      // the sensors are trustworthy: blend into the restrain law, hold, release
  kZeroAndBrake = 3,  // the loop cannot act (sensor lost, NaN, I/O): zero volts, brake, tunnel stop
};
FaultReaction ReactionTo(FaultReason reason) noexcept;
// True when the loop can still act after `reason` (its reaction is kRestrain).
inline bool LoopCanAct(FaultReason reason) noexcept {
  return ReactionTo(reason) == FaultReaction::kRestrain;
}

// Why the run left RUNNING (stable numbers).
enum class StopCause : int32_t { kNone = 0, kDuration = 1, kSignal = 2, kOperator = 3, kFault = 4 };

// The stop sequence as it happened, loop times in s (-1: did not happen).
struct StopRecord {
  StopCause cause = StopCause::kNone;
  double request_s = -1;      // left RUNNING (blend into the restrain law began)
  double restrained_s = -1;   // restrain law fully engaged (RESTRAINED)
  double wind_off_s = -1;     // wind off seen or confirmed (RELEASING began)
  double released_s = -1;     // restrain law ramped out (SAFE)
  double brake_s = -1;        // brake engaged (FAULT: the loop could not act)
  double tunnel_stop_s = -1;  // tunnel interlock asserted
};

// "stale_sensor", "position_envelope", ... (static strings, real-time safe).
const char* FaultReasonName(FaultReason reason) noexcept;
const char* SafetyStateName(SafetyState state) noexcept;
const char* FaultReactionName(FaultReaction reaction) noexcept;
const char* StopCauseName(StopCause cause) noexcept;
// "restrain" (ended in the restrain law), "zero_and_brake" or "none" (no stop began).
const char* StopPathName(const StopRecord& stop) noexcept;

constexpr int kDofs = 2;  // [plunge, pitch]

struct SafetyOptions {
  double rate_hz = 10000;    // loop rate: converts slew limits and ramp times to periods
  double ramp_up_s = 0.5;    // blend from the restrain law into the virtual law after Start()
  double ramp_down_s = 0.5;  // blend back into the restrain law, and its release when wind is off
  // Airspeed at or below which the wind counts as off (the restrain law may then be released).
  double wind_off_mps = 0.5;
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
  // ARMED -> RUNNING at time t_s with the restrain law fully engaged; the blend into the virtual
  // law begins. No effect in other states.
  void Start(double t_s) noexcept;
  // RUNNING -> STOPPING (blend into the restrain law). Safe to call every period; idempotent.
  void RequestStop(double t_s, StopCause cause) noexcept;
  // The wind-off condition, once per period: the measured airspeed (NaN: no signal) and the
  // operator's confirmation. RESTRAINED -> RELEASING when either says the wind is off.
  void UpdateWind(double airspeed_mps, bool operator_says_wind_off, double t_s) noexcept;
  // Latches a fault (first reason wins) and reacts by its class (ReactionTo). Real-time safe.
  void Fault(FaultReason reason, double t_s) noexcept;
  // FAULT (or a finished stop with a latched fault) -> SAFE, the explicit reset edge. Returns
  // false when there is nothing to reset or the supervisor is still acting.
  bool ResetFault() noexcept;

  // Per period, in this order: CheckSensors, CheckFinite (estimates), UpdateWind, [controllers],
  // LimitCommand, ReportOverrun. Each returns whether the loop can still act (false in FAULT).
  bool CheckSensors(ReadStatus status, const SensorFrame& frame, const double q_measured[kDofs],
                    double t_s) noexcept;
  bool CheckFinite(const double* values, int n, FaultReason reason, double t_s) noexcept;
  // Saturation, slew limit, non-finite check; zero in FAULT, slewed to zero in SAFE/ARMED. Sets
  // the brake and tunnel outputs of *command. Advances the blends by one period.
  void LimitCommand(const double u_raw_v[kDofs], DriveCommand* command, double t_s) noexcept;
  // Overrun budget accounting for the period just finished.
  void ReportOverrun(bool overrun, double t_s) noexcept;

  SafetyState state() const noexcept { return state_; }
  // The controllers run and their commands reach the rig (RUNNING to RELEASING).
  bool acting() const noexcept;
  FaultReason fault() const noexcept { return fault_; }
  double fault_time_s() const noexcept { return fault_time_s_; }
  double virtual_weight() const noexcept { return w_virtual_; }
  double restrain_weight() const noexcept { return w_restrain_; }
  // True once a stop sequence has completed (state back to SAFE after RUNNING).
  bool stopped() const noexcept { return stopped_; }
  const StopRecord& stop() const noexcept { return stop_; }
  const SafetyOptions& options() const noexcept { return options_; }

 private:
  void BeginStop(double t_s, StopCause cause) noexcept;
  void EnterFault(double t_s) noexcept;
  void AdvanceBlends(double t_s) noexcept;

  SafetyOptions options_;
  double period_s_;
  SafetyState state_ = SafetyState::kSafe;
  FaultReason fault_ = FaultReason::kNone;
  double fault_time_s_ = 0;
  double w_virtual_ = 0, w_restrain_ = 0;
  double ramp_t_s_ = 0;   // time into the current blend
  double ramp_from_ = 0;  // virtual weight at the start of the stop blend
  bool stopped_ = false;
  StopRecord stop_;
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
