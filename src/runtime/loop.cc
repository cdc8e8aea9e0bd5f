#include "runtime/loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace vsds::runtime {

bool LoopOptions::IsValid(std::string* error) const {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
    *error = "rate_hz must be > 0";
    return false;
  }
  if (!(duration_s > 0) || !std::isfinite(duration_s)) {
    *error = "duration must be > 0 s";
    return false;
  }
  if (!(post_fault_s >= 0)) {
    *error = "post_fault_s must be >= 0";
    return false;
  }
  if (full_trace_samples > kMaxFullTraceSamples) {
    *error = "a full in-memory trace of " + std::to_string(full_trace_samples) +
             " samples is more than the " + std::to_string(kMaxFullTraceSamples) +
             " it holds (600 s at 10 kHz); read the streamed log instead";
    return false;
  }
  if (!(velocity_gain_correction_hz >= 0) || !(velocity_gain_correction_hz <= rate_hz / 4)) {
    *error = "velocity_gain_correction_hz must be in [0, rate_hz / 4]";
    return false;
  }
  return realtime_options.IsValid(error);
}

double FullTraceSamples(double duration_s, double rate_hz) {
  return std::ceil(duration_s * rate_hz) + 1;
}

bool FullTraceFits(double duration_s, double rate_hz) {
  return FullTraceSamples(duration_s, rate_hz) <= double(kMaxFullTraceSamples);
}

RuntimeLoop::RuntimeLoop(const LoopOptions& options, const LoopComponents& components)
    : options_(options), c_(components), period_s_(1.0 / options.rate_hz) {
  VSDS_CHECK(c_.rig && c_.estimator && c_.controllers[0] && c_.controllers[1] && c_.safety,
             "RuntimeLoop: missing component");
}

bool RuntimeLoop::Prepare(const std::string& config_hash, std::string* error) {
  if (!options_.IsValid(error)) return false;
  // Arm first: a wrong config never touches the rig.
  if (!c_.safety->Arm(config_hash, error)) {
    result_.final_state = c_.safety->state();
    result_.fault = c_.safety->fault();
    return false;
  }
  if (!c_.rig->Start(error)) return false;
  scale_[0] = c_.rig->plunge_m_per_count();
  scale_[1] = c_.rig->pitch_rad_per_count();
  if (!(scale_[0] > 0) || !(scale_[1] > 0)) {
    *error = c_.rig->Describe() + ": encoder scale factors must be > 0";
    return false;
  }
  for (int i = 0; i < 2; ++i) {
    cells_[i].Configure(scale_[i], c_.rig->encoder_quantization(i), options_.rate_hz);
    velocity_correction_[i].Configure(options_.velocity_gain_correction_hz, options_.rate_hz);
  }
  // RUNNING lasts duration_s: at most this many samples (a NaN or huge product was refused above).
  const double planned = FullTraceSamples(options_.duration_s, options_.rate_hz);
  const size_t tail = StreamingFigures::TailCapacity(
      planned < 1e18 ? size_t(planned) : size_t(1e18), options_.rate_hz, options_.metrics);
  result_.figures.Reset(tail, options_.metrics.skip_s);
  result_.trace.Reserve(options_.full_trace_samples);
  result_.live_changes.reserve(options_.max_live_changes);
  c_.controllers[0]->Reset();
  c_.controllers[1]->Reset();
  c_.safety->Start(0);
  result_.started = true;
  return true;
}

void RuntimeLoop::TrackStopMotion(double t, const double q[2]) noexcept {
  StopMotion& m = result_.stop_motion;
  bool outside = false;
  for (int i = 0; i < 2; ++i) {
    const double a = std::fabs(q[i]);
    if (a > m.peak_abs_q[i]) m.peak_abs_q[i] = a;
    if (!(a <= options_.rest_tolerance[i])) outside = true;  // NaN counts as not at rest
  }
  if (outside) m.last_outside_rest_s = t;
  const double request = c_.safety->stop().request_s;
  m.at_rest_after_s =
      m.last_outside_rest_s < 0 ? 0 : std::max(0.0, m.last_outside_rest_s - request);
}

