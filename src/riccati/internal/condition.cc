#include "riccati/internal/condition.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "riccati/internal/bartels_stewart.h"
#include "riccati/internal/numeric_text.h"
#include "riccati/internal/residuals.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXd;

double PowerIterationEstimate(const SchurEquationSolver& solver) {
  const Eigen::Index n = solver.schur().T.rows();
  MatrixXd N = MatrixXd::Ones(n, n) / static_cast<double>(n);
  double est = 0.0;
  for (int it = 0; it < 5; ++it) {
    const MatrixXd Z = solver.SolveAdjointInSchurBasis(solver.SolveInSchurBasis(N));
    const double zn = Z.norm();
    if (!(zn > 0.0) || !std::isfinite(zn)) break;
    est = std::sqrt(zn / N.norm());
    N = Z / zn;
  }
  return est;
}

}  // namespace

double InverseOperatorNorm(const RealSchurForm& closed_loop_schur, bool discrete) {
  try {
    return PowerIterationEstimate(SchurEquationSolver(closed_loop_schur, discrete));
  } catch (const ComputationError&) {
    return std::numeric_limits<double>::infinity();
  }
}

double ForwardErrorBound(double omega_inv, double residual_norm, double terms_norm, double x_norm) {
  const double known_residual = std::max(residual_norm, kEps * terms_norm);
  return x_norm > 0.0 ? omega_inv * known_residual / x_norm
                      : std::numeric_limits<double>::quiet_NaN();
}

double ConditionEstimate(const RiccatiProblem& p, const MatrixXd& X, const MatrixXd& F,
                         double omega_inv, bool discrete, const RiccatiOptions& o) {
  const double xn = X.norm();
  // G = B R⁻¹ Bᵀ (the perturbed data); with a singular R (DARE only) the effective
  // B (R + Bᵀ X B)⁻¹ Bᵀ stands in.
  MatrixXd Geff;
  if (p.has_b()) {
    const bool r_invertible = RInvertible(p.R, o);
    const MatrixXd Reff = r_invertible ? p.R : MatrixXd(p.R + p.B.transpose() * X * p.B);
    Geff = p.B * Reff.partialPivLu().solve(p.B.transpose());
  } else {
    Geff = p.G;
  }
  // Continuous: Ω(ΔX) = −ΔQ − (ΔAᵀX + XΔA) + XΔGX. Discrete (G form, F = (I + GX)⁻¹A):
  // Ω(ΔX) = −ΔQ − (ΔAᵀXF + FᵀXΔA) + (XF)ᵀΔG(XF). Hence ‖X‖ → ‖XF‖ in the A and G terms.
  const double xa = discrete ? (X * F).norm() : xn;
  return xn > 0.0 ? omega_inv * (p.Q.norm() + 2.0 * p.A.norm() * xa + Geff.norm() * xa * xa) / xn
                  : omega_inv * p.Q.norm();
}

}  // namespace vsds::riccati::internal
