#pragma once
// Continuous and discrete algebraic Riccati equations (CARE / DARE).
//
//   CARE:  Aᵀ X + X A − (X B + S) R⁻¹ (Bᵀ X + Sᵀ) + Q = 0
//   DARE:  Aᵀ X A − X − (Aᵀ X B + S)(R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ) + Q = 0
//   G form (no B given): CARE  Aᵀ X + X A − X G X + Q = 0,
//                        DARE  Aᵀ X (I + G X)⁻¹ A − X + Q = 0   (G = B R⁻¹ Bᵀ)
//
// Method: the stabilizing solution is read off the stable invariant (deflating) subspace of the
// Hamiltonian (symplectic) problem. With R well conditioned (cond(R) ≤ 1e4) or in the G form,
// G = B R⁻¹ Bᵀ is formed and the CARE uses the 2n Hamiltonian matrix with an ordered real Schur
// form (LAPACK dgees), the DARE the 2n symplectic pencil with an ordered QZ (dgges). Otherwise
// (R singular or ill conditioned; or force_extended_pencil) the (2n+m) extended pencil is used and
// its input columns compressed away by a QR step, so R only needs to be invertible for the CARE
// and the DARE accepts a singular R (R + Bᵀ X B ≻ 0 is what matters). Before that the problem is
// scaled by a diagonal state transformation obtained from balancing the Hamiltonian pattern
// (constrained to the symplectic structure, powers of two so no rounding is introduced) and by a
// scalar that equalizes ‖Q‖ and ‖G‖. The Schur solution is then refined by Newton steps
// (Kleinman for the CARE, Hewer for the DARE: one Lyapunov/Stein equation per step, by
// Bartels–Stewart on the real Schur form of the closed loop) as long as the residual falls and the
// closed loop stays stable; when the resulting error bound is still above ~1e-15, a few more steps
// use a residual evaluated in double-double arithmetic (see RiccatiOptions).
//
// Input conditions (vsds::InputError naming the condition): shapes, finiteness, symmetry of Q, R,
// G; R ≻ 0 for the CARE, R ⪰ 0 for the DARE (R + Bᵀ X B ≻ 0 is what matters there); G ⪰ 0 in the
// G form. Q and [Q S; Sᵀ R] may be indefinite (H∞-type and some LQ weights): the method needs only
// the dichotomy of the pencil, not a non-negative cost (RiccatiOptions::require_psd_weights
// restores the check for callers that want it).
//
// Existence conditions (vsds::ComputationError naming the condition; the CLI exits 1): a
// stabilizing solution exists iff (A, B) (resp. (A, G)) is stabilizable and the Hamiltonian
// (symplectic) pencil has no eigenvalue on the imaginary axis (unit circle). Checked as
//   * stabilizability: PBH on every eigenvalue of A that is not strictly stable, against the left
//     null space of B (G), so the test does not depend on how B is scaled;
//   * modes of A on the boundary that are unobservable from Q (after removing the cross term):
//     each is a pencil eigenvalue on the boundary, the only way that happens when Q ⪰ 0; tested
//     against the null space of Q, so Q = 1e-12·I is full rank, exactly as Q = I;
//   * every remaining boundary eigenvalue (possible with indefinite Q) by the pencil itself;
//   * the stable subspace being a graph [I; X] (first block invertible), and the closed loop
//     of the returned X being stable.
// Detectability of (Q, A) is NOT an existence condition: without it the stabilizing X still
// exists and (for Q ⪰ 0) is ⪰ 0, but it is no longer the only PSD solution: others leave the
// unstable mode Q does not see uncontrolled. (The former, required, check also misread CAREX 2.4
// and 2.6, whose tiny but nonzero Q a norm-relative PBH tolerance took for rank deficient.) It
// is available as an opt-in design check (RiccatiOptions::require_detectable) for users who want
// X to be the unique PSD solution, i.e. every unstable mode penalized.
//
// The `vsds riccati` problem and result files are read and written by riccati/riccati_io.h.
// The implementation is split by concern under riccati/internal/ (LAPACK wrappers, input and
// PBH checks, the ordered Schur/QZ solve, Newton refinement, double-double residuals,
// Bartels–Stewart, condition estimates); this header is the whole public API.
#include <Eigen/Dense>
#include <limits>
#include <string>

