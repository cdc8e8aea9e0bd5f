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
  }
  return "UNKNOWN";
}

bool SafetyOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return fail("safety rate_hz must be > 0");
  if (!(ramp_up_s >= 0) || !(ramp_down_s >= 0)) return fail("safety ramp times must be >= 0");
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

void SafetySupervisor::Start(double t_s) noexcept {
  (void)t_s;
  if (state_ != SafetyState::kArmed) return;
  state_ = SafetyState::kRunning;
  ramp_t_s_ = 0;
  law_scale_ = options_.ramp_up_s > 0 ? 0 : 1;
}

void SafetySupervisor::RequestStop(double t_s) noexcept {
  if (state_ == SafetyState::kRunning) {
    state_ = SafetyState::kStopping;
    ramp_t_s_ = 0;
    ramp_from_ = law_scale_;
    stop_request_time_s_ = t_s;
  } else if (state_ == SafetyState::kArmed) {
    state_ = SafetyState::kSafe;
    stopped_ = true;
    stop_request_time_s_ = t_s;
  }
}

void SafetySupervisor::Fault(FaultReason reason, double t_s) noexcept {
  if (state_ == SafetyState::kFault) return;  // latched: the first reason is the cause
  state_ = SafetyState::kFault;
  fault_ = reason;
  fault_time_s_ = t_s;
  law_scale_ = 0;
}

bool SafetySupervisor::ResetFault() noexcept {
  if (state_ != SafetyState::kFault) return false;
  state_ = SafetyState::kSafe;
  fault_ = FaultReason::kNone;
  u_prev_v_[0] = u_prev_v_[1] = 0;
  have_sequence_ = false;
  stale_periods_ = frozen_periods_ = overrun_consecutive_ = overrun_total_ = 0;
  return true;
}

bool SafetySupervisor::CheckSensors(ReadStatus status, const SensorFrame& frame,
                                    const double q_measured[kDofs], double t_s) noexcept {
  if (state_ == SafetyState::kFault) return false;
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
      return false;
    }
  }
  if (std::fabs(frame.force_n) > options_.dof[0].force_max ||
      std::fabs(frame.torque_nm) > options_.dof[1].force_max) {
    Fault(FaultReason::kForceEnvelope, t_s);
    return false;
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

void SafetySupervisor::LimitCommand(const double u_raw_v[kDofs], double u_out_v[kDofs],
                                    double t_s) noexcept {
  // Ramp bookkeeping for the next period.
  if (state_ == SafetyState::kRunning) {
    ramp_t_s_ += period_s_;
    law_scale_ = options_.ramp_up_s > 0 ? SmoothStep(ramp_t_s_ / options_.ramp_up_s) : 1;
  } else if (state_ == SafetyState::kStopping) {
    ramp_t_s_ += period_s_;
    const double x = options_.ramp_down_s > 0 ? ramp_t_s_ / options_.ramp_down_s : 1;
    law_scale_ = ramp_from_ * (1 - SmoothStep(x));
    if (x >= 1) {
      law_scale_ = 0;
      state_ = SafetyState::kSafe;
      stopped_ = true;
    }
  }
  if (state_ == SafetyState::kFault) {
    u_out_v[0] = u_out_v[1] = 0;  // zero command in the same period, no slewing
    u_prev_v_[0] = u_prev_v_[1] = 0;
    return;
  }
  const bool active = state_ == SafetyState::kRunning || state_ == SafetyState::kStopping;
  // +-Inf would saturate to a plausible finite voltage: reject non-finite input before limiting.
  if (active && (!std::isfinite(u_raw_v[0]) || !std::isfinite(u_raw_v[1]))) {
    Fault(FaultReason::kNonFiniteCommand, t_s);
    u_out_v[0] = u_out_v[1] = 0;
    u_prev_v_[0] = u_prev_v_[1] = 0;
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
    return;
  }
  for (int i = 0; i < kDofs; ++i) u_out_v[i] = u_prev_v_[i] = u[i];
}

void SafetySupervisor::ReportOverrun(bool overrun, double t_s) noexcept {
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
