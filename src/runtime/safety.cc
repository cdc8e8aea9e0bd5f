#include "runtime/safety.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace vsds::runtime {

const char* FaultReasonName(FaultReason reason) noexcept {
  switch (reason) {
    case FaultReason::kNone:
      return "none";
    case FaultReason::kNonFiniteSensor:
      return "non_finite_sensor";
    case FaultReason::kNonFiniteEstimate:
      return "non_finite_estimate";
    case FaultReason::kNonFiniteCommand:
      return "non_finite_command";
    case FaultReason::kStaleSensor:
      return "stale_sensor";
    case FaultReason::kSequenceGap:
      return "sequence_gap";
    case FaultReason::kFrozenSensor:
      return "frozen_sensor";
    case FaultReason::kPositionEnvelope:
      return "position_envelope";
    case FaultReason::kForceEnvelope:
      return "force_envelope";
    case FaultReason::kOverrunConsecutive:
      return "overrun_consecutive";
    case FaultReason::kOverrunTotal:
      return "overrun_total";
    case FaultReason::kBackendIo:
      return "backend_io";
    case FaultReason::kConfigHashMismatch:
      return "config_hash_mismatch";
  }
  return "unknown";
}

const char* SafetyStateName(SafetyState state) noexcept {
  switch (state) {
    case SafetyState::kSafe:
      return "SAFE";
    case SafetyState::kArmed:
      return "ARMED";
    case SafetyState::kRunning:
      return "RUNNING";
    case SafetyState::kStopping:
      return "STOPPING";
    case SafetyState::kFault:
      return "FAULT";
    case SafetyState::kRestrained:
      return "RESTRAINED";
    case SafetyState::kReleasing:
      return "RELEASING";
  }
  return "UNKNOWN";
}

FaultReaction ReactionTo(FaultReason reason) noexcept {
  switch (reason) {
    case FaultReason::kNone:
      return FaultReaction::kNone;
    case FaultReason::kConfigHashMismatch:
      return FaultReaction::kRefuseToArm;
    // The sensors still tell the truth: the loop restrains the airfoil.
    case FaultReason::kPositionEnvelope:
    case FaultReason::kForceEnvelope:
    case FaultReason::kOverrunConsecutive:
    case FaultReason::kOverrunTotal:
      return FaultReaction::kRestrain;
    // No trustworthy measurement or no working controller/output: nothing can be regulated.
    case FaultReason::kNonFiniteSensor:
    case FaultReason::kNonFiniteEstimate:
    case FaultReason::kNonFiniteCommand:
    case FaultReason::kStaleSensor:
    case FaultReason::kSequenceGap:
    case FaultReason::kFrozenSensor:
    case FaultReason::kBackendIo:
      return FaultReaction::kZeroAndBrake;
  }
  return FaultReaction::kZeroAndBrake;  // an unknown code: the conservative reaction
}

const char* FaultReactionName(FaultReaction reaction) noexcept {
  switch (reaction) {
    case FaultReaction::kNone:
      return "none";
    case FaultReaction::kRefuseToArm:
      return "refuse_to_arm";
    case FaultReaction::kRestrain:
      return "restrain";
    case FaultReaction::kZeroAndBrake:
      return "zero_and_brake";
  }
  return "unknown";
}

const char* StopCauseName(StopCause cause) noexcept {
  switch (cause) {
    case StopCause::kNone:
      return "none";
    case StopCause::kDuration:
      return "duration";
    case StopCause::kSignal:
      return "signal";
    case StopCause::kOperator:
      return "operator";
    case StopCause::kFault:
      return "fault";
  }
  return "unknown";
}

const char* StopPathName(const StopRecord& stop) noexcept {
  if (stop.brake_s >= 0) return "zero_and_brake";
  if (stop.request_s >= 0) return "restrain";
  return "none";
}