namespace vsds::riccati {

// Which equation: the continuous (CARE) or the discrete (DARE) algebraic Riccati equation.
enum class RiccatiEquation { kCare, kDare };
constexpr RiccatiEquation kAllRiccatiEquations[] = {RiccatiEquation::kCare, RiccatiEquation::kDare};
// "CARE" / "DARE".
const char* ToString(RiccatiEquation equation);
// Accepts "care"/"dare" in any case; false (and *equation unchanged) otherwise.
bool StringToRiccatiEquation(const std::string& name, RiccatiEquation* equation);

struct RiccatiOptions {
  // Scale the problem (state balancing + ‖Q‖/‖G‖ equalization) before the QZ. Off only for
  // experiments: unscaled problems like CAREX 2.3 lose digits.
  bool balance = true;
  // Maximum Newton (Kleinman/Hewer) refinement steps; each step is accepted only while the
  // residual falls and the closed loop stays stable, so this is a cap, not a count.
  int max_newton_steps = 8;
  // Newton is skipped when the Schur solution's relative residual (see RiccatiSummary) is already
  // at or below this: a step then cannot lower the residual of a double-precision evaluation, and
  // at n = 64 each step costs a real Schur form and a residual (about 20% of the solve). 4·eps
  // (~1e-15) is the level a backward-stable subspace extraction reaches on well-scaled data.
  double newton_skip_relative_residual = 4.0 * std::numeric_limits<double>::epsilon();
  // After the double-precision Newton steps, when the first-order forward error bound
  // (RiccatiSummary::forward_error_bound) still exceeds
  // extended_refinement_error_bound, up to this many further Newton steps with the residual
  // evaluated in double-double arithmetic (~32 digits). It recovers the digits a nearly singular
  // closed-loop operator would otherwise lose to the rounding of the residual (CAREX 2.4: 1.6e-10
  // → 1e-16). Each such step costs ~10x a double residual, so only problems that need it pay;
  // 0 disables.
  int max_extended_newton_steps = 3;
  // See max_extended_newton_steps. 1e-15 (~10 ulps): below it a double-double residual cannot
  // improve X stored in double by more than rounding.
  double extended_refinement_error_bound = 1e-15;
  // Always use the (2n + m) extended pencil with its QR compression. By default it is used only
  // when R is singular or ill-conditioned (cond(R) > 1e4); otherwise G = B R⁻¹ Bᵀ is formed and the
  // CARE uses the 2n Hamiltonian matrix with an ordered real Schur form (half the work of a QZ),
  // the DARE the 2n symplectic pencil. The Newton steps on the original data absorb the
  // u·cond(R) from forming G.
  bool force_extended_pencil = false;
  // Opt-in design check, off by default because it is not an existence condition: fail when an
  // unstable mode of A is unobservable from Q (the stabilizing X then still exists; for Q ⪰ 0
  // detectability is what makes it the unique PSD solution, i.e. every unstable mode is
  // penalized). Modes unobservable from Q *on the boundary* always fail (no stabilizing solution).
  bool require_detectable = false;
  // Refuse (InputError) an indefinite Q (G form) or [Q S; Sᵀ R] (B form): for callers whose
  // weights are costs and covariances by construction, where a negative weight is a typo, not an
  // H∞-type problem. Off by default (the solver needs only the dichotomy); synthesis turns it on
  // (SynthesisOptions::riccati).
  bool require_psd_weights = false;
  // Run the PBH stabilizability / boundary-mode tests before solving. They cost one small SVD per
  // eigenvalue of A outside the stable region, restricted to the null space of B (Q), so nothing
  // when B has full row rank (Q is nonsingular). Without them a failure is still diagnosed (wrong
  // stable/unstable split of the pencil, eigenvalues on the boundary) but the message cannot name
  // the uncontrollable or unobservable mode.
  bool check_pbh = true;
  // Compute the condition estimate (Byers' bound, power iteration on the closed-loop Lyapunov /
  // Stein operator in the Schur basis of the closed loop, which the solver has anyway): ~10
  // quasi-triangular solves, a few percent of the solve at n = 64. Off leaves it NaN.
  bool estimate_condition = true;
  // Relative asymmetry ‖M − Mᵀ‖_F / ‖M‖_F accepted for Q, R, G: user files hold rounded numbers.
  double symmetry_tolerance = 1e-10;
  // PBH: a mode counts as uncontrollable (unobservable) when the smallest singular value of
  // (A − λI) restricted to the left null space of B (the null space of Q) is below this times
  // max(‖A‖_F, |λ|). Null spaces are numerical: singular values (|eigenvalues|) at most
  // max(rows, cols)·eps times the largest, LAPACK's usual rank rule.
  double rank_tolerance = 1e-10;
  // Relative distance ‖·‖ of a pencil eigenvalue to the imaginary axis / unit circle under which
  // it counts as on the boundary; eigenvalue pairs on the boundary are split by rounding alone.
  double boundary_tolerance = 1e-11;
  // Relative tolerance for the definiteness of R and G.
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
  RiccatiEquation equation = RiccatiEquation::kCare;
  Eigen::MatrixXd X;  // stabilizing solution (symmetric)
  // Gain when B is given: CARE K = R⁻¹(Bᵀ X + Sᵀ), DARE K = (R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ); the
  // closed loop is A − B K. Empty in G form.
  Eigen::MatrixXd K;
  Eigen::VectorXcd closed_loop_poles;  // eigenvalues of A − B K (or A − G X, (I + G X)⁻¹ A)
  double residual_norm = std::numeric_limits<double>::quiet_NaN();  // ‖Res(X)‖_F
  // ‖Res(X)‖_F divided by the sum of the Frobenius norms of the equation's terms.
  double relative_residual = std::numeric_limits<double>::quiet_NaN();
  double schur_residual_norm = std::numeric_limits<double>::quiet_NaN();  // before Newton
  // First-order relative condition estimate of X: Byers' bound
  // ‖Ω⁻¹‖(‖Q‖ + 2‖A‖‖X‖ + ‖G‖‖X‖²)/‖X‖ (CARE; ‖X‖ → ‖X F‖ in the A and G terms for the DARE)
  // with ‖Ω⁻¹‖ of the closed-loop Lyapunov (Stein) operator estimated by power iteration.
  double condition_estimate = std::numeric_limits<double>::quiet_NaN();
  double stability_margin = std::numeric_limits<double>::quiet_NaN();  // −max Re λ or 1 − max|λ|
  int newton_steps = 0;
  int extended_newton_steps =
      0;  // further steps with a double-double residual (not in newton_steps)
  // First-order bound ‖Ω⁻¹‖·max(‖Res(X)‖, u·terms)/‖X‖ on the relative error of X before the
  // double-double steps: a residual evaluated in double is known only to u times the sum of the
  // norms of the equation's terms.
  double forward_error_bound = std::numeric_limits<double>::quiet_NaN();
  double scaling_factor = 1.0;  // the scalar ρ with X = ρ X̃ in the scaled problem
  double time_s = 0.0;
  // Per-phase wall times (s): input and PBH checks, scaling + pencil + ordered QZ + subspace
  // solve, Newton refinement (including the closed loop's real Schur form the final poles and
  // the condition estimate reuse), condition estimate.
  double time_checks_s = 0.0;
  double time_qz_s = 0.0;
  double time_newton_s = 0.0;
  double time_condition_s = 0.0;

