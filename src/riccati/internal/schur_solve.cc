#include "riccati/internal/schur_solve.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "common/error.h"
#include "common/text.h"
#include "riccati/internal/lapack.h"
#include "riccati/internal/numeric_text.h"
#include "riccati/internal/residuals.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using cd = std::complex<double>;

// Diagonal state scaling t (powers of two) from balancing the Hamiltonian pattern
// [[|A|, |G|], [|Q|, |A|ᵀ]] and projecting the balancing onto diag(T, T⁻¹).
VectorXd StateScaling(const MatrixXd& A, const MatrixXd& G, const MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  MatrixXd H(2 * n, 2 * n);
  H << A.cwiseAbs(), G.cwiseAbs(), Q.cwiseAbs(), A.transpose().cwiseAbs();
  // Rows/columns that are entirely zero make dgebal leave the scale at 1, which is fine.
  VectorXd scale;
  VectorXd t = VectorXd::Ones(n);
  if (!BalancingScale(H, &scale)) return t;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = 0.5 * (std::log2(scale(i)) - std::log2(scale(n + i)));
    t(i) = std::exp2(std::round(e));
  }
  return t;
}

// The diagonal state scaling t and the scalar ρ that equalizes ‖T Q T‖ and ‖T⁻¹ G T⁻¹‖ (G the
// effective B R⁻¹ Bᵀ, or B Bᵀ when R is not invertible).
struct Scaling {
  VectorXd t;
  double rho = 1.0;
};

Scaling ChooseScaling(const RiccatiProblem& p, const RiccatiOptions& o) {
  Scaling sc{VectorXd::Ones(p.A.rows()), 1.0};
  if (!o.balance) return sc;
  MatrixXd Geff;
  if (p.has_b()) {
    Geff = RInvertible(p.R, o) ? MatrixXd(p.B * p.R.ldlt().solve(p.B.transpose()))
                               : MatrixXd(p.B * p.B.transpose());
  } else {
    Geff = p.G;
  }
  sc.t = StateScaling(p.A, Geff, p.Q);
  const VectorXd ti = sc.t.cwiseInverse();
  const double qn = (sc.t.asDiagonal() * p.Q * sc.t.asDiagonal()).norm();
  const double gn = (ti.asDiagonal() * Geff * ti.asDiagonal()).norm();
  if (qn > 0.0 && gn > 0.0) sc.rho = std::sqrt(qn / gn);
  return sc;
}

// Applies the diagonal scaling: A' = T⁻¹AT, B' = T⁻¹B, Q' = TQT/ρ, S' = TS/ρ, R' = R/ρ,
// G' = ρ T⁻¹GT⁻¹; then X = ρ T⁻¹ X' T⁻¹.
RiccatiProblem ScaleProblem(const RiccatiProblem& p, const VectorXd& t, double rho) {
  RiccatiProblem s;
  const VectorXd ti = t.cwiseInverse();
  s.A = ti.asDiagonal() * p.A * t.asDiagonal();
  s.Q = t.asDiagonal() * p.Q * t.asDiagonal() / rho;
  if (p.has_b()) {
    s.B = ti.asDiagonal() * p.B;
    s.R = p.R / rho;
    if (p.S.size() > 0) s.S = t.asDiagonal() * p.S / rho;
  } else {
    s.G = rho * (ti.asDiagonal() * p.G * ti.asDiagonal());
  }
  return s;
}