bool SafetyOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return fail("safety rate_hz must be > 0");
  if (!(ramp_up_s >= 0) || !(ramp_down_s >= 0)) return fail("safety ramp times must be >= 0");
  if (!(wind_off_mps >= 0) || !std::isfinite(wind_off_mps))
    return fail("wind_off_mps must be a finite airspeed >= 0");
  static const char* kNames[kDofs] = {"plunge", "pitch"};
  for (int i = 0; i < kDofs; ++i) {
    const std::string why = dof[i].Validate();
    if (!why.empty()) return fail(std::string(kNames[i]) + " " + why);
  }
  if (stale_sensor_periods < 1) return fail("stale_sensor_periods must be >= 1");
  if (max_sequence_gap < 0) return fail("max_sequence_gap must be >= 1 (0: the stale budget)");
  if (frozen_sensor_periods < 0) return fail("frozen_sensor_periods must be >= 0");
  if (overrun_consecutive_max < 1 || overrun_total_max < 1)
    return fail("overrun budgets must be >= 1");
  return true;
}

SafetySupervisor::SafetySupervisor(const SafetyOptions& options)
    : options_(options),
      period_s_(1.0 / options.rate_hz),
      max_sequence_gap_(options.max_sequence_gap > 0 ? options.max_sequence_gap
                                                     : options.stale_sensor_periods) {}

bool SafetySupervisor::Arm(const std::string& config_hash, std::string* error) {
  if (state_ != SafetyState::kSafe) {
    *error = std::string("cannot arm from state ") + SafetyStateName(state_);
    return false;
  }
  if (options_.expected_config_hash.empty() || config_hash != options_.expected_config_hash) {
    *error = "config hash " + config_hash + " does not match the expected " +
             (options_.expected_config_hash.empty() ? std::string("(none)")
                                                    : options_.expected_config_hash);
    Fault(FaultReason::kConfigHashMismatch, 0);
    return false;
  }
  state_ = SafetyState::kArmed;
  return true;
}

bool SafetySupervisor::acting() const noexcept {
  return state_ == SafetyState::kRunning || state_ == SafetyState::kStopping ||
         state_ == SafetyState::kRestrained || state_ == SafetyState::kReleasing;
}

void SafetySupervisor::Start(double t_s) noexcept {
  (void)t_s;
  if (state_ != SafetyState::kArmed) return;
  state_ = SafetyState::kRunning;
  ramp_t_s_ = 0;
  // The restrain law holds the airfoil from the first period; the virtual law blends in.
  w_virtual_ = options_.ramp_up_s > 0 ? 0 : 1;
  w_restrain_ = 1 - w_virtual_;
}

void SafetySupervisor::BeginStop(double t_s, StopCause cause) noexcept {
  state_ = SafetyState::kStopping;
  ramp_t_s_ = 0;
  ramp_from_ = w_virtual_;
  stop_.cause = cause;
  stop_.request_s = t_s;
  if (stop_.tunnel_stop_s < 0) stop_.tunnel_stop_s = t_s;
}

void SafetySupervisor::RequestStop(double t_s, StopCause cause) noexcept {
  if (state_ == SafetyState::kRunning) {
    BeginStop(t_s, cause);
  } else if (state_ == SafetyState::kArmed) {
    state_ = SafetyState::kSafe;
    stopped_ = true;
    stop_.cause = cause;
    stop_.request_s = stop_.released_s = t_s;
  }
}

void SafetySupervisor::UpdateWind(double airspeed_mps, bool operator_says_wind_off,
                                  double t_s) noexcept {
  if (state_ != SafetyState::kRestrained) return;
  // NaN (no signal) compares false: only a reading or the operator releases the airfoil.
  if (operator_says_wind_off || airspeed_mps <= options_.wind_off_mps) {
    state_ = SafetyState::kReleasing;
    ramp_t_s_ = 0;
    stop_.wind_off_s = t_s;
  }
}

void SafetySupervisor::EnterFault(double t_s) noexcept {
  state_ = SafetyState::kFault;
  w_virtual_ = w_restrain_ = 0;
  if (stop_.brake_s < 0) stop_.brake_s = t_s;
  if (stop_.tunnel_stop_s < 0) stop_.tunnel_stop_s = t_s;
  if (stop_.request_s < 0) {
    stop_.request_s = t_s;
    stop_.cause = StopCause::kFault;
  }
}

void SafetySupervisor::Fault(FaultReason reason, double t_s) noexcept {
  if (state_ == SafetyState::kFault) return;  // latched: the first reason is the cause
  if (fault_ == FaultReason::kNone) {
    fault_ = reason;
    fault_time_s_ = t_s;
  }
  const FaultReaction reaction = ReactionTo(reason);
  if (reaction == FaultReaction::kRefuseToArm) {  // the rig was never driven: no stop to record
    state_ = SafetyState::kFault;
    w_virtual_ = w_restrain_ = 0;
    return;
  }
  if (reaction != FaultReaction::kRestrain || !acting()) {
    EnterFault(t_s);
  } else if (state_ == SafetyState::kRunning) {
    BeginStop(t_s, StopCause::kFault);
  }
  // STOPPING, RESTRAINED, RELEASING: already on the restrain path; the first reason stays.
}

