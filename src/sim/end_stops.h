#pragma once
// Hard end stops of the simulated rig: the travel limits of each DOF (plunge carriage on its rail,
// pitch shaft against its stop pin) and what happens when the airfoil reaches them.
//
// Contact model, per DOF and per stop: a linear spring-dashpot (Kelvin-Voigt) bumper, active while
// the position is beyond the stop (penetration δ > 0):
//
//   F_stop = k (q − q_stop) + c q̇        (support-force convention: it acts like a spring, so it
//                                          enters M q̈ + ... + F_s = F_aero with F_s += F_stop)
//
// For an effective inertia m hitting the stop, the contact is half a damped oscillation of
// ω = √(k/m), ζ = c / (2 √(k m)); the rebound speed over the impact speed (coefficient of
// restitution) is the closed form
//
//   e = exp(−π ζ / √(1 − ζ²)),     i.e.  ζ = −ln e / √(π² + ln² e),
//
// and the contact lasts t_c = π / (ω √(1 − ζ²)). The rig file gives k and e; the damping c is
// computed from e and the DOF's apparent inertia at an impact (the other DOF free to move:
// m_h = M11 − M12²/M22, m_α = M22 − M12²/M11 of M(0) + diag(m_r)), so the realized restitution
// is the configured one. As in every linear spring-dashpot, the force becomes slightly tensile
// just before separation (c q̇ < −k δ); that is the price of the closed form and lasts a fraction
// of t_c. data/rig/README.md documents the chosen stiffness, restitution and travel.
//
// Everything here is allocation-free and noexcept after Configure(): the rig's Step calls it.
#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <string>

namespace vsds::sim {

// One DOF's stops (rig file, chain block "end_stops"; absent = no stops).
struct EndStopParameters {
  bool enabled = false;
  double travel_min = -std::numeric_limits<double>::infinity();  // m (plunge) or rad (pitch)
  double travel_max = std::numeric_limits<double>::infinity();
  double stiffness = 0.0;    // k: N/m or N·m/rad
  double restitution = 1.0;  // e in (0, 1): rebound speed / impact speed

  // Empty when consistent (travel_min < 0 < travel_max, k > 0, 0 < e < 1), else what is wrong.
  std::string Validate() const;
};

// ζ of the linear spring-dashpot contact whose restitution is e (0 < e < 1).
double ContactDampingRatio(double restitution);
// The closed form e(ζ) = exp(−π ζ / √(1 − ζ²)) for 0 <= ζ < 1.
double ContactRestitution(double damping_ratio);
// t_c = π / (ω √(1 − ζ²)) of a contact with stiffness k, inertia m and restitution e.
double ContactDuration(double stiffness, double inertia, double restitution);

// What the stops saw since the last Reset().
struct EndStopStats {
  uint64_t impacts[2] = {0, 0};         // [plunge, pitch]: entries into contact
  double peak_force[2] = {0.0, 0.0};    // largest |F_stop| seen: N (plunge), N·m (pitch)
  bool in_contact[2] = {false, false};  // at the last Observe()
  uint64_t total_impacts() const { return impacts[0] + impacts[1]; }
};

class EndStops {
 public:
  // `params` and the apparent inertias `inertia` (kg, kg·m²) per DOF [plunge, pitch]. Throws
  // nothing; the caller validates the parameters first.
  void Configure(const EndStopParameters params[2], const double inertia[2]);
  bool enabled() const noexcept { return enabled_[0] || enabled_[1]; }
  const EndStopParameters& parameters(int dof) const noexcept { return params_[dof]; }
  double damping(int dof) const noexcept { return damping_[dof]; }  // c: N·s/m or N·m·s/rad

  // F_stop at x = [h, α, ḣ, α̇]: exactly zero for a DOF within its travel. No side effects.
  Eigen::Vector2d Force(const Eigen::Vector4d& x) const noexcept;
  // After each integration step, at the new state: counts entries into contact, keeps the peak.
  void Observe(const Eigen::Vector4d& x) noexcept;
  void Reset() noexcept { stats_ = EndStopStats{}; }
  const EndStopStats& stats() const noexcept { return stats_; }

 private:
  double DofForce(int dof, double q, double q_dot) const noexcept;

  EndStopParameters params_[2];
  bool enabled_[2] = {false, false};
  double damping_[2] = {0.0, 0.0};
  EndStopStats stats_;
};

}  // namespace vsds::sim
