#pragma once
// The modified extended-state observer (MESO) of system.md section 4, for the 2-DOF state
// q = [h, α], and the linear ESO baseline.
//
// Continuous model, per DOF i (z1 = q, z2 = q̇, z3 = lumped acceleration), with the error vector
// e = ẑ1 − q_measured coupling both DOFs through one normalization n = 1 / sqrt(eᵀe + 1):
//
//     ẑ1 = ẑ2 − p1 e,   ẑ2 = ẑ3 − p2 n e,   ẑ3 = −p3 n e.
//
// Linearized at e = 0 (n = 1) each DOF has the characteristic polynomial s³ + p1 s² + p2 s + p3.
// For any fixed n in (0, 1] the polynomial is s³ + p1 s² + p2 n s + p3 n, which Routh–Hurwitz
// makes stable iff p1 p2 > p3, independently of n: the normalization never destabilizes.
//
// Discrete implementation (what the runtime executes at rate_hz): the measurement is held over the
// sample (zero-order hold) and so is n, evaluated from the error at the start of the step. In the
// error coordinates ε = [ẑ1 − y, ẑ2, ẑ3] the held system is linear and homogeneous, ε̇ = A(n) ε,
// so one step is exactly ε ← expm(A(n) T) ε. Why this scheme: explicit schemes (Euler, RK4) are
// stable only while p1 T and the pole magnitudes times T stay small; with p's up to ~1e6 at 1 kHz
// they diverge, and implicit Euler adds lag of order T·|pole|. The exact discretization has the
// continuous poles mapped by z = exp(sT) for every p and every rate, so it is stable whenever the
// continuous observer is, with no numerical lag. The n-dependence is tabulated at configuration
// time (kTransitionTableIntervals + 1 values of n uniformly on [0, 1], each an exact expm) and
// interpolated linearly in n at run time: in normal operation e is a few encoder counts, n ≈ 1 and
// the table's last interval gives the exact linear step plus a first-order correction; the
// interpolation error elsewhere is second order in the grid step (tested against expm).
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>

#include "common/state_space.h"
#include "observer/velocity_observer.h"

namespace vsds::observer {

// Observer gains of system.md section 4 (defaults: the source's hand-tuned values).
struct MesoParams {
  double p1 = 90;     // 1/s
  double p2 = 20000;  // 1/s²
  double p3 = 80000;  // 1/s³
  // All finite and > 0, and p1 p2 > p3 (the Routh–Hurwitz condition for a stable observer).
  bool IsValid(std::string* error) const;
};

// Gains of the bandwidth-parameterized linear ESO: all three poles at −ω (3ω, 3ω², ω³).
MesoParams BandwidthGains(double bandwidth_rad_s);

using MesoState = Eigen::Matrix<double, 3, 2>;  // column j = DOF j's [z1, z2, z3]

// Right-hand side of the continuous MESO for state z and measurement y.
MesoState MesoDerivative(const MesoParams& p, const MesoState& z, const Eigen::Vector2d& y);

// Error-coordinate matrix A(n) = [[−p1, 1, 0], [−p2 n, 0, 1], [−p3 n, 0, 0]].
Eigen::Matrix3d MesoErrorDynamics(const MesoParams& p, double n);

// One DOF of the continuous MESO linearized at e = 0: ż = A z + B y with A = A(1),
// B = [p1, p2, p3]ᵀ, C = I₃ (outputs z1, z2, z3), D = 0.
StateSpaceModel LinearizedMeso(const MesoParams& p);

// Eigenvalues of A(1) (= roots of s³ + p1 s² + p2 s + p3) and of the discrete step expm(A(1) T).
Eigen::Vector3cd LinearizedPoles(const MesoParams& p);
Eigen::Vector3cd DiscreteLinearizedPoles(const MesoParams& p, double rate_hz);

// expm(A(n) / rate_hz), the exact held-n step.
Eigen::Matrix3d ExactTransition(const MesoParams& p, double n, double rate_hz);

// Number of intervals of the n-table (65 exact transition matrices, 4.7 kB).
inline constexpr int kTransitionTableIntervals = 64;

// The discrete MESO. The constructor throws InputError for invalid params or rate (configuration
// time); every other method is real-time safe.
class DiscreteMeso : public VelocityObserver {
 public:
  DiscreteMeso(const MesoParams& params, double rate_hz);

  void Reset(const Eigen::Vector2d& q_first_measurement) noexcept override;
  void Step(const Eigen::Vector2d& q_measured) noexcept override;
  Eigen::Vector2d position() const noexcept override { return z_.row(0).transpose(); }
  Eigen::Vector2d velocity() const noexcept override { return z_.row(1).transpose(); }
  // The lumped-acceleration estimate ẑ3 (what the ESO calls the extended state).
  Eigen::Vector2d acceleration() const noexcept { return z_.row(2).transpose(); }

  const MesoState& state() const noexcept { return z_; }
  const MesoParams& params() const noexcept { return params_; }
  double rate_hz() const noexcept { return rate_hz_; }
  // Measurements ignored because they were not finite, since the last Reset.
  uint64_t rejected_samples() const noexcept { return rejected_; }
  // The interpolated transition matrix the step uses for normalization n (for tests).
  Eigen::Matrix3d TransitionFor(double n) const noexcept;

 private:
  MesoParams params_;
  double rate_hz_;
  std::array<Eigen::Matrix3d, kTransitionTableIntervals + 1> table_;  // table_[i] = Φ(i / N)
  MesoState z_ = MesoState::Zero();
  uint64_t rejected_ = 0;
};

// Linear ESO baseline: the same structure without the normalization (n ≡ 1), gains 3ω, 3ω², ω³,
// discretized exactly (expm). Real-time safe after construction.
class LinearEso : public VelocityObserver {
 public:
  LinearEso(double bandwidth_rad_s, double rate_hz);
  // A linear ESO with arbitrary gains (p1 p2 > p3).
  LinearEso(const MesoParams& gains, double rate_hz);

  void Reset(const Eigen::Vector2d& q_first_measurement) noexcept override;
  void Step(const Eigen::Vector2d& q_measured) noexcept override;
  Eigen::Vector2d position() const noexcept override { return z_.row(0).transpose(); }
  Eigen::Vector2d velocity() const noexcept override { return z_.row(1).transpose(); }

  const MesoParams& gains() const noexcept { return gains_; }
  const Eigen::Matrix3d& transition() const noexcept { return phi_; }

 private:
  MesoParams gains_;
  double rate_hz_;
  Eigen::Matrix3d phi_;
  MesoState z_ = MesoState::Zero();
};

}  // namespace vsds::observer