bool SafetySupervisor::ResetFault() noexcept {
  const bool finished_with_fault = state_ == SafetyState::kSafe && fault_ != FaultReason::kNone;
  if (state_ != SafetyState::kFault && !finished_with_fault) return false;
  state_ = SafetyState::kSafe;
  fault_ = FaultReason::kNone;
  stop_ = StopRecord();
  stopped_ = false;
  u_prev_v_[0] = u_prev_v_[1] = 0;
  have_sequence_ = false;
  stale_periods_ = frozen_periods_ = overrun_consecutive_ = overrun_total_ = 0;
  return true;
}

bool SafetySupervisor::CheckSensors(ReadStatus status, const SensorFrame& frame,
                                    const double q_measured[kDofs], double t_s) noexcept {
  if (state_ == SafetyState::kFault) return false;
  // Restrain-class faults keep the loop acting, so their checks end in `return can_act()`.
  auto can_act = [this] { return state_ != SafetyState::kFault; };
  if (status == ReadStatus::kIoError) {
    Fault(FaultReason::kBackendIo, t_s);
    return false;
  }
  const bool is_new =
      status == ReadStatus::kNewSample && (!have_sequence_ || frame.sequence > last_sequence_);
  if (!is_new) {
    // Stale input leads to the safe state, never to "hold the last value" for long.
    if (++stale_periods_ > options_.stale_sensor_periods) {
      Fault(FaultReason::kStaleSensor, t_s);
      return false;
    }
  } else {
    // Samples the backend received but superseded (a burst drained at once) are not lost.
    if (have_sequence_ &&
        frame.sequence - last_sequence_ -
                std::min<uint64_t>(frame.superseded, frame.sequence - last_sequence_ - 1) >
            uint64_t(max_sequence_gap_)) {
      Fault(FaultReason::kSequenceGap, t_s);
      return false;
    }
    stale_periods_ = 0;
    if (options_.frozen_sensor_periods > 0 && have_sequence_ &&
        std::memcmp(&frame.force_n, &last_force_, sizeof(double)) == 0 &&
        std::memcmp(&frame.torque_nm, &last_torque_, sizeof(double)) == 0) {
      if (++frozen_periods_ >= options_.frozen_sensor_periods) {
        Fault(FaultReason::kFrozenSensor, t_s);
        return false;
      }
    } else {
      frozen_periods_ = 0;
    }
    have_sequence_ = true;
    last_sequence_ = frame.sequence;
    last_force_ = frame.force_n;
    last_torque_ = frame.torque_nm;
  }
  if (!std::isfinite(frame.force_n) || !std::isfinite(frame.torque_nm) ||
      !std::isfinite(q_measured[0]) || !std::isfinite(q_measured[1])) {
    Fault(FaultReason::kNonFiniteSensor, t_s);
    return false;
  }
  for (int i = 0; i < kDofs; ++i) {
    const Limits& l = options_.dof[i];
    if (q_measured[i] < l.position_min || q_measured[i] > l.position_max) {
      Fault(FaultReason::kPositionEnvelope, t_s);
      return can_act();
    }
  }
  if (std::fabs(frame.force_n) > options_.dof[0].force_max ||
      std::fabs(frame.torque_nm) > options_.dof[1].force_max) {
    Fault(FaultReason::kForceEnvelope, t_s);
    return can_act();
  }
  return true;
}

bool SafetySupervisor::CheckFinite(const double* values, int n, FaultReason reason,
                                   double t_s) noexcept {
  if (state_ == SafetyState::kFault) return false;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) {
      Fault(reason, t_s);
      return false;
    }
  }
  return true;
}

namespace {
// Raised-cosine ramp 0 -> 1 over x in [0, 1]: continuous slope at both ends, so the soft start does
// not kick the airfoil.
double SmoothStep(double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return 0.5 - 0.5 * std::cos(M_PI * x);
}
}  // namespace

