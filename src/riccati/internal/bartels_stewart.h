#pragma once
// Internal to the riccati stage: Lyapunov and Stein equations on the real Schur form of F by
// Bartels–Stewart (1×1 and 2×2 diagonal blocks), the linear solves of the Newton steps and of the
// condition estimate.
//   Lyapunov: Fᵀ N + N F = M.     Stein: Fᵀ N F − N = M.
#include <Eigen/Dense>
#include <vector>

#include "riccati/internal/lapack.h"

namespace vsds::riccati::internal {

// The closed-loop Lyapunov (Stein) operator Ω(N) = FᵀN + NF (FᵀNF − N) on the real Schur form of
// F, computed once and reused for every right-hand side of the Newton steps and the condition
// estimate. The adjoint Ω*(N) = FN + NFᵀ (FNFᵀ − N) uses the same form, flipped: with P the
// reversal permutation, Fᵀ = (UP)(P Tᵀ P)(UP)ᵀ and P Tᵀ P is again upper quasi-triangular.
class SchurEquationSolver {
 public:
  // Throws ComputationError when the operator is singular to working precision (λᵢ + λⱼ ≈ 0,
  // resp. λᵢλⱼ ≈ 1).
  SchurEquationSolver(RealSchurForm schur, bool stein);

  const RealSchurForm& schur() const { return s_; }

  // Ω(N) = M in the original coordinates.
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& M) const;
  // In Schur coordinates (Y = Uᵀ N U, a Frobenius isometry): Tᵀ Y + Y T = C (Tᵀ Y T − Y = C).
  Eigen::MatrixXd SolveInSchurBasis(const Eigen::MatrixXd& C) const;
  // The adjoint in Schur coordinates: T Y + Y Tᵀ = C (T Y Tᵀ − Y = C).
  Eigen::MatrixXd SolveAdjointInSchurBasis(const Eigen::MatrixXd& C) const;

 private:
  bool stein_;
  RealSchurForm s_;
  std::vector<Eigen::Index> blocks_, flipped_blocks_;
  Eigen::MatrixXd flipped_T_;
};

}  // namespace vsds::riccati::internal
