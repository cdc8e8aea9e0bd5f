#include "synthesis/riccati.h"

#include <lapacke.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>

#include "common/error.h"

namespace vsds::synthesis {

namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using cd = std::complex<double>;

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::string Num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

std::string Shape(const MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

std::string ComplexText(cd z) {
  std::ostringstream s;
  s.precision(6);
  s << z.real() << (z.imag() < 0 ? "-" : "+") << std::abs(z.imag()) << "i";
  return s.str();
}

double RelativeAsymmetry(const MatrixXd& m) {
  const double n = m.norm();
  return n == 0.0 ? 0.0 : (m - m.transpose()).norm() / n;
}

MatrixXd Sym(const MatrixXd& m) { return 0.5 * (m + m.transpose()); }

// Smallest eigenvalue of a symmetric matrix relative to its size.
double MinEigenvalue(const MatrixXd& m) {
  if (m.size() == 0) return 0.0;
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(Sym(m), Eigen::EigenvaluesOnly)
      .eigenvalues()
      .minCoeff();
}

void RequireSymmetric(const MatrixXd& m, const char* name, const RiccatiOptions& o) {
  const double a = RelativeAsymmetry(m);
  if (a > o.symmetry_tolerance) {
    throw InputError(std::string("riccati: ") + name + " is not symmetric (relative asymmetry " +
                     Num(a) + " > " + Num(o.symmetry_tolerance) + ")");
  }
}

void RequireShape(const MatrixXd& m, Eigen::Index r, Eigen::Index c, const char* name) {
  if (m.rows() != r || m.cols() != c) {
    throw InputError(std::string("riccati: ") + name + " must be " + std::to_string(r) + "x" +
                     std::to_string(c) + ", got " + Shape(m));
  }
}

void RequireFinite(const MatrixXd& m, const char* name) {
  if (!m.allFinite()) throw InputError(std::string("riccati: ") + name + " has non-finite entries");
}

// True when λ is on the unstable side or on the boundary (within tol).
bool NotStable(cd lambda, bool discrete, double tol) {
  return discrete ? std::abs(lambda) >= 1.0 - tol : lambda.real() >= -tol * std::max(1.0, std::abs(lambda));
}

// Smallest singular value of a complex matrix relative to `scale` (LAPACK zgesvd, values only:
// an order of magnitude faster than a one-sided Jacobi SVD for the 64-state benchmarks).
double RelativeSmallestSingularValue(const MatrixXcd& m, double scale) {
  const lapack_int r = static_cast<lapack_int>(m.rows()), c = static_cast<lapack_int>(m.cols());
  MatrixXcd a = m;  // column major, overwritten
  VectorXd s(std::min(r, c));
  VectorXd superb(std::max<lapack_int>(1, std::min(r, c)));
  const lapack_int info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', r, c,
                                         reinterpret_cast<lapack_complex_double*>(a.data()), r,
                                         s.data(), nullptr, 1, nullptr, 1, superb.data());
  if (info != 0) throw ComputationError("riccati: SVD failed in the PBH test (zgesvd info " + std::to_string(info) + ")");
  const double smin = s.size() == 0 ? 0.0 : s.minCoeff();
  return smin / std::max(scale, std::numeric_limits<double>::min());
}

// PBH test: every eigenvalue λ of A not strictly stable must have rank [A − λI, M] = n.
void CheckStabilizable(const MatrixXd& A, const MatrixXd& M, bool discrete, const char* what,
                       const RiccatiOptions& o) {
  const Eigen::Index n = A.rows();
  const VectorXcd ev = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues();
  const double scale = std::max(A.norm() + M.norm(), 1.0);
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    if (!NotStable(ev(i), discrete, 1e-12)) continue;
    MatrixXcd pbh(n, n + M.cols());
    pbh.leftCols(n) = A.cast<cd>() - ev(i) * MatrixXcd::Identity(n, n);
    pbh.rightCols(M.cols()) = M.cast<cd>();
    const double smin = RelativeSmallestSingularValue(pbh, scale);
    if (smin < o.rank_tolerance) {
      throw ComputationError(std::string("riccati: (A, ") + what +
                             ") is not stabilizable: the mode λ = " + ComplexText(ev(i)) +
                             " is uncontrollable (PBH smallest singular value " + Num(smin) +
                             "); no stabilizing solution exists");
    }
  }
}

