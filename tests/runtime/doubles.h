#pragma once
// Test doubles for the runtime loop: a toy rig whose physics is known in closed form, a
// finite-difference estimator and a pass-through "ideal drive" controller, plus a fault-injecting
// wrapper around any RigBackend (freeze, NaN, late-cycle burst, position offset, I/O error).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "runtime/control_law.h"
#include "runtime/rig_backend.h"
#include "runtime/timing.h"

namespace vsds::runtime::testing {

// Two frames equal field by field, bit for bit (a NaN airspeed equals itself). A memcmp of the
// whole struct also compares the padding after has_truth, which a copy need not preserve (it
// differed in the clang sanitizer build).
template <typename T>
bool SameBits(const T& x, const T& y) {
  return std::memcmp(&x, &y, sizeof(T)) == 0;
}
inline bool SameFrame(const SensorFrame& a, const SensorFrame& b) {
  return SameBits(a.sequence, b.sequence) && SameBits(a.time_s, b.time_s) &&
         SameBits(a.encoder_counts, b.encoder_counts) && SameBits(a.force_n, b.force_n) &&
         SameBits(a.torque_nm, b.torque_nm) && a.has_truth == b.has_truth &&
         SameBits(a.superseded, b.superseded) && SameBits(a.truth_h_m, b.truth_h_m) &&
         SameBits(a.truth_alpha_rad, b.truth_alpha_rad) &&
         SameBits(a.truth_h_dot_m_s, b.truth_h_dot_m_s) &&
         SameBits(a.truth_alpha_dot_rad_s, b.truth_alpha_dot_rad_s) &&
         SameBits(a.truth_force_n, b.truth_force_n) &&
         SameBits(a.truth_torque_nm, b.truth_torque_nm) && SameBits(a.airspeed_mps, b.airspeed_mps);
}

// Two independent DOFs, each a mass m held by the drive force F (the transducer reading) with a
// one-sample actuation delay: F[k+1] = drive_gain * u[k]; m q'' = -F (semi-implicit Euler).
// With a unity "controller" (u = F_ref / drive_gain) the airfoil rides on the virtual spring.
class ToyRig : public RigBackend {
 public:
  struct Params {
    double rate_hz = 10000;
    double mass[2] = {1.0, 0.01};
    double drive_gain[2] = {10.0, 1.0};  // N/V, N m/V
    double q0[2] = {0.01, 0.02};
    double m_per_count = 1e-6, rad_per_count = 1e-5;
  };
  explicit ToyRig(const Params& p) : p_(p) {}
  std::string Describe() const override { return "toy"; }
  bool Start(std::string*) override {
    for (int i = 0; i < 2; ++i) {
      q_[i] = p_.q0[i];
      v_[i] = 0;
      f_[i] = 0;
    }
    seq_ = 1;
    t_ = 0;
    return true;
  }
  ReadStatus Read(SensorFrame* f) noexcept override {
    f->sequence = seq_;
    f->time_s = t_;
    // A quadrature counter's floor (RigBackend::encoder_quantization's default).
    f->encoder_counts[0] = int64_t(std::floor(q_[0] / p_.m_per_count));
    f->encoder_counts[1] = int64_t(std::floor(q_[1] / p_.rad_per_count));
    f->force_n = f_[0];
    f->torque_nm = f_[1];
    f->has_truth = true;
    f->truth_h_m = q_[0];
    f->truth_alpha_rad = q_[1];
    f->truth_h_dot_m_s = v_[0];
    f->truth_alpha_dot_rad_s = v_[1];
    f->truth_force_n = f_[0];
    f->truth_torque_nm = f_[1];
    f->airspeed_mps = 0;  // a bench rig: no wind, so a stop releases after its blend
    return ReadStatus::kNewSample;
  }
  WriteStatus Write(const DriveCommand& c) noexcept override {
    const double dt = 1.0 / p_.rate_hz;
    for (int i = 0; i < 2; ++i) {
      v_[i] += dt * (-f_[i] / p_.mass[i]);
      q_[i] += dt * v_[i];
      f_[i] = p_.drive_gain[i] * c.u_v[i];
    }
    last_command_ = c;
    ++seq_;
    t_ += dt;
    ++writes_;
    return WriteStatus::kOk;
  }
  void Stop() noexcept override {}
  double plunge_m_per_count() const noexcept override { return p_.m_per_count; }
  double pitch_rad_per_count() const noexcept override { return p_.rad_per_count; }
  const DriveCommand& last_command() const { return last_command_; }
  uint64_t writes() const { return writes_; }
  const Params& params() const { return p_; }

