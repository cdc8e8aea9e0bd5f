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
// Discrete implementation (what the runtime executes at rate_hz): exact discretization of the
// continuous observer driven by the measurement interpolated linearly between samples (first-order
// hold over [t_{k−1}, t_k]), with n held over the sample at its midpoint value. In the error
// coordinates ε = [ẑ1 − y(t), ẑ2, ẑ3] with y(t) = y_{k−1} + s (t − t_{k−1}), s = (y_k − y_{k−1})/T:
//
//     ε̇ = A(n) ε + b s,   b = [−1, 0, 0]ᵀ   ⇒   ε(t_k) = Φ(n) ε(t_{k−1}) + γ(n) s,
//     Φ(n) = expm(A(n) T),  γ(n) = ∫₀ᵀ expm(A(n) σ) dσ · b   (one augmented expm).
//
// Why this scheme:
//  * Stability and accuracy at any stiffness: explicit schemes (Euler, RK4) are stable only while
//    T·|pole| is small; with p's up to ~1e6 at 1 kHz they diverge, and implicit Euler adds lag of
//    order T·|pole|. The exact discretization maps the poles by z = exp(sT) for every p and rate:
//    it is stable whenever the continuous observer is, and adds no numerical lag.
//  * Zero steady error on ramps: with the first-order hold a sampled ramp is reconstructed exactly,
//    ε = [0, v, 0] is an exact fixed point, and the discrete observer converges to the true
//    velocity with no O(T²) bias (a zero-order hold feeds a staircase and leaves one).
//  * No prediction: the estimate after Step(y_k) is the state at t_k, the instant of the sample.
//  * The nonlinearity: n depends on e only and is held over the sample at its value for the
//    midpoint error (e(t_{k−1}) + e_predicted(t_k))/2, predicted with the start-of-step n. Holding
//    n is exact when n is constant (normal operation: e is a few counts, n = 1 − O(1e-8)) and
//    second order in the sample time otherwise.
//  * Cost: Φ(n), γ(n) are tabulated at configuration time at kTransitionTableIntervals + 1 values
//    of n uniform on [0, 1] and interpolated linearly at run time: no expm, no allocation in the
//    step. Near n = 1 (normal operation) the interpolation is exact at n = 1 plus a first-order
//    correction; its error is second order in the grid step (≤ 1e-3 relative for n ≥ 0.05, i.e.
//    |e| ≤ 20 m or rad; below, where the slow poles move like √n, it stays stable but coarser).
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>

#include "common/meso_gains.h"
#include "observer/velocity_observer.h"

namespace vsds {
struct StateSpaceModel;  // common/state_space.h (not included: it carries JSON)
}  // namespace vsds

namespace vsds::observer {

// Observer gains of system.md section 4: the one gains type (common/meso_gains.h; defaults: the
// source's hand-tuned values).
using MesoParams = MesoGains;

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
// γ(n) = ∫₀ᵀ expm(A(n) σ) dσ · [−1, 0, 0]ᵀ, the response to the measurement's slope over a sample.
Eigen::Vector3d ExactSlopeInput(const MesoParams& p, double n, double rate_hz);

// Number of intervals of the n-table (65 exact transition matrices and slope vectors, 6 kB).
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
  // The interpolated transition matrix and slope vector the step uses for normalization n.
  Eigen::Matrix3d TransitionFor(double n) const noexcept;
  Eigen::Vector3d SlopeInputFor(double n) const noexcept;

 private:
  // Advances from t_{k−1} to t_k with the measurement moving from y_prev_ to y.
  void Advance(const Eigen::Vector2d& y) noexcept;

  MesoParams params_;
  double rate_hz_;
  std::array<Eigen::Matrix3d, kTransitionTableIntervals + 1> phi_;    // Φ(i/N)
  std::array<Eigen::Vector3d, kTransitionTableIntervals + 1> gamma_;  // γ(i/N)
  MesoState z_ = MesoState::Zero();
  Eigen::Vector2d y_prev_ = Eigen::Vector2d::Zero();
  uint64_t rejected_ = 0;
};

// Linear ESO baseline: the same structure without the normalization (n ≡ 1), gains 3ω, 3ω², ω³,
// discretized exactly in the same way (expm with first-order hold). Real-time safe.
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
  Eigen::Vector3d gamma_;
  MesoState z_ = MesoState::Zero();
  Eigen::Vector2d y_prev_ = Eigen::Vector2d::Zero();
};

}  // namespace vsds::observer
