#include "observer_tuning/encoder.h"

#include <cmath>
#include <sstream>

namespace vsds::observer_tuning {

bool EncoderOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!std::isfinite(counts_per_rev) || counts_per_rev <= 0) {
    return fail("counts_per_rev must be a finite number > 0");
  }
  if (!std::isfinite(plunge_m_per_motor_rev) || plunge_m_per_motor_rev <= 0) {
    return fail("plunge_m_per_motor_rev must be a finite number > 0");
  }
  if (!std::isfinite(pitch_rad_per_motor_rev) || pitch_rad_per_motor_rev <= 0) {
    return fail("pitch_rad_per_motor_rev must be a finite number > 0");
  }
  if (!std::isfinite(position_noise_counts) || position_noise_counts < 0) {
    return fail("position_noise_counts must be a finite number >= 0");
  }
  return true;
}

Eigen::Vector2d EncoderOptions::resolution() const {
  return Eigen::Vector2d(plunge_m_per_motor_rev / counts_per_rev,
                         pitch_rad_per_motor_rev / counts_per_rev);
}

EncoderModel::EncoderModel(const EncoderOptions& options, uint64_t seed)
    : options_(options), resolution_(options.resolution()), rng_(seed) {}

Eigen::Vector2d EncoderModel::Measure(const Eigen::Vector2d& q) { return Measure(q, 0.0); }

Eigen::Vector2d EncoderModel::Measure(const Eigen::Vector2d& q, double extra_noise_counts) {
  const double sigma = std::hypot(options_.position_noise_counts, extra_noise_counts);
  Eigen::Vector2d y;
  for (int i = 0; i < 2; ++i) {
    double counts = q[i] / resolution_[i];
    if (sigma > 0.0) counts += sigma * normal_(rng_);
    y[i] = std::round(counts) * resolution_[i];
  }
  return y;
}

}  // namespace vsds::observer_tuning