// Checks the computed spectrum (2n eigenvalues, β = 0 marking infinite ones) for boundary
// eigenvalues and an n/n split; throws ComputationError naming what failed.
void CheckDichotomy(const VectorXcd& eigenvalues, const VectorXd& beta, int sdim, Eigen::Index n,
                    bool discrete, double tol) {
  double min_dist = std::numeric_limits<double>::infinity();
  cd closest(0.0, 0.0);
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    if (beta(i) == 0.0) continue;
    const cd lam = eigenvalues(i);
    const double dist = discrete ? std::abs(std::abs(lam) - 1.0) / std::max(1.0, std::abs(lam))
                                 : std::abs(lam.real()) / std::max(1.0, std::abs(lam));
    if (dist < min_dist) {
      min_dist = dist;
      closest = lam;
    }
  }
  if (min_dist <= tol) {
    throw ComputationError(std::string("riccati: the ") +
                           (discrete
                                ? "symplectic pencil has an eigenvalue on the unit circle"
                                : "Hamiltonian pencil has an eigenvalue on the imaginary axis") +
                           " (λ = " + FormatComplex(closest) + ", relative distance " +
                           FormatSignificant(min_dist, 6) + "): no stabilizing solution");
  }
  if (sdim != n) {
    throw ComputationError("riccati: the pencil has " + std::to_string(sdim) +
                           " stable eigenvalues instead of " + std::to_string(n) +
                           ": no stabilizing solution");
  }
}

// Stable deflating subspace of (L, M) (2n × 2n) by ordered QZ; M empty means M = I and the
// ordered real Schur form of L (about half the work of the QZ) is used instead. Returns U
// (2n × n) spanning it. Throws ComputationError when the split is not n/n or an eigenvalue is
// on the boundary.
MatrixXd StableSubspace(const MatrixXd& L, const MatrixXd& M, bool discrete, double tol) {
  const Eigen::Index N = L.rows(), n = L.rows() / 2;
  VSDS_CHECK(M.size() > 0 || !discrete, "the unit-circle split needs the symplectic pencil");
  const OrderedDecomposition d =
      M.size() == 0
          ? OrderedRealSchur(L)
          : OrderedQz(L, M,
                      discrete ? StableRegion::kInsideUnitCircle : StableRegion::kLeftHalfPlane);
  VectorXcd eigenvalues(N);
  for (Eigen::Index i = 0; i < N; ++i) {
    const double bb = d.beta(i);
    eigenvalues(i) = bb == 0.0 ? cd(std::numeric_limits<double>::infinity(), 0.0)
                               : cd(d.alphar(i) / bb, d.alphai(i) / bb);
  }
  CheckDichotomy(eigenvalues, d.beta, d.stable_count, n, discrete, tol);
  return d.right_vectors.leftCols(n);
}

// R is well enough conditioned to form G = B R⁻¹ Bᵀ and work on the 2n × 2n Hamiltonian matrix
// (symplectic pencil) instead of the (2n + m) extended pencil: forming G then costs at most
// u·cond(R) relative in G, which the Newton refinement (on the original data) removes. 1e4
// keeps that loss to 4 digits; worse-conditioned or singular R (DAREX 1.1) use the extended pencil.
constexpr double kReducedFormMaxConditionR = 1e4;

bool UseReducedForm(const RiccatiProblem& p, const RiccatiOptions& o) {
  if (!p.has_b() || o.force_extended_pencil) return !p.has_b();
  const VectorXd ev =
      Eigen::SelfAdjointEigenSolver<MatrixXd>(Sym(p.R), Eigen::EigenvaluesOnly).eigenvalues();
  return ev.minCoeff() > 0.0 && ev.maxCoeff() <= kReducedFormMaxConditionR * ev.minCoeff();
}

// The 2n pencil (L, M) of the G form (given, or reduced with R ≻ 0: A − B R⁻¹ Sᵀ, B R⁻¹ Bᵀ,
// Q − S R⁻¹ Sᵀ). CARE: the Hamiltonian matrix L with M empty (= I, ordered real Schur).
void ReducedPencil(const RiccatiProblem& p, bool discrete, MatrixXd* L, MatrixXd* M) {
  const Eigen::Index n = p.A.rows();
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd A = p.A, G = p.G, Q = p.Q;
  if (p.has_b()) {
    const Eigen::LDLT<MatrixXd> r(p.R);
    G = Sym(p.B * r.solve(p.B.transpose()));
    if (p.S.size() > 0) {
      const MatrixXd RinvSt = r.solve(p.S.transpose());
      A = p.A - p.B * RinvSt;
      Q = Sym(p.Q - p.S * RinvSt);
    }
  }
  L->resize(2 * n, 2 * n);
  if (!discrete) {
    *L << A, -G, -Q, -A.transpose();
  } else {
    M->resize(2 * n, 2 * n);
    *L << A, MatrixXd::Zero(n, n), -Q, I;
    *M << I, G, MatrixXd::Zero(n, n), A.transpose();
  }
}