void RuntimeLoop::MoveRestrainAnchor() noexcept {
  const SafetySupervisor& s = *c_.safety;
  if (s.stop().request_s < 0 || s.state() == SafetyState::kFault) return;
  if (w_virtual_stop_ < 0) {
    w_virtual_stop_ = s.virtual_weight();
    anchor_stop_[0] = anchor_[0];
    anchor_stop_[1] = anchor_[1];
  }
  // The anchor reaches q = 0 exactly when the virtual law's weight reaches 0: no force step.
  // A stop in the very first period (virtual weight 0) keeps holding where the airfoil was.
  const double f = w_virtual_stop_ > 0 ? s.virtual_weight() / w_virtual_stop_ : 1.0;
  anchor_[0] = anchor_stop_[0] * f;
  anchor_[1] = anchor_stop_[1] * f;
}

void RuntimeLoop::TakeLiveChange(double t) noexcept {
  bool taken = c_.live_changes != nullptr && c_.live_changes->TryTake(&change_);
  const std::vector<ScheduledChange>* schedule = c_.scheduled_changes;
  if (!taken && schedule != nullptr && next_scheduled_ < schedule->size() &&
      (*schedule)[next_scheduled_].period == k_) {
    change_ = (*schedule)[next_scheduled_++].change;
    taken = true;
  }
  if (taken) {
    LiveChangeEvent e;
    e.id = change_.id;
    e.t_s = t;
    e.ramp_s = change_.ramp_s;
    for (int i = 0; i < 2; ++i) {
      ramp_from_[i] = c_.laws[i];
      e.from[i] = c_.laws[i];
      e.to[i] = change_.target[i];
    }
    // The writer accepts no more than max_live_changes: push_back stays within the reservation.
    if (result_.live_changes.size() < result_.live_changes.capacity()) {
      result_.live_changes.push_back(e);
    }
    ramp_start_k_ = k_;
    ramp_periods_ = uint64_t(std::max(1.0, std::round(change_.ramp_s * options_.rate_hz)));
    ramping_ = true;
    rec_.live_change = int64_t(change_.id);
  }
  if (!ramping_) return;
  // Period k of the ramp applies the fraction (k + 1) / N: the target is in effect in period N - 1.
  const double s = std::min(1.0, double(k_ - ramp_start_k_ + 1) / double(ramp_periods_));
  for (int i = 0; i < 2; ++i) c_.laws[i] = BlendLaws(ramp_from_[i], change_.target[i], s);
  if (s >= 1.0) {
    for (int i = 0; i < 2; ++i) c_.laws[i] = change_.target[i];  // exactly, not 1e-16 off
    ramping_ = false;
  }
}

void RuntimeLoop::ObserverInput(double q[2]) noexcept {
  if (options_.encoder_interpolation != EncoderInterpolation::kCell) return;
  for (int i = 0; i < 2; ++i) {
    q[i] = cells_[i].Position(frame_.encoder_counts[i], q_hat_prev_[i], q_dot_hat_prev_[i]);
  }
}

