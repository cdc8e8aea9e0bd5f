#pragma once
// Internal to the riccati stage: condition and error estimates of a Riccati solution, from
// ‖Ω⁻¹‖ of the closed-loop Lyapunov (Stein) operator estimated in the closed loop's Schur basis.
#include <Eigen/Dense>

#include "riccati/internal/lapack.h"
#include "riccati/riccati.h"

namespace vsds::riccati::internal {

// ‖Ω⁻¹‖ (Frobenius-induced) of the closed loop F = U T Uᵀ by power iteration (5 steps of
// Ω⁻* Ω⁻¹) in the Schur basis (the orthogonal change of basis leaves the norm unchanged);
// +inf when the operator is singular to working precision.
double InverseOperatorNorm(const RealSchurForm& closed_loop_schur, bool discrete);

// First-order bound ‖Ω⁻¹‖·max(‖Res(X)‖, u·terms)/‖X‖ on the relative error of X: a residual
// evaluated in double is known only to ~u·(sum of the terms' norms), even when it happens to
// round to 0 (CAREX 2.4), so that floor enters the bound. NaN for X = 0.
double ForwardErrorBound(double omega_inv, double residual_norm, double terms_norm, double x_norm);

// Byers' first-order relative condition estimate ‖Ω⁻¹‖(‖Q‖ + 2‖A‖‖X‖ + ‖G‖‖X‖²)/‖X‖ (CARE;
// ‖X‖ → ‖X F‖ in the A and G terms for the DARE, F the closed loop).
double ConditionEstimate(const RiccatiProblem& p, const Eigen::MatrixXd& X,
                         const Eigen::MatrixXd& F, double omega_inv, bool discrete,
                         const RiccatiOptions& o);

}  // namespace vsds::riccati::internal
