#pragma once
// Continuous and discrete algebraic Riccati equations (CARE / DARE).
//
//   CARE:  Aᵀ X + X A − (X B + S) R⁻¹ (Bᵀ X + Sᵀ) + Q = 0
//   DARE:  Aᵀ X A − X − (Aᵀ X B + S)(R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ) + Q = 0
//   G form (no B given): CARE  Aᵀ X + X A − X G X + Q = 0,
//                        DARE  Aᵀ X (I + G X)⁻¹ A − X + Q = 0   (G = B R⁻¹ Bᵀ)
//
// Method: the stabilizing solution is read off the stable deflating subspace of the extended
// (Hamiltonian / symplectic) pencil, computed by an ordered real QZ decomposition (LAPACK dgges
// with a stable-eigenvalue selector). With B given the (2n+m) extended pencil is used and its
// input columns are compressed away by a QR step, so R only needs to be invertible for the CARE;
// the DARE accepts a singular R (R + Bᵀ X B ≻ 0 is what matters). Before the QZ the problem is
// scaled by a diagonal state transformation obtained from balancing the Hamiltonian pattern
// (constrained to the symplectic structure, powers of two so no rounding is introduced) and by a
// scalar that equalizes ‖Q‖ and ‖G‖. The Schur solution is then refined by Newton steps
// (Kleinman for the CARE, Hewer for the DARE: one Lyapunov/Stein equation per step) as long as
// the residual keeps falling.
//
// Shapes, symmetry, R ≻ 0 (CARE) / R ⪰ 0 (DARE) and [Q S; Sᵀ R] ⪰ 0 are input conditions:
// violations throw vsds::InputError naming the condition. Lack of stabilizability or
// detectability, pencil eigenvalues on (or numerically on) the stability boundary and a failed
// subspace extraction mean no stabilizing solution: vsds::ComputationError naming the condition.
#include <Eigen/Dense>
#include <string>

#include "common/json_io.h"

namespace vsds::synthesis {

struct RiccatiOptions {
  // Scale the problem (state balancing + ‖Q‖/‖G‖ equalization) before the QZ. Off only for
  // experiments: unscaled problems like CAREX 2.3 lose digits.
  bool balance = true;
  // Maximum Newton (Kleinman/Hewer) refinement steps; each step is accepted only while the
  // residual falls, so this is a cap, not a count.
  int max_newton_steps = 8;
  // Fail when (Q, A) is not detectable (the stabilizing solution then need not be ⪰ 0). Modes
  // unobservable from Q on the stability boundary always fail: no stabilizing solution exists.
  bool require_detectable = true;
  // Run the PBH stabilizability/detectability tests before solving. They cost one SVD per
  // eigenvalue of A outside the stable region, O(n⁴) in all; without them a failure is still
  // diagnosed (wrong stable/unstable split of the pencil, eigenvalues on the boundary) but the
  // message cannot name the uncontrollable or unobservable mode.
  bool check_pbh = true;
  // Relative asymmetry ‖M − Mᵀ‖_F / ‖M‖_F accepted for Q, R, G: user files hold rounded numbers.
  double symmetry_tolerance = 1e-10;
  // Relative smallest singular value under which a PBH matrix counts as rank deficient.
  double rank_tolerance = 1e-10;
  // Relative distance ‖·‖ of a pencil eigenvalue to the imaginary axis / unit circle under which
  // it counts as on the boundary; eigenvalue pairs on the boundary are split by rounding alone.
  double boundary_tolerance = 1e-11;
  // Relative tolerance for the semidefiniteness of Q, G and [Q S; Sᵀ R].
  double psd_tolerance = 1e-12;

  bool IsValid(std::string* error) const;
};

// The equation's data. B empty ⇒ G form (G must be given, R and S are ignored).
struct RiccatiProblem {
  Eigen::MatrixXd A, B, Q, R, S, G;
  bool has_b() const { return B.size() > 0; }
};

struct RiccatiSummary {
  bool solved = false;
  std::string message = "not run";
  bool discrete = false;
  Eigen::MatrixXd X;  // stabilizing solution (symmetric)
  // Gain when B is given: CARE K = R⁻¹(Bᵀ X + Sᵀ), DARE K = (R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ); the
  // closed loop is A − B K. Empty in G form.
  Eigen::MatrixXd K;
  Eigen::VectorXcd closed_loop_poles;  // eigenvalues of A − B K (or A − G X, (I + G X)⁻¹ A)
  double residual_norm = std::numeric_limits<double>::quiet_NaN();      // ‖Res(X)‖_F
  // ‖Res(X)‖_F divided by the sum of the Frobenius norms of the equation's terms.
  double relative_residual = std::numeric_limits<double>::quiet_NaN();
  double schur_residual_norm = std::numeric_limits<double>::quiet_NaN();  // before Newton
  // First-order relative condition estimate of X: Byers' bound
  // ‖Ω⁻¹‖(‖Q‖ + 2‖A‖‖X‖ + ‖G‖‖X‖²)/‖X‖ (CARE; ‖X‖ → ‖X F‖ in the A and G terms for the DARE)
  // with ‖Ω⁻¹‖ of the closed-loop Lyapunov (Stein) operator estimated by power iteration.
  double condition_estimate = std::numeric_limits<double>::quiet_NaN();
  double stability_margin = std::numeric_limits<double>::quiet_NaN();  // −max Re λ or 1 − max|λ|
  int newton_steps = 0;
  double scaling_factor = 1.0;  // the scalar ρ with X = ρ X̃ in the scaled problem
  double time_s = 0.0;

  std::string BriefReport() const;
  std::string FullReport() const;
};

// Throws InputError / ComputationError as described above; a returned summary is solved.
RiccatiSummary SolveCare(const RiccatiProblem& problem, const RiccatiOptions& options = {});
RiccatiSummary SolveDare(const RiccatiProblem& problem, const RiccatiOptions& options = {});

// Residual of the equation at X (same forms as above).
Eigen::MatrixXd CareResidual(const RiccatiProblem& p, const Eigen::MatrixXd& X);
Eigen::MatrixXd DareResidual(const RiccatiProblem& p, const Eigen::MatrixXd& X);

// Solutions of the linear matrix equations used by the Newton steps (complex Schur,
// Bartels–Stewart). Throw ComputationError when the operator is singular.
//   Lyapunov: Fᵀ N + N F = M.     Stein: Fᵀ N F − N = M.
Eigen::MatrixXd SolveLyapunov(const Eigen::MatrixXd& F, const Eigen::MatrixXd& M);
Eigen::MatrixXd SolveStein(const Eigen::MatrixXd& F, const Eigen::MatrixXd& M);

// The `vsds riccati` problem file: {"A","Q","B","R"[,"S"]} or {"A","G","Q"}; an optional
// "format": "vsds.riccati/1" and free "name"/"source"/"X_exact" keys are accepted.
RiccatiProblem RiccatiProblemFromJson(const JsonReader& reader);
// {"X","K"?, "residual_norm", "relative_residual", "closed_loop_poles": [[re, im]...],
//  "condition_estimate", ...}
Json RiccatiSummaryToJson(const RiccatiSummary& summary);
// [[re, im], ...]
Json ComplexVectorToJson(const Eigen::VectorXcd& v);

}  // namespace vsds::synthesis