// Dual PBH test on (Q, A): unobservable modes on the boundary always fail; unstable unobservable
// modes fail when detectability is required.
void CheckDetectable(const MatrixXd& A, const MatrixXd& Qeff, bool discrete,
                     const RiccatiOptions& o) {
  const Eigen::Index n = A.rows();
  const VectorXcd ev = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues();
  const double scale = std::max(A.norm() + Qeff.norm(), 1.0);
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    if (!NotStable(ev(i), discrete, 1e-12)) continue;
    MatrixXcd pbh(2 * n, n);
    pbh.topRows(n) = A.cast<cd>() - ev(i) * MatrixXcd::Identity(n, n);
    pbh.bottomRows(n) = Qeff.cast<cd>();
    const double smin = RelativeSmallestSingularValue(pbh, scale);
    if (smin >= o.rank_tolerance) continue;
    const double dist = discrete ? std::abs(std::abs(ev(i)) - 1.0) : std::abs(ev(i).real());
    if (dist <= 1e-10 * std::max(1.0, std::abs(ev(i)))) {
      throw ComputationError(
          "riccati: (Q, A) has an unobservable mode on the " +
          std::string(discrete ? "unit circle" : "imaginary axis") + " at λ = " +
          ComplexText(ev(i)) + "; the pencil has eigenvalues on the boundary and no stabilizing "
          "solution exists");
    }
    if (o.require_detectable) {
      throw ComputationError("riccati: (Q, A) is not detectable: the unstable mode λ = " +
                             ComplexText(ev(i)) + " is unobservable from Q (PBH smallest "
                             "singular value " + Num(smin) + ")");
    }
  }
}

// Precondition checks shared by CARE and DARE. Returns the effective G (for scaling and G-form).
void CheckProblem(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw InputError("riccati: invalid options: " + err);
  const Eigen::Index n = p.A.rows();
  if (n == 0 || p.A.cols() != n) throw InputError("riccati: A must be square and non-empty, got " + Shape(p.A));
  RequireFinite(p.A, "A");
  RequireShape(p.Q, n, n, "Q");
  RequireFinite(p.Q, "Q");
  RequireSymmetric(p.Q, "Q", o);
  if (!p.has_b()) {
    RequireShape(p.G, n, n, "G");
    RequireFinite(p.G, "G");
    RequireSymmetric(p.G, "G", o);
    const double gmin = MinEigenvalue(p.G);
    if (gmin < -o.psd_tolerance * std::max(1.0, p.G.norm())) {
      throw InputError("riccati: G is not positive semidefinite (smallest eigenvalue " + Num(gmin) + ")");
    }
    const double qmin = MinEigenvalue(p.Q);
    if (qmin < -o.psd_tolerance * std::max(1.0, p.Q.norm())) {
      throw InputError("riccati: Q is not positive semidefinite (smallest eigenvalue " + Num(qmin) + ")");
    }
    if (o.check_pbh) {
      CheckStabilizable(p.A, p.G, discrete, "G", o);
      CheckDetectable(p.A, p.Q, discrete, o);
    }
    return;
  }
  if (p.B.rows() != n) throw InputError("riccati: B must have " + std::to_string(n) + " rows, got " + Shape(p.B));
  const Eigen::Index m = p.B.cols();
  RequireFinite(p.B, "B");
  RequireShape(p.R, m, m, "R");
  RequireFinite(p.R, "R");
  RequireSymmetric(p.R, "R", o);
  if (p.S.size() > 0) {
    RequireShape(p.S, n, m, "S");
    RequireFinite(p.S, "S");
  }
  const MatrixXd S = p.S.size() > 0 ? p.S : MatrixXd::Zero(n, m);
  const double rmin = MinEigenvalue(p.R);
  const double rscale = std::max(p.R.norm(), std::max(1.0, p.B.norm() * p.B.norm()));
  if (!discrete) {
    if (rmin <= o.psd_tolerance * std::max(1.0, p.R.norm())) {
      throw InputError("riccati: R is not positive definite (smallest eigenvalue " + Num(rmin) +
                       "); the CARE needs R ≻ 0");
    }
  } else if (rmin < -o.psd_tolerance * rscale) {
    throw InputError("riccati: R is not positive semidefinite (smallest eigenvalue " + Num(rmin) + ")");
  }
  // [Q S; Sᵀ R] ⪰ 0, i.e. Q − S R⁻¹ Sᵀ ⪰ 0 when R ≻ 0: the cost is non-negative.
  MatrixXd W(n + m, n + m);
  W << Sym(p.Q), S, S.transpose(), Sym(p.R);
  const double wmin = MinEigenvalue(W);
  if (wmin < -o.psd_tolerance * std::max(1.0, W.norm())) {
    if (rmin > 0.0) {
      const MatrixXd Qs = p.Q - S * p.R.ldlt().solve(S.transpose());
      throw InputError("riccati: Q - S R^-1 S^T is not positive semidefinite (smallest eigenvalue " +
                       Num(MinEigenvalue(Qs)) + ")");
    }
    throw InputError("riccati: [Q S; S^T R] is not positive semidefinite (smallest eigenvalue " +
                     Num(wmin) + ")");
  }
  if (!o.check_pbh) return;
  CheckStabilizable(p.A, p.B, discrete, "B", o);
  // Detectability of the effective pair: with R invertible the cross term is removed first.
  if (rmin > o.psd_tolerance * std::max(1.0, p.R.norm())) {
    const MatrixXd RinvSt = p.R.ldlt().solve(S.transpose());
    const MatrixXd Ar = p.A - p.B * RinvSt;
    const MatrixXd Qr = Sym(p.Q - S * RinvSt);
    CheckDetectable(Ar, Qr, discrete, o);
  } else {
    CheckDetectable(p.A, p.Q, discrete, o);
  }
}

