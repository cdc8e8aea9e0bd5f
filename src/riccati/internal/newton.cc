#include "riccati/internal/newton.h"

#include <cmath>
#include <limits>
#include <utility>

#include "common/error.h"
#include "riccati/internal/bartels_stewart.h"
#include "riccati/internal/numeric_text.h"

namespace vsds::riccati::internal {

using Eigen::MatrixXd;

NewtonRefinement::NewtonRefinement(const RiccatiProblem& p, bool discrete, MatrixXd X)
    : p_(p), discrete_(discrete), X_(std::move(X)) {
  res_ = ResidualAt(p_, X_, discrete_);
  rn_ = res_.norm();
  cl_ = ClosedLoopAt(p_, X_, discrete_);
  schur_ = RealSchur(cl_.F);
  stable_ = StabilityMargin(schur_.eigenvalues, discrete_) > 0.0;
}

bool AtRoundingLevel(double residual_norm, double terms_norm, const RiccatiOptions& o) {
  return terms_norm > 0.0 && residual_norm <= o.newton_skip_relative_residual * terms_norm;
}

double NewtonRefinement::Measure(const MatrixXd& X, Residual residual, MatrixXd* r) const {
  if (residual == Residual::kDouble) {
    *r = ResidualAt(p_, X, discrete_);
    return r->norm();
  }
  *r = ExtendedResidualAt(p_, X, discrete_);
  return r->size() > 0 ? r->norm() : std::numeric_limits<double>::infinity();
}

template <typename Accept>
bool NewtonRefinement::Step(const MatrixXd& r, Residual residual, const Accept& accept,
                            double* next_residual_norm, double* step_norm) {
  MatrixXd N;
  try {
    N = SchurEquationSolver(schur_, discrete_).Solve(-r);
  } catch (const ComputationError&) {
    return false;  // singular operator at this iterate: keep it
  }
  const MatrixXd Xn = Sym(X_ + N);
  if (!N.allFinite() || Xn == X_) return false;  // the correction rounds away: converged
  MatrixXd rnew;
  const double rnn = Measure(Xn, residual, &rnew);
  *step_norm = N.norm();
  if (!accept(rnn, *step_norm)) return false;
  ClosedLoop cln = ClosedLoopAt(p_, Xn, discrete_);
  if (!cln.F.allFinite()) return false;
  RealSchurForm schur_n = RealSchur(cln.F);
  const bool stable_n = StabilityMargin(schur_n.eigenvalues, discrete_) > 0.0;
  if (stable_ && !stable_n) return false;
  X_ = Xn;
  cl_ = std::move(cln);
  schur_ = std::move(schur_n);
  stable_ = stable_n;
  *next_residual_norm = rnn;
  res_ = std::move(rnew);
  return true;
}

int NewtonRefinement::RefineInDouble(const RiccatiOptions& o, bool skip) {
  int steps = 0;
  for (int k = 0; k < o.max_newton_steps && rn_ > 0.0 && !skip; ++k) {
    double rnn = 0.0, step = 0.0;
    const double rn = rn_;
    auto falls = [rn](double r_new, double) { return r_new < rn; };
    if (!Step(res_, Residual::kDouble, falls, &rnn, &step)) break;
    const double prev = rn_;
    rn_ = rnn;
    ++steps;
    // At the rounding floor, or no longer converging fast. (Near-boundary problems converge only
    // linearly, error halving per step, but their residual, quadratic in the error along the
    // nearly singular direction, still falls about 4x per step and passes this test.)
    if (AtRoundingLevel(rnn, terms_norm(), o) || rnn > 0.5 * prev) break;
  }
  return steps;
}

int NewtonRefinement::RefineWithExtendedResidual(const RiccatiOptions& o, double omega_inv,
                                                 double error_bound) {
  const double xnorm = X_.norm();
  MatrixXd rdd;
  double rddn = Measure(X_, Residual::kExtended, &rdd);
  // Judged by the corrections, not the residual: at this level the residual of the best double
  // X can exceed that of a worse one (DAREX 2.1: the rounded exact solution has a larger
  // residual than an X 6.5e-12 away), while Newton's corrections shrink until they round away.
  // The first must be consistent with the error bound (a first-order correction is at most
  // ‖Ω⁻¹‖‖Res‖; 10x for the estimate's slack), each next one at most half the previous.
  double prev_step = 10.0 * error_bound * xnorm;
  int steps = 0;
  for (int k = 0; k < o.max_extended_newton_steps && rdd.size() > 0 && rddn > 0.0; ++k) {
    // With the accurate residual the same bound may already say "done" (DAREX 4.1: X is exact
    // and its residual 0): no step, no Schur form to pay for.
    // Below u the correction would be under half an ulp of X: nothing left to gain.
    if (omega_inv * rddn / xnorm <= 0.5 * kEps) break;
    double next = 0.0, step = 0.0;
    const double limit = (k == 0 ? 1.0 : 0.5) * prev_step;
    auto shrinks = [limit](double r_new, double n_norm) {
      return std::isfinite(r_new) && n_norm <= limit;
    };
    if (!Step(rdd, Residual::kExtended, shrinks, &next, &step)) break;
    rdd = res_;
    rddn = next;
    prev_step = step;
    ++steps;
  }
  res_ = ResidualAt(p_, X_, discrete_);  // report the double-precision residual
  rn_ = res_.norm();
  return steps;
}

}  // namespace vsds::riccati::internal
