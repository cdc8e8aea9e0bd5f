#pragma once
// Baseline velocity estimate: the encoder position differentiated through s / (τ s + 1).
//
// Discretization: exact for a measurement that is linear between samples (the encoder position is
// only known at the samples; linear interpolation is the natural reconstruction of a ramp). On one
// sample the derivative of that reconstruction is the constant slope (y_k − y_{k−1}) T⁻¹, and the
// first-order lag driven by a constant input is exact:
//     v_k = a v_{k−1} + (1 − a) (y_k − y_{k−1}) / T,   a = exp(−T / τ).
// It is stable for every τ > 0 and every rate (0 < a < 1). position() is the measurement itself.
#include <Eigen/Dense>

#include "observer/velocity_observer.h"

namespace vsds::observer {

class FilteredDerivative : public VelocityObserver {
 public:
  // Throws InputError unless tau_s > 0 and rate_hz > 0 (configuration time).
  FilteredDerivative(double tau_s, double rate_hz);

  void Reset(const Eigen::Vector2d& q_first_measurement) noexcept override;
  void Step(const Eigen::Vector2d& q_measured) noexcept override;
  Eigen::Vector2d position() const noexcept override { return y_prev_; }
  Eigen::Vector2d velocity() const noexcept override { return v_; }

  double tau_s() const noexcept { return tau_s_; }
  double pole() const noexcept { return a_; }  // a = exp(−T/τ)

 private:
  double tau_s_, rate_hz_, a_;
  Eigen::Vector2d y_prev_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d v_ = Eigen::Vector2d::Zero();
};

}  // namespace vsds::observer