// ---- Newton helpers ----

MatrixXd CrossOrZero(const RiccatiProblem& p) {
  return p.S.size() > 0 ? p.S : MatrixXd::Zero(p.A.rows(), p.B.cols());
}

// Closed-loop matrix and gain at X.
struct ClosedLoop {
  MatrixXd F, K;
};

ClosedLoop CareClosedLoop(const RiccatiProblem& p, const MatrixXd& X) {
  if (!p.has_b()) return {p.A - p.G * X, MatrixXd()};
  const MatrixXd K = p.R.ldlt().solve(p.B.transpose() * X + CrossOrZero(p).transpose());
  return {p.A - p.B * K, K};
}

ClosedLoop DareClosedLoop(const RiccatiProblem& p, const MatrixXd& X) {
  const Eigen::Index n = p.A.rows();
  if (!p.has_b()) {
    return {(MatrixXd::Identity(n, n) + p.G * X).partialPivLu().solve(p.A), MatrixXd()};
  }
  const MatrixXd M = p.R + p.B.transpose() * X * p.B;
  const MatrixXd K = M.partialPivLu().solve(p.B.transpose() * X * p.A + CrossOrZero(p).transpose());
  return {p.A - p.B * K, K};
}

double CareTermsNorm(const RiccatiProblem& p, const MatrixXd& X) {
  MatrixXd nl;
  if (p.has_b()) {
    const MatrixXd T = X * p.B + CrossOrZero(p);
    nl = T * p.R.ldlt().solve(T.transpose());
  } else {
    nl = X * p.G * X;
  }
  return p.Q.norm() + 2.0 * (p.A.transpose() * X).norm() + nl.norm();
}

double DareTermsNorm(const RiccatiProblem& p, const MatrixXd& X) {
  const Eigen::Index n = p.A.rows();
  MatrixXd nl;
  if (p.has_b()) {
    const MatrixXd T = p.A.transpose() * X * p.B + CrossOrZero(p);
    nl = T * (p.R + p.B.transpose() * X * p.B).partialPivLu().solve(T.transpose());
  } else {
    nl = p.A.transpose() * X * (MatrixXd::Identity(n, n) + p.G * X).partialPivLu().solve(p.A);
  }
  return p.Q.norm() + (p.A.transpose() * X * p.A).norm() + X.norm() + nl.norm();
}

// ---- ordered QZ ----