 private:
  Params p_;
  double q_[2] = {0, 0}, v_[2] = {0, 0}, f_[2] = {0, 0};
  uint64_t seq_ = 0, writes_ = 0;
  double t_ = 0;
  DriveCommand last_command_;
};

// Velocity by a first-order filtered difference of the encoder position.
class DifferenceEstimator : public StateEstimator {
 public:
  explicit DifferenceEstimator(double rate_hz, double tau_s = 0.002)
      : dt_(1 / rate_hz), tau_(tau_s) {}
  void Reset(const double q[2]) noexcept override {
    for (int i = 0; i < 2; ++i) {
      q_[i] = prev_[i] = q[i];
      v_[i] = 0;
    }
  }
  void Step(const double q[2]) noexcept override {
    const double a = dt_ / (tau_ + dt_);
    for (int i = 0; i < 2; ++i) {
      v_[i] += a * ((q[i] - prev_[i]) / dt_ - v_[i]);
      prev_[i] = q_[i] = q[i];
    }
  }
  void Estimate(double q_hat[2], double q_dot_hat[2]) const noexcept override {
    for (int i = 0; i < 2; ++i) {
      q_hat[i] = q_[i];
      q_dot_hat[i] = v_[i];
    }
  }

 private:
  double dt_, tau_;
  double q_[2] = {0, 0}, prev_[2] = {0, 0}, v_[2] = {0, 0};
};

// u = reference / gain (an ideal inverse of the toy drive); can be told to emit NaN.
class InverseGainController : public ForceController {
 public:
  explicit InverseGainController(double gain) : gain_(gain) {}
  void Reset() noexcept override { steps_ = 0; }
  double Step(double reference, double measured) noexcept override {
    ++steps_;
    last_measured_ = measured;
    if (nan_after_ >= 0 && steps_ > nan_after_) return std::nan("");
    return reference / gain_;
  }
  double disturbance_estimate() const noexcept override { return 0.0; }
  double output_estimate() const noexcept override { return last_measured_; }
  int64_t nan_after_ = -1;  // emit NaN after this many steps (-1 = never)
  int64_t steps_ = 0;

 private:
  double gain_;
  double last_measured_ = 0;
};

// Wraps a backend and injects faults from a given period on (period = number of Read() calls).
class FaultInjectingRig : public RigBackend {
 public:
  enum class Fault { kNone, kFreeze, kNanForce, kBurstDelay, kPositionOffset, kReadError };
  FaultInjectingRig(RigBackend* inner, Fault fault, uint64_t from_period, uint64_t periods = ~0ull)
      : inner_(inner), fault_(fault), from_(from_period), count_(periods) {}
  std::string Describe() const override { return inner_->Describe() + "+faults"; }
  bool Start(std::string* e) override {
    reads_ = 0;
    return inner_->Start(e);
  }
  ReadStatus Read(SensorFrame* f) noexcept override {
    const uint64_t k = reads_++;
    const bool active = k >= from_ && k - from_ < count_;
    if (active && fault_ == Fault::kFreeze) return ReadStatus::kNoNewSample;  // frame unchanged
    if (active && fault_ == Fault::kReadError) return ReadStatus::kIoError;
    const ReadStatus s = inner_->Read(f);
    if (!active) return s;
    if (fault_ == Fault::kNanForce) f->force_n = std::nan("");
    if (fault_ == Fault::kPositionOffset) f->encoder_counts[1] += offset_counts_;
    if (fault_ == Fault::kBurstDelay) {
      const int64_t until = MonotonicNowNs() + delay_ns_;
      while (MonotonicNowNs() < until) {
      }
    }
    return s;
  }
  WriteStatus Write(const DriveCommand& c) noexcept override {
    ++writes_;
    last_ = c;
    return inner_->Write(c);
  }
  void Stop() noexcept override { inner_->Stop(); }
  double plunge_m_per_count() const noexcept override { return inner_->plunge_m_per_count(); }
  double pitch_rad_per_count() const noexcept override { return inner_->pitch_rad_per_count(); }
  EncoderQuantization encoder_quantization(int dof) const noexcept override {
    return inner_->encoder_quantization(dof);
  }

  int64_t offset_counts_ = 1000000;
  int64_t delay_ns_ = 3000000;
  DriveCommand last_;
  uint64_t writes_ = 0;

 private:
  RigBackend* inner_;
  Fault fault_;
  uint64_t from_, count_;
  uint64_t reads_ = 0;
};

}  // namespace vsds::runtime::testing
