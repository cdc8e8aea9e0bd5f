#pragma once
// The common interface of the 2-DOF velocity observers (MESO and its baselines), q = [h, α].
//
// Real-time contract: after construction every method is real-time safe: it allocates nothing,
// throws nothing and prints nothing. Sizes are fixed at compile time (two DOFs).
//
// Timing convention (the same for every implementation, and the one the evaluation uses): Step(y_k)
// consumes the measurement taken at t_k; position()/velocity() afterwards are the estimates of the
// state at t_k (no prediction), used by the controller at sample k and compared with the truth at
// t_k.
#include <Eigen/Dense>

namespace vsds::observer {

class VelocityObserver {
 public:
  virtual ~VelocityObserver() = default;
  // Re-initializes the state from the first measurement (position = q, velocity = 0).
  virtual void Reset(const Eigen::Vector2d& q_first_measurement) noexcept = 0;
  // One sample at rate_hz. A non-finite measurement is ignored (the estimate coasts) and counted.
  virtual void Step(const Eigen::Vector2d& q_measured) noexcept = 0;
  virtual Eigen::Vector2d position() const noexcept = 0;
  virtual Eigen::Vector2d velocity() const noexcept = 0;
};

}  // namespace vsds::observer
