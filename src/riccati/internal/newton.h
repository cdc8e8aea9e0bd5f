#pragma once
// Internal to the riccati stage: Newton refinement of a Riccati solution (Kleinman for the
// CARE, Hewer for the DARE) in residual-correction form, Ω_X(N) = −Res(X), one Lyapunov/Stein
// equation per step on the real Schur form of the closed loop.
#include <Eigen/Dense>

#include "riccati/internal/lapack.h"
#include "riccati/internal/residuals.h"
#include "riccati/riccati.h"

namespace vsds::riccati::internal {

// True when ‖Res(X)‖ ≤ options.newton_skip_relative_residual · (sum of the terms' norms): a
// double-precision Newton step cannot lower it further.
bool AtRoundingLevel(double residual_norm, double terms_norm, const RiccatiOptions& o);

// The iterate X with its residual, closed loop and the closed loop's real Schur form (which
// serves the next step, the reported poles and the condition estimate). An iterate is accepted
// only if its closed loop is stable too (or the current one is not): near-boundary problems such
// as CAREX 2.5 converge linearly towards a closed loop on the axis and must not cross it by
// rounding.
class NewtonRefinement {
 public:
  // Evaluates the residual, closed loop and Schur form at the starting X (the Schur solution).
  NewtonRefinement(const RiccatiProblem& p, bool discrete, Eigen::MatrixXd X);

  // Up to options.max_newton_steps steps with the residual in double while it falls (and
  // converges at least 2x per step); returns the number accepted. `skip` (the start is at the
  // rounding level) takes none.
  int RefineInDouble(const RiccatiOptions& o, bool skip);

  // Up to options.max_extended_newton_steps further steps with the residual evaluated in
  // double-double, judged by the corrections (the first at most 10x the forward error bound
  // `error_bound` times ‖X‖, each next one at most half the previous); `omega_inv` is ‖Ω⁻¹‖ of
  // the current closed loop. Returns the number accepted; afterwards residual_norm() is the
  // double-precision residual again.
  int RefineWithExtendedResidual(const RiccatiOptions& o, double omega_inv, double error_bound);

  const Eigen::MatrixXd& X() const { return X_; }
  const ClosedLoop& closed_loop() const { return cl_; }
  const RealSchurForm& schur() const { return schur_; }
  double residual_norm() const { return rn_; }
  double terms_norm() const { return TermsNorm(p_, X_, discrete_); }

 private:
  enum class Residual { kDouble, kExtended };
  // One step from X with the residual `r`; `accept(‖Res(Xn)‖, ‖N‖)` judges it. On success
  // updates the iterate and stores ‖Res(Xn)‖ (in `residual`'s precision) and ‖N‖.
  template <typename Accept>
  bool Step(const Eigen::MatrixXd& r, Residual residual, const Accept& accept,
            double* next_residual_norm, double* step_norm);
  // Res(X) in the given precision and its norm (+inf when the double-double residual fails).
  double Measure(const Eigen::MatrixXd& X, Residual residual, Eigen::MatrixXd* r) const;

  const RiccatiProblem& p_;
  bool discrete_;
  Eigen::MatrixXd X_;
  Eigen::MatrixXd res_;  // residual of X_ (double, or double-double during the extended steps)
  double rn_ = 0.0;      // ‖res_‖_F
  ClosedLoop cl_;
  RealSchurForm schur_;
  bool stable_ = false;
};

}  // namespace vsds::riccati::internal