lapack_logical SelectLeftHalfPlane(const double* ar, const double* ai, const double* b) {
  (void)ai;
  // Finite eigenvalue with negative real part (β > 0 is LAPACK's convention).
  return (*b != 0.0 && (*ar / *b) < 0.0) ? 1 : 0;
}

lapack_logical SelectInsideUnitCircle(const double* ar, const double* ai, const double* b) {
  return std::hypot(*ar, *ai) < std::abs(*b) ? 1 : 0;
}

// Diagonal state scaling t (powers of two) from balancing the Hamiltonian pattern
// [[|A|, |G|], [|Q|, |A|ᵀ]] and projecting the balancing onto diag(T, T⁻¹).
VectorXd StateScaling(const MatrixXd& A, const MatrixXd& G, const MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  MatrixXd H(2 * n, 2 * n);
  H << A.cwiseAbs(), G.cwiseAbs(), Q.cwiseAbs(), A.transpose().cwiseAbs();
  // Rows/columns that are entirely zero make dgebal leave the scale at 1, which is fine.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Hr = H;
  lapack_int ilo = 0, ihi = 0;
  VectorXd scale(2 * n);
  const lapack_int info = LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', static_cast<lapack_int>(2 * n),
                                         Hr.data(), static_cast<lapack_int>(2 * n), &ilo, &ihi,
                                         scale.data());
  VectorXd t = VectorXd::Ones(n);
  if (info != 0) return t;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = 0.5 * (std::log2(scale(i)) - std::log2(scale(n + i)));
    t(i) = std::exp2(std::round(e));
  }
  return t;
}

// Stable deflating subspace of (L, M) (2n × 2n): returns U (2n × n) spanning it, and all the
// pencil's eigenvalues. Throws ComputationError when the split is not n/n.
MatrixXd StableSubspace(const MatrixXd& L, const MatrixXd& M, bool discrete, double tol,
                        VectorXcd* eigenvalues) {
  const lapack_int N = static_cast<lapack_int>(L.rows());
  const Eigen::Index n = L.rows() / 2;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor> a = L, b = M;
  MatrixXd vsl(N, N), vsr(N, N);
  VectorXd alphar(N), alphai(N), beta(N);
  lapack_int sdim = 0;
  const lapack_int info = LAPACKE_dgges(
      LAPACK_COL_MAJOR, 'N', 'V', 'S', discrete ? SelectInsideUnitCircle : SelectLeftHalfPlane, N,
      a.data(), N, b.data(), N, &sdim, alphar.data(), alphai.data(), beta.data(), vsl.data(), N,
      vsr.data(), N);
  if (info != 0) {
    throw ComputationError("riccati: the ordered QZ decomposition failed (LAPACK dgges info " +
                           std::to_string(info) +
                           (info == N + 2 ? ": reordering changed eigenvalues near the boundary)" : ")"));
  }
  eigenvalues->resize(N);
  double min_dist = std::numeric_limits<double>::infinity();
  cd closest(0.0, 0.0);
  for (lapack_int i = 0; i < N; ++i) {
    const double bb = beta(i);
    cd lam = bb == 0.0 ? cd(std::numeric_limits<double>::infinity(), 0.0)
                       : cd(alphar(i) / bb, alphai(i) / bb);
    (*eigenvalues)(i) = lam;
    if (bb == 0.0) continue;
    const double dist = discrete ? std::abs(std::abs(lam) - 1.0) / std::max(1.0, std::abs(lam))
                                 : std::abs(lam.real()) / std::max(1.0, std::abs(lam));
    if (dist < min_dist) {
      min_dist = dist;
      closest = lam;
    }
  }
  if (min_dist <= tol) {
    throw ComputationError(std::string("riccati: the ") +
                           (discrete ? "symplectic pencil has an eigenvalue on the unit circle"
                                     : "Hamiltonian pencil has an eigenvalue on the imaginary axis") +
                           " (λ = " + ComplexText(closest) + ", relative distance " + Num(min_dist) +
                           "): no stabilizing solution");
  }
  if (sdim != n) {
    throw ComputationError("riccati: the pencil has " + std::to_string(sdim) +
                           " stable eigenvalues instead of " + std::to_string(n) +
                           ": no stabilizing solution");
  }
  return vsr.leftCols(n);
}

