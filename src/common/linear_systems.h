#pragma once
// Small linear-systems utilities shared by the stages (identification, synthesis, simulation).
#include <Eigen/Dense>

#include "common/state_space.h"

namespace vsds {

struct DiscretePair {
  Eigen::MatrixXd Ad, Bd;
};

// Exact zero-order-hold discretization: [Ad Bd; 0 I] = expm([A B; 0 0] · Ts).
DiscretePair DiscretizeZoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double Ts);

// A continuous model's ZOH equivalent at sample time Ts (C, D unchanged). The model's
// input_delay_s is carried over unchanged (it must then be a whole number of samples of Ts;
// DelayAugmentedDiscrete handles any delay).
StateSpaceModel ToDiscreteZoh(const StateSpaceModel& continuous, double Ts);

// Exact ZOH discretization of ẋ = A x + B u(t − τ). With τ = d·Ts + ε, 0 ≤ ε < Ts, the held input
// switches inside each sample interval at ε, so
//   x[k+1] = Φ x[k] + Γ₁ u[k−d−1] + Γ₀ u[k−d],
//   Φ = e^{A Ts},  Γ₀ = ∫₀^{Ts−ε} e^{As} ds B,  Γ₁ = e^{A(Ts−ε)} ∫₀^{ε} e^{As} ds B
// (Γ₀ + Γ₁ is the delay-free ZOH input matrix; ε = 0 gives Γ₁ = 0). Computed from the two
// exponentials expm([A B; 0 0]·(Ts−ε)) and expm([A B; 0 0]·ε). InputError for τ < 0 or non-finite.
struct DelayedDiscretePair {
  Eigen::MatrixXd Ad;     // Φ
  Eigen::MatrixXd Bd0;    // Γ₀: acts on u[k−d]
  Eigen::MatrixXd Bd1;    // Γ₁: acts on u[k−d−1]
  int delay_samples = 0;  // d
  double fraction = 0.0;  // ε / Ts ∈ [0, 1)
};
DelayedDiscretePair DiscretizeZohDelayed(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                         double Ts, double input_delay_s);

// Splits τ into d·Ts + ε (0 ≤ ε < Ts); a τ within kWholeSampleTolerance of a whole number of
// samples is taken as exactly that many (ε = 0, no spurious extra state).
void SplitDelay(double input_delay_s, double Ts, int* delay_samples, double* fraction);

// Number of extra input states of the delay-augmented realization: d + 1 when ε > 0, d when ε = 0.
int DelayStates(double input_delay_s, double Ts);

// One delay-free discrete model equivalent to `model` with its input_delay_s at sample time Ts
// (continuous models: exact delayed ZOH; discrete models: Ts must be theirs and the delay whole
// samples). State z = [x; w_1; ...; w_q] with w_j[k] = u[k−j] (q = DelayStates):
//   x⁺ = Φ x + Γ₁ w_{d+1} + Γ₀ w_d   (w_0 ≡ u, so Γ₀ is in B when d = 0),
//   w_1⁺ = u, w_j⁺ = w_{j−1},   y = C x + D u(t_k − τ)  (w_d, or w_{d+1} when ε > 0).
// A zero delay gives the plain ZOH model. The result has input_delay_s = 0.
StateSpaceModel DelayAugmentedDiscrete(const StateSpaceModel& model, double Ts);

// Eigenvalues of A.
Eigen::VectorXcd Poles(const StateSpaceModel& model);

// Steady-state gain: -C A⁻¹ B + D (continuous) or C (I - A)⁻¹ B + D (discrete). Throws
// ComputationError when the model has a pole at s = 0 / z = 1.
Eigen::MatrixXd DcGain(const StateSpaceModel& model);

// Normalized-RMSE fit in percent, 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖) (interfaces.md); NaN when y
// is constant (the fit is undefined).
double FitPercent(const Eigen::Ref<const Eigen::VectorXd>& y,
                  const Eigen::Ref<const Eigen::VectorXd>& y_hat);

// Simulates a discrete model from x0 with inputs u (samples × inputs); returns samples × outputs.
Eigen::MatrixXd SimulateDiscrete(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& Bd,
                                 const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                 const Eigen::VectorXd& x0, const Eigen::MatrixXd& u);

}  // namespace vsds
