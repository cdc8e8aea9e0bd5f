#pragma once
// The real-time discrete UIE-LQG controller of one DOF (system.md section 5), executing the
// discrete gain set of a vsds.controller/1 DOF (config/controller_config.h states the equations).
//
// Timing convention (the one `vsds synthesize` verifies): Step(r[k], y[k]) returns u[k], which the
// runtime applies for the next period; the one-sample computation delay is part of the "dare"
// design model (its plant state carries the previous command), so the observer predicts it.
//
// Constructor: sizes fixed, all storage allocated; throws InputError for an inconsistent or
// non-SISO gain set. Reset/Step/accessors: real-time safe (no allocation, no exception, no I/O).
#include <Eigen/Dense>
#include <optional>

#include "config/friction_compensation.h"
#include "config/gain_set.h"

namespace vsds::config {
struct DofConfig;  // config/controller_config.h (not included: it carries JSON)
}  // namespace vsds::config

namespace vsds::control {

class DofController {
 public:
  // use_uie = false gives the "standard LQG" of the comparisons: d̂_e ≡ 0.
  DofController(const config::DofConfig& dof, bool use_uie);

  void Reset() noexcept;
  // One sample: reference r (N or N·m), measured y; returns the drive voltage u = u_c − d̂_e
  // before the runtime's limits. A non-finite input leaves the state untouched and returns 0.
  // No friction feedforward (the velocity is unknown): Step(r, y, 0).
  double Step(double reference, double measured) noexcept { return Step(reference, measured, 0); }
  // The same with the DOF's estimated velocity (MESO, m/s or rad/s): u = u_c − d̂_e + u_ff with
  // the config's friction feedforward u_ff (config/friction_compensation.h; 0 when the config has
  // none, and under "standard LQG" too, so that comparison stays the source's). A non-finite
  // velocity gives u_ff = 0.
  double Step(double reference, double measured, double velocity) noexcept;

  double disturbance_estimate() const noexcept { return d_hat_; }  // d̂_e of the last Step
  double output_estimate() const noexcept { return y_hat_; }       // ŷ = C ẑ of the last Step
  double control_before_uie() const noexcept { return u_c_; }      // u_c of the last Step
  double friction_feedforward() const noexcept { return u_ff_; }   // u_ff of the last Step, V
  bool has_friction_compensation() const noexcept { return friction_.has_value(); }
  bool use_uie() const noexcept { return use_uie_; }
  int num_states() const noexcept { return static_cast<int>(z_.size()); }
  double sample_time_s() const noexcept { return Ts_; }

 private:
  config::GainSet g_;
  bool use_uie_;
  double Ts_;
  Eigen::VectorXd z_, z_next_, xf_, xf_next_;
  double xw_ = 0.0;
  std::optional<config::FrictionCompensation> friction_;  // only with use_uie
  double d_hat_ = 0.0, y_hat_ = 0.0, u_c_ = 0.0, u_ff_ = 0.0;
};

}  // namespace vsds::control