// Builds the pencil of the (scaled) problem, solves for X̃ = U₂ U₁⁻¹.
MatrixXd SchurSolve(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o,
                    VectorXcd* pencil_eigenvalues) {
  const Eigen::Index n = p.A.rows();
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd L, M;
  if (!p.has_b()) {
    L.resize(2 * n, 2 * n);
    M.resize(2 * n, 2 * n);
    if (!discrete) {
      L << p.A, -p.G, -p.Q, -p.A.transpose();
      M.setIdentity();
    } else {
      L << p.A, MatrixXd::Zero(n, n), -p.Q, I;
      M << I, p.G, MatrixXd::Zero(n, n), p.A.transpose();
    }
  } else {
    const Eigen::Index m = p.B.cols();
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
    // Compress the input columns: the last 2n columns of Qᵀ annihilate LL[:, 2n:].
    Eigen::HouseholderQR<MatrixXd> qr(LL.rightCols(m));
    const MatrixXd Qf = qr.householderQ();
    const MatrixXd W = Qf.rightCols(2 * n).transpose();
    L = W * LL.leftCols(2 * n);
    M = W * MM.leftCols(2 * n);
  }
  const MatrixXd U = StableSubspace(L, M, discrete, o.boundary_tolerance, pencil_eigenvalues);
  const MatrixXd U1 = U.topRows(n), U2 = U.bottomRows(n);
  Eigen::FullPivLU<MatrixXd> lu(U1.transpose());
  const double rc = lu.rcond();
  if (!(rc > 100.0 * kEps)) {
    throw ComputationError("riccati: the stable subspace has a singular first block (reciprocal "
                           "condition " + Num(rc) + "): no stabilizing solution of the form [I; X]");
  }
  // X = U₂ U₁⁻¹  ⇔  U₁ᵀ Xᵀ = U₂ᵀ.
  const MatrixXd X = lu.solve(U2.transpose()).transpose();
  return Sym(X);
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

// Bartels–Stewart on the complex Schur form F = U T Uᴴ, computed once and reused for several
// right-hand sides. With F real, Fᵀ = U Tᴴ Uᴴ; the transformed unknown Y = Uᴴ N U solves a
// lower-triangular recursion column by column.
class SchurEquationSolver {
 public:
  SchurEquationSolver(const MatrixXd& F, bool stein) : stein_(stein), schur_(F) {
    if (schur_.info() != Eigen::Success) throw ComputationError("riccati: Schur decomposition failed");
    const MatrixXcd& T = schur_.matrixT();
    const double scale = std::max(T.norm(), 1.0);
    const Eigen::Index n = F.rows();
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i < n; ++i) {
        const cd d = stein ? T(j, j) * std::conj(T(i, i)) - 1.0 : std::conj(T(i, i)) + T(j, j);
        if (std::abs(d) <= 1e3 * kEps * scale * (stein ? scale : 1.0)) {
          throw ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                                 " operator is singular (eigenvalues " +
                                 (stein ? "with λᵢλⱼ = 1" : "with λᵢ + λⱼ = 0") + ")");
        }
      }
    }
  }

  MatrixXd Solve(const MatrixXd& M) const {
    const MatrixXcd& T = schur_.matrixT();
    const MatrixXcd& U = schur_.matrixU();
    const Eigen::Index n = T.rows();
    const MatrixXcd C = U.adjoint() * M.cast<cd>() * U;
    const MatrixXcd Th = T.adjoint();  // lower triangular
    MatrixXcd Y = MatrixXcd::Zero(n, n);
    MatrixXcd Mj(n, n);
    Eigen::VectorXcd acc(n), rhs(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      acc.setZero();
      for (Eigen::Index k = 0; k < j; ++k) acc += Y.col(k) * T(k, j);
      if (stein_) {
        Mj = T(j, j) * Th;
        Mj.diagonal().array() -= 1.0;
        rhs = C.col(j) - Th * acc;
      } else {
        Mj = Th;
        Mj.diagonal().array() += T(j, j);
        rhs = C.col(j) - acc;
      }
      Y.col(j) = Mj.triangularView<Eigen::Lower>().solve(rhs);
    }
    return (U * Y * U.adjoint()).real();
  }

 private:
  bool stein_;
  Eigen::ComplexSchur<MatrixXd> schur_;
};

