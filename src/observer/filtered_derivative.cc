#include "observer/filtered_derivative.h"

#include <cmath>

#include "common/error.h"

namespace vsds::observer {

FilteredDerivative::FilteredDerivative(double tau_s, double rate_hz)
    : tau_s_(tau_s), rate_hz_(rate_hz) {
  if (!std::isfinite(tau_s) || tau_s <= 0.0) {
    throw InputError("filtered derivative: tau_s must be a finite number > 0");
  }
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw InputError("filtered derivative: rate_hz must be a finite number > 0");
  }
  a_ = std::exp(-1.0 / (tau_s * rate_hz));
}

void FilteredDerivative::Reset(const Eigen::Vector2d& q) noexcept {
  y_prev_ = q;
  v_.setZero();
}

void FilteredDerivative::Step(const Eigen::Vector2d& y) noexcept {
  if (!(std::isfinite(y[0]) && std::isfinite(y[1]))) return;  // hold the last estimate
  v_ = a_ * v_ + (1.0 - a_) * rate_hz_ * (y - y_prev_);
  y_prev_ = y;
}

}  // namespace vsds::observer