void RuntimeLoop::Step(double wake_latency_ns) noexcept {
  const int64_t t0 = MonotonicNowNs();
  const double t = double(k_) * period_s_;
  SafetySupervisor& safety = *c_.safety;
  if (c_.stop_request != nullptr && c_.stop_request->load(std::memory_order_relaxed)) {
    safety.RequestStop(t, StopCause::kSignal);
  }
  if (c_.operator_stop != nullptr && c_.operator_stop->load(std::memory_order_relaxed)) {
    safety.RequestStop(t, StopCause::kOperator);
  }
  if (t >= options_.duration_s) safety.RequestStop(t, StopCause::kDuration);
  TakeLiveChange(t);

  const ReadStatus status = c_.rig->Read(&frame_);
  double q_meas[2] = {double(frame_.encoder_counts[0]) * scale_[0],
                      double(frame_.encoder_counts[1]) * scale_[1]};
  const double measured[2] = {frame_.force_n, frame_.torque_nm};
  bool ok = safety.CheckSensors(status, frame_, q_meas, t);

  const int64_t tc0 = MonotonicNowNs();
  double q_hat[2] = {q_meas[0], q_meas[1]}, q_dot_hat[2] = {0, 0}, ref[2] = {0, 0};
  double u_raw[2] = {0, 0};
  if (ok) {
    double q_obs[2] = {q_meas[0], q_meas[1]};
    ObserverInput(q_obs);
    if (!estimator_initialized_) {
      c_.estimator->Reset(q_obs);
      estimator_initialized_ = true;
      anchor_[0] = q_meas[0];
      anchor_[1] = q_meas[1];
    }
    MoveRestrainAnchor();
    c_.estimator->Step(q_obs);
    c_.estimator->Estimate(q_hat, q_dot_hat);
    for (int i = 0; i < 2; ++i) {
      q_hat_prev_[i] = q_hat[i];
      // The cell estimate predicts with the observer's own velocity; the law reads the corrected.
      q_dot_hat_prev_[i] = q_dot_hat[i];
      q_dot_hat[i] = velocity_correction_[i].Correct(q_hat[i], q_dot_hat[i]);
    }
    const double wv = safety.virtual_weight(), wr = safety.restrain_weight();
    for (int i = 0; i < 2; ++i) {
      ref[i] = wv * c_.laws[i].Force(q_hat[i], q_dot_hat[i]) +
               wr * c_.restrain[i].Force(q_hat[i] - anchor_[i], q_dot_hat[i]);
    }
    const double est[6] = {q_hat[0], q_hat[1], q_dot_hat[0], q_dot_hat[1], ref[0], ref[1]};
    ok = safety.CheckFinite(est, 6, FaultReason::kNonFiniteEstimate, t);
    const bool wind_off =
        (c_.wind_off_confirmed != nullptr &&
         c_.wind_off_confirmed->load(std::memory_order_relaxed)) ||
        (c_.operator_wind_off != nullptr && c_.operator_wind_off->load(std::memory_order_relaxed));
    safety.UpdateWind(frame_.airspeed_mps, wind_off, t);
    if (ok && safety.acting()) {
      for (int i = 0; i < 2; ++i) {
        u_raw[i] = c_.controllers[i]->StepWithVelocity(ref[i], measured[i], q_dot_hat[i]);
      }
    }
  }
  const int64_t tc1 = MonotonicNowNs();
  const double wv = safety.virtual_weight(), wr = safety.restrain_weight();  // of this period
  DriveCommand cmd;
  safety.LimitCommand(u_raw, &cmd, t);
  // A failed write is a FAULT; the zero command with the brake goes out with the next write (one
  // write per period: a second one would advance a lock-step rig by an extra period).
  if (c_.rig->Write(cmd) != WriteStatus::kOk) safety.Fault(FaultReason::kBackendIo, t);
  const int64_t t1 = MonotonicNowNs();
  // After the limiter and the write: a fault they found shows in this period's row.
  const SafetyState state_now = safety.state();

  const double qt[2] = {frame_.has_truth ? frame_.truth_h_m : q_meas[0],
                        frame_.has_truth ? frame_.truth_alpha_rad : q_meas[1]};
  // The summary's figures: the RUNNING phase only (the stop sequence is not the motion under test).
  if (state_now == SafetyState::kRunning) {
    TraceSample s;
    s.t_s = t;
    s.law_scale = wv;
    const double qdt[2] = {frame_.has_truth ? frame_.truth_h_dot_m_s : q_dot_hat[0],
                           frame_.has_truth ? frame_.truth_alpha_dot_rad_s : q_dot_hat[1]};
    for (int i = 0; i < 2; ++i) {
      s.q[i] = qt[i];
      s.measured[i] = measured[i];
      s.target[i] = wv * c_.laws[i].Force(qt[i], qdt[i]) +
                    wr * c_.restrain[i].Force(qt[i] - anchor_[i], qdt[i]);
    }
    result_.has_truth = frame_.has_truth;
    result_.figures.Add(s);
    if (result_.trace.size() < options_.full_trace_samples) {
      result_.trace.has_truth = frame_.has_truth;
      result_.trace.Append(s);
    }
  }
  if (safety.stop().request_s >= 0) TrackStopMotion(t, qt);
  if (state_now == SafetyState::kRestrained) ++result_.held_periods;

  rec_.t_s = t;
  rec_.sequence = frame_.sequence;
  rec_.state = int32_t(state_now);
  rec_.fault = int32_t(safety.fault());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 2; ++i) {
    rec_.encoder_counts[i] = frame_.encoder_counts[i];
    rec_.q_measured[i] = q_meas[i];
    rec_.q_hat[i] = q_hat[i];
    rec_.q_dot_hat[i] = q_dot_hat[i];
    rec_.reference[i] = ref[i];
    rec_.measured[i] = measured[i];
    rec_.u_raw_v[i] = u_raw[i];
    rec_.u_v[i] = cmd.u_v[i];
    rec_.disturbance_v[i] = c_.controllers[i]->disturbance_estimate();
    rec_.output_estimate[i] = c_.controllers[i]->output_estimate();
  }
  rec_.law_scale = wv;
  rec_.restrain_scale = wr;
  rec_.brake = cmd.brake ? 1 : 0;
  rec_.tunnel_stop = cmd.tunnel_stop ? 1 : 0;
  rec_.airspeed_mps = frame_.airspeed_mps;
  rec_.truth_q[0] = frame_.has_truth ? frame_.truth_h_m : nan;
  rec_.truth_q[1] = frame_.has_truth ? frame_.truth_alpha_rad : nan;
  rec_.truth_q_dot[0] = frame_.has_truth ? frame_.truth_h_dot_m_s : nan;
  rec_.truth_q_dot[1] = frame_.has_truth ? frame_.truth_alpha_dot_rad_s : nan;
  rec_.truth_measured[0] = frame_.has_truth ? frame_.truth_force_n : nan;
  rec_.truth_measured[1] = frame_.has_truth ? frame_.truth_torque_nm : nan;
  rec_.overruns = result_.timing.overruns;
  rec_.step_ns = double(t1 - t0);
  rec_.wake_latency_ns = wake_latency_ns;
  if (c_.log != nullptr) {
    c_.log->Push(rec_);
    ++result_.log_records_pushed;
  }
  result_.timing.step_ns.Add(double(t1 - t0));
  result_.timing.control_ns.Add(double(tc1 - tc0));
  if (options_.realtime) result_.timing.wake_latency_ns.Add(wake_latency_ns);
  ++k_;
  result_.periods = k_;
}