// Power iteration for ‖Ω⁻¹‖ (Frobenius-induced) where Ω(N) = FᵀN + NF (continuous) or
// FᵀNF − N (discrete). The adjoint of Ω is Ω with F replaced by Fᵀ.
double InverseOperatorNormEstimate(const MatrixXd& F, bool discrete) {
  const Eigen::Index n = F.rows();
  const SchurEquationSolver forward(F, discrete);
  const SchurEquationSolver adjoint(F.transpose(), discrete);
  MatrixXd N = MatrixXd::Ones(n, n) / static_cast<double>(n);
  double est = 0.0;
  for (int it = 0; it < 5; ++it) {
    const MatrixXd Z = adjoint.Solve(forward.Solve(N));
    const double zn = Z.norm();
    if (!(zn > 0.0) || !std::isfinite(zn)) break;
    est = std::sqrt(zn / N.norm());
    N = Z / zn;
  }
  return est;
}

RiccatiSummary Solve(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckProblem(p, discrete, o);
  const Eigen::Index n = p.A.rows();
  RiccatiSummary s;
  s.discrete = discrete;

  // Scaling.
  VectorXd t = VectorXd::Ones(n);
  double rho = 1.0;
  if (o.balance) {
    MatrixXd Geff;
    if (p.has_b()) {
      const double rmin = MinEigenvalue(p.R);
      Geff = rmin > kEps * std::max(1.0, p.R.norm()) ? MatrixXd(p.B * p.R.ldlt().solve(p.B.transpose()))
                                                     : MatrixXd(p.B * p.B.transpose());
    } else {
      Geff = p.G;
    }
    t = StateScaling(p.A, Geff, p.Q);
    const VectorXd ti = t.cwiseInverse();
    const double qn = (t.asDiagonal() * p.Q * t.asDiagonal()).norm();
    const double gn = (ti.asDiagonal() * Geff * ti.asDiagonal()).norm();
    if (qn > 0.0 && gn > 0.0) rho = std::sqrt(qn / gn);
  }
  const RiccatiProblem ps = ScaleProblem(p, t, rho);
  VectorXcd pencil_ev;
  const MatrixXd Xs = SchurSolve(ps, discrete, o, &pencil_ev);
  const VectorXd ti = t.cwiseInverse();
  MatrixXd X = Sym(rho * (ti.asDiagonal() * Xs * ti.asDiagonal()));
  s.scaling_factor = rho;

  auto residual = [&](const MatrixXd& Xc) {
    return discrete ? DareResidual(p, Xc) : CareResidual(p, Xc);
  };
  MatrixXd res = residual(X);
  double rn = res.norm();
  s.schur_residual_norm = rn;

  // Newton refinement while the residual falls.
  for (int k = 0; k < o.max_newton_steps && rn > 0.0; ++k) {
    const ClosedLoop cl = discrete ? DareClosedLoop(p, X) : CareClosedLoop(p, X);
    MatrixXd N;
    try {
      N = discrete ? SolveStein(cl.F, -res) : SolveLyapunov(cl.F, -res);
    } catch (const ComputationError&) {
      break;  // singular operator at this iterate: keep the Schur solution
    }
    const MatrixXd Xn = Sym(X + N);
    const MatrixXd rnew = residual(Xn);
    const double rnn = rnew.norm();
    if (!(rnn < rn)) break;
    X = Xn;
    res = rnew;
    const double prev = rn;
    rn = rnn;
    ++s.newton_steps;
    if (rnn > 0.5 * prev) break;  // no longer quadratic: at the rounding floor
  }

  const ClosedLoop cl = discrete ? DareClosedLoop(p, X) : CareClosedLoop(p, X);
  s.X = X;
  s.K = cl.K;
  s.closed_loop_poles = Eigen::EigenSolver<MatrixXd>(cl.F, false).eigenvalues();
  s.residual_norm = rn;
  const double terms = discrete ? DareTermsNorm(p, X) : CareTermsNorm(p, X);
  s.relative_residual = terms > 0.0 ? rn / terms : rn;
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < s.closed_loop_poles.size(); ++i) {
    worst = std::max(worst, discrete ? std::abs(s.closed_loop_poles(i)) : s.closed_loop_poles(i).real());
  }
  s.stability_margin = discrete ? 1.0 - worst : -worst;
  if (!(s.stability_margin > 0.0)) {
    throw ComputationError("riccati: the computed solution does not stabilize the closed loop "
                           "(largest " + std::string(discrete ? "|pole| " : "Re pole ") + Num(worst) +
                           "): no stabilizing solution");
  }
  // Condition estimate (Byers' first-order bound): ‖Ω⁻¹‖(‖Q‖ + 2‖A‖‖X‖ + ‖G‖‖X‖²)/‖X‖, with
  // the closed-loop operator's inverse norm by power iteration.
  const double xn = X.norm();
  double omega_inv = 0.0;
  try {
    omega_inv = InverseOperatorNormEstimate(cl.F, discrete);
  } catch (const ComputationError&) {
    omega_inv = std::numeric_limits<double>::infinity();
  }
  // G = B R⁻¹ Bᵀ (the perturbed data); with a singular R (DARE only) the effective
  // B (R + Bᵀ X B)⁻¹ Bᵀ stands in.
  MatrixXd Geff;
  if (p.has_b()) {
    const bool r_invertible = MinEigenvalue(p.R) > o.psd_tolerance * std::max(1.0, p.R.norm());
    const MatrixXd Reff = r_invertible ? p.R : MatrixXd(p.R + p.B.transpose() * X * p.B);
    Geff = p.B * Reff.partialPivLu().solve(p.B.transpose());
  } else {
    Geff = p.G;
  }
  // Continuous: Ω(ΔX) = −ΔQ − (ΔAᵀX + XΔA) + XΔGX. Discrete (G form, F = (I + GX)⁻¹A):
  // Ω(ΔX) = −ΔQ − (ΔAᵀXF + FᵀXΔA) + (XF)ᵀΔG(XF). Hence ‖X‖ → ‖XF‖ in the A and G terms.
  const double xa = discrete ? (X * cl.F).norm() : xn;
  s.condition_estimate =
      xn > 0.0 ? omega_inv * (p.Q.norm() + 2.0 * p.A.norm() * xa + Geff.norm() * xa * xa) / xn
               : omega_inv * p.Q.norm();
  s.solved = true;
  s.message = std::string(discrete ? "DARE" : "CARE") + " solved (ordered QZ" +
              (o.balance ? " with scaling" : "") + ", " + std::to_string(s.newton_steps) +
              " Newton step(s))";
  s.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace

bool RiccatiOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (max_newton_steps < 0) return fail("max_newton_steps must be >= 0");
  if (!(symmetry_tolerance >= 0.0)) return fail("symmetry_tolerance must be >= 0");
  if (!(rank_tolerance > 0.0 && rank_tolerance < 1.0)) return fail("rank_tolerance must be in (0, 1)");
  if (!(boundary_tolerance >= 0.0 && boundary_tolerance < 1.0)) return fail("boundary_tolerance must be in [0, 1)");
  if (!(psd_tolerance >= 0.0)) return fail("psd_tolerance must be >= 0");
  return true;
}

MatrixXd CareResidual(const RiccatiProblem& p, const MatrixXd& X) {
  MatrixXd r = p.A.transpose() * X + X * p.A + p.Q;
  if (p.has_b()) {
    const MatrixXd T = X * p.B + CrossOrZero(p);
    r -= T * p.R.ldlt().solve(T.transpose());
  } else {
    r -= X * p.G * X;
  }
  return r;
}

MatrixXd DareResidual(const RiccatiProblem& p, const MatrixXd& X) {
  const Eigen::Index n = p.A.rows();
  if (!p.has_b()) {
    return p.A.transpose() * X * (MatrixXd::Identity(n, n) + p.G * X).partialPivLu().solve(p.A) - X + p.Q;
  }
  const MatrixXd T = p.A.transpose() * X * p.B + CrossOrZero(p);
  return p.A.transpose() * X * p.A - X -
         T * (p.R + p.B.transpose() * X * p.B).partialPivLu().solve(T.transpose()) + p.Q;
}

