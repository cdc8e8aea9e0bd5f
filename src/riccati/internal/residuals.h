#pragma once
// Internal to the riccati stage: the Riccati equation evaluated at a given X (forms in
// riccati/riccati.h): residual (in double and in double-double), the closed loop and gain,
// and the sum of the norms of the equation's terms that relative residuals divide by.
#include <Eigen/Dense>

#include "riccati/riccati.h"

namespace vsds::riccati::internal {

// S, or the n × m zero matrix when the problem has no cross term.
Eigen::MatrixXd CrossOrZero(const RiccatiProblem& p);

// R ≻ 0 numerically, relative to its own size (R = 1e-12·I is invertible).
bool RInvertible(const Eigen::MatrixXd& R, const RiccatiOptions& o);

// Closed-loop matrix F and gain K at X (K empty in the G form):
//   CARE F = A − B K, K = R⁻¹(Bᵀ X + Sᵀ)   (G form F = A − G X)
//   DARE F = A − B K, K = (R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ)   (G form F = (I + G X)⁻¹ A)
struct ClosedLoop {
  Eigen::MatrixXd F, K;
};
ClosedLoop ClosedLoopAt(const RiccatiProblem& p, const Eigen::MatrixXd& X, bool discrete);

// −max Re λ (continuous) or 1 − max|λ| (discrete) over the closed-loop poles: > 0 iff stable.
double StabilityMargin(const Eigen::VectorXcd& poles, bool discrete);

// Res(X) in double.
Eigen::MatrixXd ResidualAt(const RiccatiProblem& p, const Eigen::MatrixXd& X, bool discrete);
// Sum of the Frobenius norms of the equation's terms at X.
double TermsNorm(const RiccatiProblem& p, const Eigen::MatrixXd& X, bool discrete);
// Res(X) evaluated in double-double and rounded to double at the end (X symmetric). Empty when
// an inner system is singular.
Eigen::MatrixXd ExtendedResidualAt(const RiccatiProblem& p, const Eigen::MatrixXd& X,
                                   bool discrete);

}  // namespace vsds::riccati::internal
