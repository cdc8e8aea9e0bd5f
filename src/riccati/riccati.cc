#include "riccati/riccati.h"

#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "common/enum_names.h"
#include "common/error.h"
#include "common/text.h"
#include "riccati/internal/bartels_stewart.h"
#include "riccati/internal/condition.h"
#include "riccati/internal/newton.h"
#include "riccati/internal/numeric_text.h"
#include "riccati/internal/problem_checks.h"
#include "riccati/internal/residuals.h"
#include "riccati/internal/schur_solve.h"

namespace vsds::riccati {

namespace {

using Eigen::MatrixXd;

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// ‖Ω⁻¹‖ of the refined closed loop, its wall time added to the summary's condition phase.
double TimedInverseOperatorNorm(const internal::NewtonRefinement& newton, bool discrete,
                                RiccatiSummary* s) {
  const auto t = Clock::now();
  const double v = internal::InverseOperatorNorm(newton.schur(), discrete);
  s->time_condition_s += Since(t);
  return v;
}

// The refined iterate into the summary; throws ComputationError when its closed loop is not
// stable (no stabilizing solution).
void TakeSolution(const internal::NewtonRefinement& newton, bool discrete, RiccatiSummary* s) {
  s->X = newton.X();
  s->K = newton.closed_loop().K;
  s->closed_loop_poles = newton.schur().eigenvalues;
  s->residual_norm = newton.residual_norm();
  const double term_norm = newton.terms_norm();
  s->relative_residual = term_norm > 0.0 ? s->residual_norm / term_norm : s->residual_norm;
  s->stability_margin = internal::StabilityMargin(s->closed_loop_poles, discrete);
  if (!(s->stability_margin > 0.0)) {
    throw ComputationError(
        "riccati: the computed solution does not stabilize the closed loop "
        "(largest " +
        std::string(discrete ? "|pole| " : "Re pole ") +
        FormatSignificant(discrete ? 1.0 - s->stability_margin : -s->stability_margin, 6) +
        "): no stabilizing solution");
  }
}

std::string SolvedMessage(const RiccatiSummary& s, const RiccatiOptions& o, bool skipped_newton) {
  return std::string(ToString(s.equation)) + " solved (ordered QZ" +
         (o.balance ? " with scaling" : "") + ", " + std::to_string(s.newton_steps) +
         " Newton step(s)" +
         (s.extended_newton_steps > 0
              ? " + " + std::to_string(s.extended_newton_steps) + " with a double-double residual"
              : "") +
         (skipped_newton ? ", skipped: Schur residual at rounding level" : "") + ")";
}

// Checks, ordered Schur/QZ solve, Newton refinement in double, then (when the error bound asks
// for it) in double-double, solution and condition estimate; each phase timed.
RiccatiSummary Solve(const RiccatiProblem& p, RiccatiEquation equation, const RiccatiOptions& o) {
  const bool discrete = equation == RiccatiEquation::kDare;
  const auto t0 = Clock::now();
  internal::CheckProblem(p, discrete, o);
  RiccatiSummary s;
  s.equation = equation;
  s.time_checks_s = Since(t0);

  const auto t_qz = Clock::now();
  internal::SchurSolution schur = internal::SolveByOrderedSchur(p, discrete, o);
  s.scaling_factor = schur.scaling_factor;
  s.time_qz_s = Since(t_qz);

  const auto t_newton = Clock::now();
  internal::NewtonRefinement newton(p, discrete, std::move(schur.X));
  s.schur_residual_norm = newton.residual_norm();
  const bool skip_newton =
      internal::AtRoundingLevel(newton.residual_norm(), newton.terms_norm(), o);
  s.newton_steps = newton.RefineInDouble(o, skip_newton);
  // ‖Ω⁻¹‖ of the closed loop, for the error bound that decides the double-double steps and for
  // the condition estimate.
  double omega_inv = std::numeric_limits<double>::quiet_NaN();
  if (o.max_extended_newton_steps > 0 || o.estimate_condition) {
    omega_inv = TimedInverseOperatorNorm(newton, discrete, &s);
  }
  s.forward_error_bound = internal::ForwardErrorBound(omega_inv, newton.residual_norm(),
                                                      newton.terms_norm(), newton.X().norm());
  if (o.max_extended_newton_steps > 0 &&
      s.forward_error_bound > o.extended_refinement_error_bound) {
    s.extended_newton_steps =
        newton.RefineWithExtendedResidual(o, omega_inv, s.forward_error_bound);
    if (s.extended_newton_steps > 0 && o.estimate_condition) {
      omega_inv = TimedInverseOperatorNorm(newton, discrete, &s);
    }
  }
  s.time_newton_s = Since(t_newton);

  TakeSolution(newton, discrete, &s);
  if (o.estimate_condition) {
    const auto t_cond = Clock::now();
    s.condition_estimate =
        internal::ConditionEstimate(p, s.X, newton.closed_loop().F, omega_inv, discrete, o);
    s.time_condition_s += Since(t_cond);
  }
  s.solved = true;
  s.message = SolvedMessage(s, o, skip_newton);
  s.time_s = Since(t0);
  return s;
}

}  // namespace

const char* ToString(RiccatiEquation equation) {
  switch (equation) {
    case RiccatiEquation::kCare:
      return "CARE";
    case RiccatiEquation::kDare:
      return "DARE";
  }
  return "unknown";
}

bool StringToRiccatiEquation(const std::string& name, RiccatiEquation* equation) {
  std::string upper = name;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return StringToEnum(upper, kAllRiccatiEquations, ToString, equation);
}

bool RiccatiOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (max_newton_steps < 0) return fail("max_newton_steps must be >= 0");
  if (max_extended_newton_steps < 0) return fail("max_extended_newton_steps must be >= 0");
  if (!(extended_refinement_error_bound >= 0.0))
    return fail("extended_refinement_error_bound must be >= 0");
  if (!(symmetry_tolerance >= 0.0)) return fail("symmetry_tolerance must be >= 0");
  if (!(rank_tolerance > 0.0 && rank_tolerance < 1.0))
    return fail("rank_tolerance must be in (0, 1)");
  if (!(boundary_tolerance >= 0.0 && boundary_tolerance < 1.0))
    return fail("boundary_tolerance must be in [0, 1)");
  if (!(psd_tolerance >= 0.0)) return fail("psd_tolerance must be >= 0");
  if (!(newton_skip_relative_residual >= 0.0))
    return fail("newton_skip_relative_residual must be >= 0");
  return true;
}