MatrixXd SolveLyapunov(const MatrixXd& F, const MatrixXd& M) {
  return SchurEquationSolver(F, false).Solve(M);
}
MatrixXd SolveStein(const MatrixXd& F, const MatrixXd& M) { return SchurEquationSolver(F, true).Solve(M); }

RiccatiSummary SolveCare(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return Solve(problem, false, options);
}

RiccatiSummary SolveDare(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return Solve(problem, true, options);
}

std::string RiccatiSummary::BriefReport() const {
  if (!solved) return "Riccati: " + message;
  std::ostringstream s;
  s.precision(3);
  s << (discrete ? "DARE" : "CARE") << ": n=" << X.rows() << ", residual " << residual_norm
    << " (relative " << relative_residual << "), condition ~" << condition_estimate << ", "
    << newton_steps << " Newton step(s), margin " << stability_margin;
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
    << "  scaling factor rho     " << scaling_factor << "\n"
    << "  stability margin       " << stability_margin << "\n"
    << "  closed-loop poles     ";
  for (Eigen::Index i = 0; i < closed_loop_poles.size(); ++i) s << " " << ComplexText(closed_loop_poles(i));
  s << "\n  time                   " << time_s << " s\n";
  return s.str();
}

RiccatiProblem RiccatiProblemFromJson(const JsonReader& r) {
  if (r.Has("format")) r.RequireFormat("vsds.riccati", {1});
  RiccatiProblem p;
  p.A = r.GetMatrix("A");
  p.Q = r.GetMatrix("Q");
  if (r.Has("B")) {
    if (r.Has("G")) r.Fail("G", "give either B (with R, optional S) or G, not both");
    p.B = r.GetMatrix("B");
    p.R = r.GetMatrix("R");
    if (r.Has("S")) p.S = r.GetMatrix("S");
  } else if (r.Has("G")) {
    p.G = r.GetMatrix("G");
    if (r.Has("S")) r.Fail("S", "the cross term S needs B and R (not the G form)");
  } else {
    r.Fail("B", "expected a matrix B (with R) or a matrix G");
  }
  // Shapes are user input: name the key.
  const Eigen::Index n = p.A.rows();
  if (p.A.cols() != n) r.Fail("A", "expected a square matrix, got " + Shape(p.A));
  if (p.Q.rows() != n || p.Q.cols() != n) r.Fail("Q", "expected " + std::to_string(n) + "x" + std::to_string(n) + ", got " + Shape(p.Q));
  if (p.has_b()) {
    if (p.B.rows() != n) r.Fail("B", "expected " + std::to_string(n) + " rows, got " + Shape(p.B));
    const Eigen::Index m = p.B.cols();
    if (p.R.rows() != m || p.R.cols() != m) r.Fail("R", "expected " + std::to_string(m) + "x" + std::to_string(m) + ", got " + Shape(p.R));
    if (p.S.size() > 0 && (p.S.rows() != n || p.S.cols() != m)) r.Fail("S", "expected " + std::to_string(n) + "x" + std::to_string(m) + ", got " + Shape(p.S));
  } else if (p.G.rows() != n || p.G.cols() != n) {
    r.Fail("G", "expected " + std::to_string(n) + "x" + std::to_string(n) + ", got " + Shape(p.G));
  }
  return p;
}

Json ComplexVectorToJson(const VectorXcd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(Json::array({v(i).real(), v(i).imag()}));
  return a;
}

Json RiccatiSummaryToJson(const RiccatiSummary& s) {
  Json j;
  j["equation"] = s.discrete ? "DARE" : "CARE";
  j["X"] = MatrixToJson(s.X);
  if (s.K.size() > 0) j["K"] = MatrixToJson(s.K);
  j["residual_norm"] = s.residual_norm;
  j["relative_residual"] = s.relative_residual;
  j["schur_residual_norm"] = s.schur_residual_norm;
  j["closed_loop_poles"] = ComplexVectorToJson(s.closed_loop_poles);
  j["condition_estimate"] = s.condition_estimate;
  j["stability_margin"] = s.stability_margin;
  j["newton_steps"] = s.newton_steps;
  j["time_s"] = s.time_s;
  return j;
}

}  // namespace vsds::synthesis
