#pragma once
// The bundled control-law pieces behind the runtime's interfaces (runtime/control_law.h): MESO as
// the StateEstimator, the UIE-LQG / LQG DofController as the ForceController. Each adapter is as
// real-time safe as what it wraps (both are: no allocation, no exception after construction).
#include <Eigen/Dense>

#include "control/controller_kind.h"
#include "control/dof_controller.h"
#include "observer/meso.h"
#include "runtime/control_law.h"

namespace vsds::bundle {

class MesoEstimator : public runtime::StateEstimator {
 public:
  MesoEstimator(const MesoGains& gains, double rate_hz) : meso_(gains, rate_hz) {}
  void Reset(const double q[2]) noexcept override { meso_.Reset(Eigen::Vector2d(q[0], q[1])); }
  void Step(const double q[2]) noexcept override { meso_.Step(Eigen::Vector2d(q[0], q[1])); }
  void Estimate(double q_hat[2], double q_dot_hat[2]) const noexcept override {
    const Eigen::Vector2d p = meso_.position(), v = meso_.velocity();
    q_hat[0] = p[0];
    q_hat[1] = p[1];
    q_dot_hat[0] = v[0];
    q_dot_hat[1] = v[1];
  }

 private:
  observer::DiscreteMeso meso_;
};

class UieLqgController : public runtime::ForceController {
 public:
  // `dof` is a config::DofConfig (config/controller_config.h); kLqg sets d̂_e ≡ 0.
  UieLqgController(const config::DofConfig& dof, control::ControllerKind kind)
      : c_(dof, kind == control::ControllerKind::kUieLqg) {}
  void Reset() noexcept override { c_.Reset(); }
  double Step(double reference, double measured) noexcept override {
    return c_.Step(reference, measured);
  }
  double StepWithVelocity(double reference, double measured, double velocity) noexcept override {
    return c_.Step(reference, measured, velocity);
  }
  double disturbance_estimate() const noexcept override { return c_.disturbance_estimate(); }
  double output_estimate() const noexcept override { return c_.output_estimate(); }

 private:
  control::DofController c_;
};

}  // namespace vsds::bundle