MatrixXd CareResidual(const RiccatiProblem& p, const Eigen::Ref<const MatrixXd>& X) {
  return internal::ResidualAt(p, X, false);
}

MatrixXd DareResidual(const RiccatiProblem& p, const Eigen::Ref<const MatrixXd>& X) {
  return internal::ResidualAt(p, X, true);
}

MatrixXd SolveLyapunov(const Eigen::Ref<const MatrixXd>& F, const Eigen::Ref<const MatrixXd>& M) {
  return internal::SchurEquationSolver(internal::RealSchur(F), false).Solve(M);
}

MatrixXd SolveStein(const Eigen::Ref<const MatrixXd>& F, const Eigen::Ref<const MatrixXd>& M) {
  return internal::SchurEquationSolver(internal::RealSchur(F), true).Solve(M);
}

RiccatiSummary SolveRiccati(RiccatiEquation equation, const RiccatiProblem& problem,
                            const RiccatiOptions& options) {
  return Solve(problem, equation, options);
}

RiccatiSummary SolveCare(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return Solve(problem, RiccatiEquation::kCare, options);
}

RiccatiSummary SolveDare(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return Solve(problem, RiccatiEquation::kDare, options);
}

std::string RiccatiSummary::BriefReport() const {
  if (!solved) return "Riccati: " + message;
  std::ostringstream s;
  s.precision(3);
  s << ToString(equation) << ": n=" << X.rows() << ", residual " << residual_norm << " (relative "
    << relative_residual << "), condition ~" << condition_estimate << ", " << newton_steps
    << " Newton step(s)";
  if (extended_newton_steps > 0) s << " + " << extended_newton_steps << " double-double";
  s << ", margin " << stability_margin;
  return s.str();
}

std::string RiccatiSummary::FullReport() const {
  if (!solved) return "Riccati: " + message + "\n";
  std::ostringstream s;
  s.precision(6);
  s << message << "\n"
    << "  residual after Schur   " << schur_residual_norm << "\n"
    << "  residual               " << residual_norm << "\n"
    << "  relative residual      " << relative_residual << "\n"
    << "  condition estimate     " << condition_estimate << "\n"
    << "  forward error bound    " << forward_error_bound << " (before " << extended_newton_steps
    << " double-double Newton step(s))\n"
    << "  scaling factor rho     " << scaling_factor << "\n"
    << "  stability margin       " << stability_margin << "\n"
    << "  closed-loop poles     ";
  for (Eigen::Index i = 0; i < closed_loop_poles.size(); ++i)
    s << " " << FormatComplex(closed_loop_poles(i));
  s << "\n  time                   " << time_s << " s (checks " << time_checks_s << ", QZ "
    << time_qz_s << ", Newton " << time_newton_s << ", condition " << time_condition_s << ")\n";
  return s.str();
}

}  // namespace vsds::riccati
