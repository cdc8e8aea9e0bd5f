#include "sim/end_stops.h"

#include <cmath>

namespace vsds::sim {

std::string EndStopParameters::Validate() const {
  if (!enabled) return "";
  if (!std::isfinite(travel_min) || !std::isfinite(travel_max) || !(travel_min < 0.0) ||
      !(travel_max > 0.0)) {
    return "end stops: expected finite travel_min < 0 < travel_max (the rest position q = 0 "
           "lies between the stops)";
  }
  if (!(stiffness > 0.0) || !std::isfinite(stiffness)) {
    return "end stops: expected a stiffness > 0";
  }
  if (!(restitution > 0.0 && restitution < 1.0)) {
    return "end stops: expected a restitution in (0, 1)";
  }
  return "";
}

double ContactDampingRatio(double restitution) {
  const double l = std::log(restitution);
  return -l / std::sqrt(M_PI * M_PI + l * l);
}

double ContactRestitution(double damping_ratio) {
  return std::exp(-M_PI * damping_ratio / std::sqrt(1.0 - damping_ratio * damping_ratio));
}

double ContactDuration(double stiffness, double inertia, double restitution) {
  const double zeta = ContactDampingRatio(restitution);
  return M_PI / (std::sqrt(stiffness / inertia) * std::sqrt(1.0 - zeta * zeta));
}

void EndStops::Configure(const EndStopParameters params[2], const double inertia[2]) {
  for (int i = 0; i < 2; ++i) {
    params_[i] = params[i];
    enabled_[i] = params[i].enabled;
    damping_[i] = enabled_[i] ? 2.0 * ContactDampingRatio(params[i].restitution) *
                                    std::sqrt(params[i].stiffness * inertia[i])
                              : 0.0;
  }
  Reset();
}

double EndStops::DofForce(int dof, double q, double q_dot) const noexcept {
  if (!enabled_[dof]) return 0.0;
  const EndStopParameters& p = params_[dof];
  if (q > p.travel_max) return p.stiffness * (q - p.travel_max) + damping_[dof] * q_dot;
  if (q < p.travel_min) return p.stiffness * (q - p.travel_min) + damping_[dof] * q_dot;
  return 0.0;
}

Eigen::Vector2d EndStops::Force(const Eigen::Vector4d& x) const noexcept {
  return Eigen::Vector2d(DofForce(0, x(0), x(2)), DofForce(1, x(1), x(3)));
}

void EndStops::Observe(const Eigen::Vector4d& x) noexcept {
  for (int i = 0; i < 2; ++i) {
    if (!enabled_[i]) continue;
    const double q = x(i);
    const bool contact = q > params_[i].travel_max || q < params_[i].travel_min;
    if (contact) {
      if (!stats_.in_contact[i]) ++stats_.impacts[i];
      const double f = std::fabs(DofForce(i, q, x(2 + i)));
      if (f > stats_.peak_force[i]) stats_.peak_force[i] = f;
    }
    stats_.in_contact[i] = contact;
  }
}

}  // namespace vsds::sim