void SafetySupervisor::AdvanceBlends(double t_s) noexcept {
  ramp_t_s_ += period_s_;
  if (state_ == SafetyState::kRunning) {
    w_virtual_ = options_.ramp_up_s > 0 ? SmoothStep(ramp_t_s_ / options_.ramp_up_s) : 1;
    w_restrain_ = 1 - w_virtual_;
  } else if (state_ == SafetyState::kStopping) {
    const double x = options_.ramp_down_s > 0 ? ramp_t_s_ / options_.ramp_down_s : 1;
    w_virtual_ = ramp_from_ * (1 - SmoothStep(x));
    w_restrain_ = 1 - w_virtual_;
    if (x >= 1) {
      w_virtual_ = 0;
      w_restrain_ = 1;
      state_ = SafetyState::kRestrained;
      stop_.restrained_s = t_s;
    }
  } else if (state_ == SafetyState::kRestrained) {
    w_virtual_ = 0;
    w_restrain_ = 1;
  } else if (state_ == SafetyState::kReleasing) {
    const double x = options_.ramp_down_s > 0 ? ramp_t_s_ / options_.ramp_down_s : 1;
    w_virtual_ = 0;
    w_restrain_ = 1 - SmoothStep(x);
    if (x >= 1) {
      w_restrain_ = 0;
      state_ = SafetyState::kSafe;
      stopped_ = true;
      stop_.released_s = t_s;
    }
  }
}

void SafetySupervisor::LimitCommand(const double u_raw_v[kDofs], DriveCommand* command,
                                    double t_s) noexcept {
  double* u_out_v = command->u_v;
  // The tunnel interlock is asserted from the first stop or fault on, and stays.
  command->tunnel_stop = stop_.tunnel_stop_s >= 0;
  command->brake = state_ == SafetyState::kFault;
  if (state_ == SafetyState::kFault) {
    u_out_v[0] = u_out_v[1] = 0;  // zero command in the same period, no slewing
    u_prev_v_[0] = u_prev_v_[1] = 0;
    return;
  }
  const bool active = acting();
  // +-Inf would saturate to a plausible finite voltage: reject non-finite input before limiting.
  if (active && (!std::isfinite(u_raw_v[0]) || !std::isfinite(u_raw_v[1]))) {
    Fault(FaultReason::kNonFiniteCommand, t_s);
    u_out_v[0] = u_out_v[1] = 0;
    u_prev_v_[0] = u_prev_v_[1] = 0;
    command->brake = command->tunnel_stop = true;
    return;
  }
  double u[kDofs];
  for (int i = 0; i < kDofs; ++i) {
    const Limits& l = options_.dof[i];
    double v = active ? u_raw_v[i] : 0.0;
    // Comparisons are false for NaN, so NaN passes through both limiters and is caught below.
    if (v > l.voltage_max_v)
      v = l.voltage_max_v;
    else if (v < -l.voltage_max_v)
      v = -l.voltage_max_v;
    const double max_step = l.slew_v_per_s * period_s_;
    const double dv = v - u_prev_v_[i];
    if (dv > max_step)
      v = u_prev_v_[i] + max_step;
    else if (dv < -max_step)
      v = u_prev_v_[i] - max_step;
    u[i] = v;
  }
  if (!std::isfinite(u[0]) || !std::isfinite(u[1])) {
    Fault(FaultReason::kNonFiniteCommand, t_s);
    u_out_v[0] = u_out_v[1] = 0;
    u_prev_v_[0] = u_prev_v_[1] = 0;
    command->brake = command->tunnel_stop = true;
    return;
  }
  for (int i = 0; i < kDofs; ++i) u_out_v[i] = u_prev_v_[i] = u[i];
  // Blend bookkeeping for the next period.
  AdvanceBlends(t_s);
}

void SafetySupervisor::ReportOverrun(bool overrun, double t_s) noexcept {
  if (!acting()) return;  // a stopped or faulted loop has no deadline budget to keep
  if (!overrun) {
    overrun_consecutive_ = 0;
    return;
  }
  ++overrun_total_;
  ++overrun_consecutive_;
  if (overrun_consecutive_ >= options_.overrun_consecutive_max) {
    Fault(FaultReason::kOverrunConsecutive, t_s);
  } else if (overrun_total_ >= options_.overrun_total_max) {
    Fault(FaultReason::kOverrunTotal, t_s);
  }
}

}  // namespace vsds::runtime
