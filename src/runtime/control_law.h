#pragma once
// The control-law side of the loop, behind small interfaces so the loop is independent of how the
// observer and the force controllers are implemented (the bundled ones are adapters over
// observer::DiscreteMeso and control::DofController in src/bundle; tests use doubles).
// Every method is real-time safe: noexcept, no allocation, fixed sizes after construction.
#include <cmath>

#include "common/virtual_law.h"

namespace vsds::runtime {

// Position/velocity estimator for q = [h, alpha] from the encoder positions (MESO in the bundle).
class StateEstimator {
 public:
  virtual ~StateEstimator() = default;
  virtual void Reset(const double q_measured[2]) noexcept = 0;
  virtual void Step(const double q_measured[2]) noexcept = 0;  // one sample at the loop rate
  virtual void Estimate(double q_hat[2], double q_dot_hat[2]) const noexcept = 0;
};

// Force (or torque) controller of one DOF (UIE-LQG or LQG in the bundle).
class ForceController {
 public:
  virtual ~ForceController() = default;
  virtual void Reset() noexcept = 0;
  // Drive voltage before the runtime's limits, from the reference and the measured force.
  virtual double Step(double reference, double measured) noexcept = 0;
  // The same with the DOF's estimated velocity, for a controller with a friction feedforward
  // (control/dof_controller.h); the loop calls this one. Default: the velocity is not used.
  virtual double StepWithVelocity(double reference, double measured, double velocity) noexcept {
    (void)velocity;
    return Step(reference, measured);
  }
  virtual double disturbance_estimate() const noexcept { return 0; }        // d_e, for the log
  virtual double output_estimate() const noexcept { return std::nan(""); }  // y_hat, for the log
};

// Virtual spring-damper of one DOF (common/virtual_law.h): fixed-size, evaluation never allocates.
using vsds::VirtualLaw;

}  // namespace vsds::runtime