bool RuntimeLoop::Finished() const noexcept {
  const SafetySupervisor& s = *c_.safety;
  if (s.state() == SafetyState::kFault) {
    return double(k_) * period_s_ >= s.fault_time_s() + options_.post_fault_s;
  }
  return s.stopped();
}

LoopResult RunLoop(const LoopOptions& options, const LoopComponents& components,
                   const std::string& config_hash) {
  RuntimeLoop loop(options, components);
  std::string error;
  if (!loop.Prepare(config_hash, &error)) {
    LoopResult r = loop.result();
    r.start_error = error;
    components.rig->Stop();
    return r;
  }
  // Hard bound on the periods outside RESTRAINED: duration + the two blends of the stop sequence +
  // post-fault time + 1 s slack, so that a supervisor that never finishes (a bug) cannot run
  // forever. The restrained hold itself is not bounded: it lasts until the wind is off, because
  // ending the run would release the airfoil with the wind on.
  const SafetyOptions& so = components.safety->options();
  const uint64_t max_periods = uint64_t(std::ceil(
      (options.duration_s + 2 * so.ramp_down_s + options.post_fault_s + 1.0) * options.rate_hz));
  auto within_bound = [&] {
    return loop.period_index() - loop.result().held_periods < max_periods;
  };
  // Real-time set-up until the rig is stopped below, then undone (RealtimeScope).
  std::optional<RealtimeScope> realtime;
  if (options.realtime) {
    realtime.emplace(options.realtime_options);
    loop.result().realtime_setup = realtime->report();
    PeriodicTimer timer(options.rate_hz);
    timer.Start();
    while (!loop.Finished() && within_bound()) {
      const int64_t latency = timer.WaitNextPeriod();
      loop.Step(double(latency));
      const bool overrun = timer.EndPeriod(&loop.result().timing);
      components.safety->ReportOverrun(overrun, double(loop.period_index()) / options.rate_hz);
    }
  } else {
    while (!loop.Finished() && within_bound()) {
      // Lock-step has no deadline: wait for the log writer rather than drop records.
      if (components.log != nullptr) components.log->WaitForSpace(1);
      loop.Step(0);
      ++loop.result().timing.periods;
    }
  }
  // The last command keeps the safety outputs: a faulted rig stays braked.
  DriveCommand last;
  last.brake = components.safety->state() == SafetyState::kFault;
  last.tunnel_stop = components.safety->stop().tunnel_stop_s >= 0;
  components.rig->Write(last);
  components.rig->Stop();
  realtime.reset();
  LoopResult r = std::move(loop.result());
  r.final_state = components.safety->state();
  r.fault = components.safety->fault();
  r.fault_time_s = components.safety->fault_time_s();
  r.stop = components.safety->stop();
  return r;
}

}  // namespace vsds::runtime