  std::string BriefReport() const;
  std::string FullReport() const;
};

// Throws InputError / ComputationError as described above; a returned summary is solved.
// Shapes: A n×n, B n×m, Q n×n, R m×m, S n×m (or empty), G n×n (G form); X n×n, K m×n.
RiccatiSummary SolveRiccati(RiccatiEquation equation, const RiccatiProblem& problem,
                            const RiccatiOptions& options = {});
RiccatiSummary SolveCare(const RiccatiProblem& problem, const RiccatiOptions& options = {});
RiccatiSummary SolveDare(const RiccatiProblem& problem, const RiccatiOptions& options = {});

// Residual of the equation at X (same forms as above).
Eigen::MatrixXd CareResidual(const RiccatiProblem& p, const Eigen::Ref<const Eigen::MatrixXd>& X);
Eigen::MatrixXd DareResidual(const RiccatiProblem& p, const Eigen::Ref<const Eigen::MatrixXd>& X);

// Solutions of the linear matrix equations used by the Newton steps (Bartels–Stewart on the real
// Schur form of F, LAPACK dgees; 1×1 and 2×2 diagonal blocks). Throw ComputationError when the
// operator is (numerically) singular.
//   Lyapunov: Fᵀ N + N F = M.     Stein: Fᵀ N F − N = M.
Eigen::MatrixXd SolveLyapunov(const Eigen::Ref<const Eigen::MatrixXd>& F,
                              const Eigen::Ref<const Eigen::MatrixXd>& M);
Eigen::MatrixXd SolveStein(const Eigen::Ref<const Eigen::MatrixXd>& F,
                           const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace vsds::riccati