// The (2n + m) extended pencil with its input columns compressed away: the last 2n rows of Qᵀ
// (QR of the input columns) annihilate LL[:, 2n:]. The reflectors are applied directly (no
// explicit (2n+m)² orthogonal matrix).
void CompressedExtendedPencil(const RiccatiProblem& p, bool discrete, MatrixXd* L, MatrixXd* M) {
  const Eigen::Index n = p.A.rows(), m = p.B.cols();
  const MatrixXd I = MatrixXd::Identity(n, n);
  const MatrixXd S = CrossOrZero(p);
  MatrixXd LL = MatrixXd::Zero(2 * n + m, 2 * n + m), MM = MatrixXd::Zero(2 * n + m, 2 * n + m);
  if (!discrete) {
    LL << p.A, MatrixXd::Zero(n, n), p.B, -p.Q, -p.A.transpose(), -S, S.transpose(),
        p.B.transpose(), p.R;
    MM.topLeftCorner(2 * n, 2 * n).setIdentity();
  } else {
    LL << p.A, MatrixXd::Zero(n, n), p.B, -p.Q, I, -S, S.transpose(), MatrixXd::Zero(m, n), p.R;
    MM.block(0, 0, n, n) = I;
    MM.block(n, n, n, n) = p.A.transpose();
    MM.block(2 * n, n, m, n) = -p.B.transpose();
  }
  Eigen::HouseholderQR<MatrixXd> qr(LL.rightCols(m));
  MatrixXd LLc = LL.leftCols(2 * n), MMc = MM.leftCols(2 * n);
  LLc.applyOnTheLeft(qr.householderQ().adjoint());
  MMc.applyOnTheLeft(qr.householderQ().adjoint());
  *L = LLc.bottomRows(2 * n);
  *M = MMc.bottomRows(2 * n);
}

// X = U₂ U₁⁻¹ from the stable subspace U = [U₁; U₂], refused when U₁ is singular.
MatrixXd GraphSolution(const MatrixXd& U) {
  const Eigen::Index n = U.cols();
  const MatrixXd U1 = U.topRows(n), U2 = U.bottomRows(n);
  Eigen::FullPivLU<MatrixXd> lu(U1.transpose());
  const double rc = lu.rcond();
  if (!(rc > 100.0 * kEps)) {
    throw ComputationError(
        "riccati: the stable subspace has a singular first block (reciprocal "
        "condition " +
        FormatSignificant(rc, 6) + "): no stabilizing solution of the form [I; X]");
  }
  // X = U₂ U₁⁻¹  ⇔  U₁ᵀ Xᵀ = U₂ᵀ.
  const MatrixXd X = lu.solve(U2.transpose()).transpose();
  return Sym(X);
}

// Builds the pencil of the (scaled) problem, solves for X̃ = U₂ U₁⁻¹.
MatrixXd SchurSolve(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  MatrixXd L, M;
  if (UseReducedForm(p, o)) {
    ReducedPencil(p, discrete, &L, &M);
  } else {
    CompressedExtendedPencil(p, discrete, &L, &M);
  }
  return GraphSolution(StableSubspace(L, M, discrete, o.boundary_tolerance));
}

}  // namespace

SchurSolution SolveByOrderedSchur(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  const Scaling sc = ChooseScaling(p, o);
  const MatrixXd Xs = SchurSolve(ScaleProblem(p, sc.t, sc.rho), discrete, o);
  const VectorXd ti = sc.t.cwiseInverse();
  return {Sym(sc.rho * (ti.asDiagonal() * Xs * ti.asDiagonal())), sc.rho};
}

}  // namespace vsds::riccati::internal
