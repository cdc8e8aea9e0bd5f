#include "synthesis/riccati.h"

#include <lapacke.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <functional>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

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
  return discrete ? std::abs(lambda) >= 1.0 - tol
                  : lambda.real() >= -tol * std::max(1.0, std::abs(lambda));
}

// Eigenvalues of a real square matrix (LAPACK dgeev, no vectors).
VectorXcd Eigenvalues(const MatrixXd& m) {
  const lapack_int n = static_cast<lapack_int>(m.rows());
  VectorXcd ev(n);
  if (n == 0) return ev;
  MatrixXd a = m;
  VectorXd wr(n), wi(n);
  const lapack_int info = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', n, a.data(), n, wr.data(),
                                        wi.data(), nullptr, 1, nullptr, 1);
  if (info != 0)
    throw ComputationError("riccati: eigenvalue computation failed (LAPACK dgeev info " +
                           std::to_string(info) + ")");
  for (lapack_int i = 0; i < n; ++i) ev(i) = cd(wr(i), wi(i));
  return ev;
}

// LAPACK's usual numerical-rank rule: singular values (|eigenvalues|) up to max(rows, cols)·eps
// times the largest are rounding noise of the data.
double NullSpaceThreshold(Eigen::Index rows, Eigen::Index cols, double largest) {
  return static_cast<double>(std::max<Eigen::Index>({rows, cols, 1})) * kEps * largest;
}

// Orthonormal basis (columns) of the numerical null space of a symmetric matrix.
MatrixXd SymmetricNullSpace(const MatrixXd& m) {
  const Eigen::Index n = m.rows();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(Sym(m));
  const VectorXd mu = es.eigenvalues().cwiseAbs();
  const double thr = NullSpaceThreshold(n, n, mu.size() > 0 ? mu.maxCoeff() : 0.0);
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (mu(i) <= thr) keep.push_back(i);
  }
  MatrixXd basis(n, static_cast<Eigen::Index>(keep.size()));
  for (size_t k = 0; k < keep.size(); ++k)
    basis.col(static_cast<Eigen::Index>(k)) = es.eigenvectors().col(keep[k]);
  return basis;
}

// Orthonormal basis of the numerical left null space {y : yᵀ B = 0} of an n × m matrix (LAPACK
// dgesvd with the full U).
MatrixXd LeftNullSpace(const MatrixXd& b) {
  const lapack_int n = static_cast<lapack_int>(b.rows()), m = static_cast<lapack_int>(b.cols());
  if (m == 0) return MatrixXd::Identity(n, n);
  MatrixXd a = b, u(n, n);
  VectorXd s(std::min(n, m)), superb(std::max<lapack_int>(1, std::min(n, m)));
  const lapack_int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'A', 'N', n, m, a.data(), n, s.data(),
                                         u.data(), n, nullptr, 1, superb.data());
  if (info != 0)
    throw ComputationError("riccati: SVD of B failed (LAPACK dgesvd info " + std::to_string(info) +
                           ")");
  const double thr = NullSpaceThreshold(n, m, s.size() > 0 ? s(0) : 0.0);
  Eigen::Index rank = 0;
  while (rank < s.size() && s(rank) > thr) ++rank;
  return u.rightCols(n - rank);
}

// Smallest singular value of a complex matrix (LAPACK zgesvd, values only).
double SmallestSingularValue(const MatrixXcd& m) {
  const lapack_int r = static_cast<lapack_int>(m.rows()), c = static_cast<lapack_int>(m.cols());
  if (r == 0 || c == 0) return std::numeric_limits<double>::infinity();
  MatrixXcd a = m;  // column major, overwritten
  VectorXd s(std::min(r, c));
  VectorXd superb(std::max<lapack_int>(1, std::min(r, c)));
  const lapack_int info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', r, c,
                                         reinterpret_cast<lapack_complex_double*>(a.data()), r,
                                         s.data(), nullptr, 1, nullptr, 1, superb.data());
  if (info != 0)
    throw ComputationError("riccati: SVD failed in the PBH test (zgesvd info " +
                           std::to_string(info) + ")");
  return s.minCoeff();
}

// PBH residual of the mode λ against the subspace spanned by `basis` (n × k, orthonormal):
// min over unit z of ‖(M − λI) basis z‖, relative to max(‖M‖_F, |λ|). Zero (to rounding) iff an
// eigenvector of M for λ lies in span(basis). Use M = A with the null space of Q (unobservable
// modes) and M = Aᵀ with the left null space of B (uncontrollable modes: yᵀ(A − λI) = 0, yᵀB = 0).
double RelativePbhResidual(const MatrixXd& M, double m_norm, cd lambda, const MatrixXd& basis) {
  MatrixXcd v = (M * basis).cast<cd>();
  v -= lambda * basis.cast<cd>();
  const double scale = std::max(m_norm, std::abs(lambda));
  const double smin = SmallestSingularValue(v);
  if (scale == 0.0) return smin == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return smin / scale;
}

// Relative distance of a mode of A to the stability boundary: |Re λ| / max(‖A‖_F, |λ|) (an
// eigenvalue is known to about eps·‖A‖, so that is the scale that decides "on the axis"), or
// ||λ| − 1| for the unit circle.
double BoundaryDistance(cd lambda, bool discrete, double a_norm) {
  if (discrete) return std::abs(std::abs(lambda) - 1.0);
  const double scale = std::max(a_norm, std::abs(lambda));
  return scale == 0.0 ? 0.0 : std::abs(lambda.real()) / scale;
}

// A mode of A this close (relative, see BoundaryDistance) to the boundary that is unobservable
// from Q is a pencil eigenvalue on the boundary. 1e-10 ≫ the eps·cond error of a computed
// eigenvalue of well-conditioned A, and ≪ any margin a design would use.
constexpr double kBoundaryModeTolerance = 1e-10;

// Existence conditions in PBH form on the feedback-reduced data (Ar = A − B R⁻¹ Sᵀ, Qr = Q −
// S R⁻¹ Sᵀ when R is invertible; the cross term does not change stabilizability):
// stabilizability of (Ar, B) [or (A, G): `control` is B or G], no mode on the boundary
// unobservable from Qr, and (opt-in) detectability.
void CheckPbh(const MatrixXd& Ar, const MatrixXd& control, bool control_is_symmetric,
              const MatrixXd& Qr, bool discrete, const char* control_name,
              const RiccatiOptions& o) {
  const MatrixXd uncontrollable_dirs =
      control_is_symmetric ? SymmetricNullSpace(control) : LeftNullSpace(control);
  const MatrixXd unobservable_dirs = SymmetricNullSpace(Qr);
  if (uncontrollable_dirs.cols() == 0 && unobservable_dirs.cols() == 0)
    return;  // full rank: nothing to test
  const VectorXcd ev = Eigenvalues(Ar);
  const double a_norm = Ar.norm();
  const MatrixXd ArT = Ar.transpose();
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    const cd lambda = ev(i);
    if (!NotStable(lambda, discrete, 1e-12)) continue;
    if (uncontrollable_dirs.cols() > 0) {
      const double r = RelativePbhResidual(ArT, a_norm, lambda, uncontrollable_dirs);
      if (r < o.rank_tolerance) {
        throw ComputationError(std::string("riccati: (A, ") + control_name +
                               ") is not stabilizable: the mode λ = " + ComplexText(lambda) +
                               " is uncontrollable (PBH smallest singular value " + Num(r) +
                               " relative to ‖A‖); no stabilizing solution exists");
      }
    }
    if (unobservable_dirs.cols() == 0) continue;
    const double r = RelativePbhResidual(Ar, a_norm, lambda, unobservable_dirs);
    if (r >= o.rank_tolerance) continue;
    if (BoundaryDistance(lambda, discrete, a_norm) <= kBoundaryModeTolerance) {
      throw ComputationError(
          "riccati: (Q, A) has an unobservable mode on the " +
          std::string(discrete ? "unit circle" : "imaginary axis") +
          " at λ = " + ComplexText(lambda) + " (PBH smallest singular value " + Num(r) +
          " relative to ‖A‖); the pencil has eigenvalues on the boundary and no stabilizing "
          "solution exists");
    }
    if (o.require_detectable) {
      throw ComputationError(
          "riccati: (Q, A) is not detectable: the unstable mode λ = " + ComplexText(lambda) +
          " is unobservable from Q (PBH smallest "
          "singular value " +
          Num(r) +
          " relative to ‖A‖); a stabilizing "
          "solution exists (require_detectable is an opt-in design check)");
    }
  }
}

// Input conditions shared by CARE and DARE, then (check_pbh) the PBH existence tests.
void CheckProblem(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw InputError("riccati: invalid options: " + err);
  const Eigen::Index n = p.A.rows();
  if (n == 0 || p.A.cols() != n)
    throw InputError("riccati: A must be square and non-empty, got " + Shape(p.A));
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
      throw InputError("riccati: G is not positive semidefinite (smallest eigenvalue " + Num(gmin) +
                       "); G = B R⁻¹ Bᵀ with R ≻ 0 is");
    }
    if (o.require_psd_weights) {
      const double qmin = MinEigenvalue(p.Q);
      if (qmin < -o.psd_tolerance * std::max(1.0, p.Q.norm())) {
        throw InputError("riccati: Q is not positive semidefinite (smallest eigenvalue " +
                         Num(qmin) + ")");
      }
    }
    if (o.check_pbh) CheckPbh(p.A, p.G, true, p.Q, discrete, "G", o);
    return;
  }
  if (p.B.rows() != n)
    throw InputError("riccati: B must have " + std::to_string(n) + " rows, got " + Shape(p.B));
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
    // Relative to ‖R‖ alone: R = 1e-12·I is as definite as R = I (cheap control, not singular).
    if (rmin <= o.psd_tolerance * p.R.norm()) {
      throw InputError("riccati: R is not positive definite (smallest eigenvalue " + Num(rmin) +
                       "); the CARE needs R ≻ 0");
    }
  } else if (rmin < -o.psd_tolerance * rscale) {
    throw InputError("riccati: R is not positive semidefinite (smallest eigenvalue " + Num(rmin) +
                     ")");
  }
  // Q and [Q S; Sᵀ R] may be indefinite unless the caller asks otherwise.
  if (o.require_psd_weights) {
    MatrixXd W(n + m, n + m);
    W << Sym(p.Q), S, S.transpose(), Sym(p.R);
    const double wmin = MinEigenvalue(W);
    if (wmin < -o.psd_tolerance * std::max(1.0, W.norm())) {
      if (rmin > 0.0) {
        const MatrixXd Qs = p.Q - S * p.R.ldlt().solve(S.transpose());
        throw InputError(
            "riccati: Q - S R^-1 S^T is not positive semidefinite (smallest eigenvalue " +
            Num(MinEigenvalue(Qs)) + ")");
      }
      throw InputError("riccati: [Q S; S^T R] is not positive semidefinite (smallest eigenvalue " +
                       Num(wmin) + ")");
    }
  }
  if (!o.check_pbh) return;
  if (rmin > o.psd_tolerance * p.R.norm() && p.S.size() > 0) {
    const MatrixXd RinvSt = p.R.ldlt().solve(S.transpose());
    CheckPbh(p.A - p.B * RinvSt, p.B, false, Sym(p.Q - S * RinvSt), discrete, "B", o);
  } else {
    CheckPbh(p.A, p.B, false, p.Q, discrete, "B", o);
  }
}

// ---- Newton helpers ----

// R ≻ 0 numerically, relative to its own size (R = 1e-12·I is invertible).
bool RInvertible(const MatrixXd& R, const RiccatiOptions& o) {
  return R.size() > 0 && MinEigenvalue(R) > o.psd_tolerance * R.norm();
}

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

// ---- double-double residual (about 32 significant digits) ----
//
// The Newton correction is only as good as the residual it is fed. Evaluated in double, the
// residual of X has a rounding floor of ~u·(‖A‖‖X‖ + ‖G‖‖X‖² + ‖Q‖); when the closed-loop operator
// is nearly singular (CAREX 2.4: closed-loop pole −1.4e-6 against ‖A‖ = 2) that floor alone
// allows ‖Ω⁻¹‖·u·‖A‖‖X‖ ≈ 1e-10 relative error in X although the rounded data determine X to
// 1e-16. Evaluating the residual in double-double (Dekker's error-free product and Knuth's sum:
// exact for the double inputs, no FMA or quad library needed) and taking a few more Newton
// steps recovers those digits. Used only when the double-precision error bound says it pays.
struct DD {
  double hi = 0.0, lo = 0.0;
};

inline DD TwoSum(double a, double b) {
  const double s = a + b;
  const double bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}
inline DD QuickTwoSum(double a, double b) {
  const double s = a + b;
  return {s, b - (s - a)};
}
// Dekker's split: a = hi + lo with 26-bit halves (no overflow for |a| < 1e300).
inline void Split(double a, double* hi, double* lo) {
  const double t = 134217729.0 * a;  // 2^27 + 1
  *hi = t - (t - a);
  *lo = a - *hi;
}
inline DD TwoProd(double a, double b) {
  const double p = a * b;
  double ah, al, bh, bl;
  Split(a, &ah, &al);
  Split(b, &bh, &bl);
  return {p, ((ah * bh - p) + ah * bl + al * bh) + al * bl};
}
inline DD operator+(DD a, DD b) {
  DD s = TwoSum(a.hi, b.hi);
  const DD t = TwoSum(a.lo, b.lo);
  s.lo += t.hi;
  s = QuickTwoSum(s.hi, s.lo);
  s.lo += t.lo;
  return QuickTwoSum(s.hi, s.lo);
}
inline DD operator-(DD a) { return {-a.hi, -a.lo}; }
inline DD operator-(DD a, DD b) { return a + (-b); }
inline DD operator*(DD a, DD b) {
  DD p = TwoProd(a.hi, b.hi);
  p.lo += a.hi * b.lo + a.lo * b.hi;
  return QuickTwoSum(p.hi, p.lo);
}
inline DD operator/(DD a, DD b) {
  const double q1 = a.hi / b.hi;
  DD r = a - b * DD{q1, 0.0};
  const double q2 = r.hi / b.hi;
  r = r - b * DD{q2, 0.0};
  const double q3 = r.hi / b.hi;
  return QuickTwoSum(q1, q2) + DD{q3, 0.0};
}

// Dense row-major double-double matrix with the few operations the residuals need.
struct DDMatrix {
  Eigen::Index rows = 0, cols = 0;
  std::vector<DD> v;
  DDMatrix(Eigen::Index r, Eigen::Index c) : rows(r), cols(c), v(static_cast<size_t>(r * c)) {}
  explicit DDMatrix(const MatrixXd& m) : DDMatrix(m.rows(), m.cols()) {
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index j = 0; j < cols; ++j) (*this)(i, j) = DD{m(i, j), 0.0};
  }
  DD& operator()(Eigen::Index i, Eigen::Index j) { return v[static_cast<size_t>(i * cols + j)]; }
  const DD& operator()(Eigen::Index i, Eigen::Index j) const {
    return v[static_cast<size_t>(i * cols + j)];
  }
  MatrixXd Rounded() const {
    MatrixXd m(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = (*this)(i, j).hi + (*this)(i, j).lo;
    return m;
  }
};

DDMatrix Mul(const DDMatrix& a, const DDMatrix& b, bool transpose_a = false) {
  const Eigen::Index r = transpose_a ? a.cols : a.rows, k = transpose_a ? a.rows : a.cols;
  DDMatrix c(r, b.cols);
  for (Eigen::Index i = 0; i < r; ++i) {
    for (Eigen::Index l = 0; l < k; ++l) {
      const DD ail = transpose_a ? a(l, i) : a(i, l);
      if (ail.hi == 0.0) continue;
      for (Eigen::Index j = 0; j < b.cols; ++j) c(i, j) = c(i, j) + ail * b(l, j);
    }
  }
  return c;
}

DDMatrix Transposed(const DDMatrix& a) {
  DDMatrix t(a.cols, a.rows);
  for (Eigen::Index i = 0; i < a.rows; ++i)
    for (Eigen::Index j = 0; j < a.cols; ++j) t(j, i) = a(i, j);
  return t;
}

void AddInPlace(DDMatrix* a, const DDMatrix& b, double sign) {
  for (size_t i = 0; i < a->v.size(); ++i) a->v[i] = a->v[i] + (sign > 0 ? b.v[i] : -b.v[i]);
}

// Solves M Z = Rhs by Gaussian elimination with partial pivoting in double-double. Returns false
// when M is singular to working precision.
bool SolveDD(DDMatrix m, DDMatrix rhs, DDMatrix* z) {
  const Eigen::Index n = m.rows;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Index piv = k;
    for (Eigen::Index i = k + 1; i < n; ++i)
      if (std::abs(m(i, k).hi) > std::abs(m(piv, k).hi)) piv = i;
    if (m(piv, k).hi == 0.0) return false;
    if (piv != k) {
      for (Eigen::Index j = 0; j < n; ++j) std::swap(m(k, j), m(piv, j));
      for (Eigen::Index j = 0; j < rhs.cols; ++j) std::swap(rhs(k, j), rhs(piv, j));
    }
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const DD f = m(i, k) / m(k, k);
      if (f.hi == 0.0) continue;
      for (Eigen::Index j = k; j < n; ++j) m(i, j) = m(i, j) - f * m(k, j);
      for (Eigen::Index j = 0; j < rhs.cols; ++j) rhs(i, j) = rhs(i, j) - f * rhs(k, j);
    }
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    for (Eigen::Index j = 0; j < rhs.cols; ++j) {
      DD acc = rhs(k, j);
      for (Eigen::Index l = k + 1; l < n; ++l) acc = acc - m(k, l) * rhs(l, j);
      rhs(k, j) = acc / m(k, k);
    }
  }
  *z = std::move(rhs);
  return true;
}

// Res(X) of the CARE / DARE (forms as in the header) in double-double, rounded to double at the
// end. X is symmetric (the solver symmetrizes), so Aᵀ X + X A = P + Pᵀ with P = Aᵀ X. Returns an
// empty matrix when an inner system is singular.
MatrixXd ResidualDD(const RiccatiProblem& p, const MatrixXd& Xd, bool discrete) {
  const Eigen::Index n = p.A.rows();
  const DDMatrix A(p.A), X(Xd), Q(p.Q);
  DDMatrix res = Q;
  if (!discrete) {
    const DDMatrix P = Mul(A, X, true);
    AddInPlace(&res, P, 1.0);
    AddInPlace(&res, Transposed(P), 1.0);
    if (p.has_b()) {
      DDMatrix T = Mul(X, DDMatrix(p.B));
      if (p.S.size() > 0) AddInPlace(&T, DDMatrix(p.S), 1.0);
      DDMatrix Z(0, 0);
      if (!SolveDD(DDMatrix(p.R), Transposed(T), &Z)) return MatrixXd();
      AddInPlace(&res, Mul(T, Z), -1.0);
    } else {
      AddInPlace(&res, Mul(Mul(X, DDMatrix(p.G)), X), -1.0);
    }
    return res.Rounded();
  }
  AddInPlace(&res, X, -1.0);
  if (p.has_b()) {
    const DDMatrix B(p.B);
    const DDMatrix XA = Mul(X, A), XB = Mul(X, B);
    AddInPlace(&res, Mul(A, XA, true), 1.0);
    DDMatrix T = Mul(A, XB, true);
    if (p.S.size() > 0) AddInPlace(&T, DDMatrix(p.S), 1.0);
    DDMatrix M = Mul(B, XB, true);
    AddInPlace(&M, DDMatrix(p.R), 1.0);
    DDMatrix Z(0, 0);
    if (!SolveDD(M, Transposed(T), &Z)) return MatrixXd();
    AddInPlace(&res, Mul(T, Z), -1.0);
  } else {
    DDMatrix IGX = Mul(DDMatrix(p.G), X);
    for (Eigen::Index i = 0; i < n; ++i) IGX(i, i) = IGX(i, i) + DD{1.0, 0.0};
    DDMatrix Y(0, 0);
    if (!SolveDD(IGX, A, &Y)) return MatrixXd();
    AddInPlace(&res, Mul(Mul(A, X, true), Y), 1.0);
  }
  return res.Rounded();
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
  const lapack_int info =
      LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', static_cast<lapack_int>(2 * n), Hr.data(),
                     static_cast<lapack_int>(2 * n), &ilo, &ihi, scale.data());
  VectorXd t = VectorXd::Ones(n);
  if (info != 0) return t;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = 0.5 * (std::log2(scale(i)) - std::log2(scale(n + i)));
    t(i) = std::exp2(std::round(e));
  }
  return t;
}

lapack_logical SelectLeftHalfPlaneMatrix(const double* wr, const double* wi) {
  (void)wi;
  return *wr < 0.0 ? 1 : 0;
}

// Checks the computed spectrum (2n eigenvalues, β = 0 marking infinite ones) for boundary
// eigenvalues and an n/n split; throws ComputationError naming what failed.
void CheckDichotomy(const VectorXcd& eigenvalues, const VectorXd& beta, lapack_int sdim,
                    Eigen::Index n, bool discrete, double tol) {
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
                           " (λ = " + ComplexText(closest) + ", relative distance " +
                           Num(min_dist) + "): no stabilizing solution");
  }
  if (sdim != n) {
    throw ComputationError("riccati: the pencil has " + std::to_string(sdim) +
                           " stable eigenvalues instead of " + std::to_string(n) +
                           ": no stabilizing solution");
  }
}

// Stable deflating subspace of (L, M) (2n × 2n) by ordered QZ (dgges); M empty means M = I and
// the ordered real Schur form of L (dgees, about half the work of the QZ) is used instead.
// Returns U (2n × n) spanning it and all the eigenvalues. Throws ComputationError when the
// split is not n/n or an eigenvalue is on the boundary.
MatrixXd StableSubspace(const MatrixXd& L, const MatrixXd& M, bool discrete, double tol,
                        VectorXcd* eigenvalues) {
  const lapack_int N = static_cast<lapack_int>(L.rows());
  const Eigen::Index n = L.rows() / 2;
  MatrixXd a = L;
  MatrixXd vsr(N, N);
  VectorXd alphar(N), alphai(N), beta = VectorXd::Ones(N);
  lapack_int sdim = 0;
  if (M.size() == 0) {
    VSDS_CHECK(!discrete, "the unit-circle split needs the symplectic pencil");
    const lapack_int info =
        LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'S', SelectLeftHalfPlaneMatrix, N, a.data(), N, &sdim,
                      alphar.data(), alphai.data(), vsr.data(), N);
    if (info != 0) {
      throw ComputationError(
          "riccati: the ordered Schur decomposition of the Hamiltonian failed "
          "(LAPACK dgees info " +
          std::to_string(info) +
          (info == N + 2 ? ": reordering changed eigenvalues near the boundary)" : ")"));
    }
  } else {
    MatrixXd b = M, vsl(1, 1);
    const lapack_int info = LAPACKE_dgges(LAPACK_COL_MAJOR, 'N', 'V', 'S',
                                          discrete ? SelectInsideUnitCircle : SelectLeftHalfPlane,
                                          N, a.data(), N, b.data(), N, &sdim, alphar.data(),
                                          alphai.data(), beta.data(), vsl.data(), 1, vsr.data(), N);
    if (info != 0) {
      throw ComputationError(
          "riccati: the ordered QZ decomposition failed (LAPACK dgges info " +
          std::to_string(info) +
          (info == N + 2 ? ": reordering changed eigenvalues near the boundary)" : ")"));
    }
  }
  eigenvalues->resize(N);
  for (lapack_int i = 0; i < N; ++i) {
    const double bb = beta(i);
    (*eigenvalues)(i) = bb == 0.0 ? cd(std::numeric_limits<double>::infinity(), 0.0)
                                  : cd(alphar(i) / bb, alphai(i) / bb);
  }
  CheckDichotomy(*eigenvalues, beta, sdim, n, discrete, tol);
  return vsr.leftCols(n);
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

// Builds the pencil of the (scaled) problem, solves for X̃ = U₂ U₁⁻¹.
MatrixXd SchurSolve(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o,
                    VectorXcd* pencil_eigenvalues) {
  const Eigen::Index n = p.A.rows();
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd L, M;
  if (UseReducedForm(p, o)) {
    // G form (given, or reduced with R ≻ 0: A − B R⁻¹ Sᵀ, B R⁻¹ Bᵀ, Q − S R⁻¹ Sᵀ).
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
    L.resize(2 * n, 2 * n);
    if (!discrete) {
      L << A, -G, -Q, -A.transpose();  // Hamiltonian matrix: M = I, ordered real Schur
    } else {
      M.resize(2 * n, 2 * n);
      L << A, MatrixXd::Zero(n, n), -Q, I;
      M << I, G, MatrixXd::Zero(n, n), A.transpose();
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
    // Compress the input columns: the last 2n rows of Qᵀ annihilate LL[:, 2n:]. The reflectors
    // are applied directly (no explicit (2n+m)² orthogonal matrix).
    Eigen::HouseholderQR<MatrixXd> qr(LL.rightCols(m));
    MatrixXd LLc = LL.leftCols(2 * n), MMc = MM.leftCols(2 * n);
    LLc.applyOnTheLeft(qr.householderQ().adjoint());
    MMc.applyOnTheLeft(qr.householderQ().adjoint());
    L = LLc.bottomRows(2 * n);
    M = MMc.bottomRows(2 * n);
  }
  const MatrixXd U = StableSubspace(L, M, discrete, o.boundary_tolerance, pencil_eigenvalues);
  const MatrixXd U1 = U.topRows(n), U2 = U.bottomRows(n);
  Eigen::FullPivLU<MatrixXd> lu(U1.transpose());
  const double rc = lu.rcond();
  if (!(rc > 100.0 * kEps)) {
    throw ComputationError(
        "riccati: the stable subspace has a singular first block (reciprocal "
        "condition " +
        Num(rc) + "): no stabilizing solution of the form [I; X]");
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

// Real Schur form F = U T Uᵀ (LAPACK dgees, no ordering): T upper quasi-triangular with 1×1 and
// 2×2 diagonal blocks, U orthogonal.
struct RealSchurForm {
  MatrixXd T, U;
  VectorXcd eigenvalues;
};

RealSchurForm ComputeRealSchur(const MatrixXd& F) {
  const lapack_int n = static_cast<lapack_int>(F.rows());
  RealSchurForm s;
  s.T = F;
  s.U.resize(n, n);
  VectorXd wr(n), wi(n);
  lapack_int sdim = 0;
  const lapack_int info = LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'N', nullptr, n, s.T.data(), n,
                                        &sdim, wr.data(), wi.data(), s.U.data(), n);
  if (info != 0)
    throw ComputationError("riccati: real Schur decomposition failed (LAPACK dgees info " +
                           std::to_string(info) + ")");
  s.eigenvalues.resize(n);
  for (lapack_int i = 0; i < n; ++i) s.eigenvalues(i) = cd(wr(i), wi(i));
  return s;
}

// Start indices of the diagonal blocks of a quasi-triangular T, plus n at the end.
std::vector<Eigen::Index> BlockStarts(const MatrixXd& T) {
  const Eigen::Index n = T.rows();
  std::vector<Eigen::Index> starts;
  for (Eigen::Index k = 0; k < n;) {
    starts.push_back(k);
    k += (k + 1 < n && T(k + 1, k) != 0.0) ? 2 : 1;
  }
  starts.push_back(n);
  return starts;
}

// Solves the bi × bj block equation Tiiᵀ Z Tjj − Z = R (Stein) or Tiiᵀ Z + Z Tjj = R (Lyapunov)
// through its Kronecker form (at most 4 × 4). Returns false when that system is singular.
bool SolveBlock(const MatrixXd& T, Eigen::Index ci, Eigen::Index bi, Eigen::Index cj,
                Eigen::Index bj, bool stein, const Eigen::Ref<const MatrixXd>& R,
                Eigen::Ref<MatrixXd> Z) {
  if (bi == 1 && bj == 1) {
    const double d = stein ? T(ci, ci) * T(cj, cj) - 1.0 : T(ci, ci) + T(cj, cj);
    if (d == 0.0) return false;
    Z(0, 0) = R(0, 0) / d;
    return true;
  }
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1>;
  const Eigen::Index q = bi * bj;
  Small K = Small::Zero(q, q);
  // vec is column major: index r + bi·c holds Z(r, c).
  for (Eigen::Index c = 0; c < bj; ++c) {
    for (Eigen::Index r = 0; r < bi; ++r) {
      for (Eigen::Index c2 = 0; c2 < bj; ++c2) {
        for (Eigen::Index r2 = 0; r2 < bi; ++r2) {
          double v;
          if (stein) {
            v = T(cj + c2, cj + c) * T(ci + r2, ci + r) - ((r == r2 && c == c2) ? 1.0 : 0.0);
          } else {
            v = (c == c2 ? T(ci + r2, ci + r) : 0.0) + (r == r2 ? T(cj + c2, cj + c) : 0.0);
          }
          K(r + bi * c, r2 + bi * c2) = v;
        }
      }
    }
  }
  SmallVec rhs(q);
  for (Eigen::Index c = 0; c < bj; ++c)
    for (Eigen::Index r = 0; r < bi; ++r) rhs(r + bi * c) = R(r, c);
  const Eigen::FullPivLU<Small> lu(K);
  if (!lu.isInvertible()) return false;
  const SmallVec z = lu.solve(rhs);
  for (Eigen::Index c = 0; c < bj; ++c)
    for (Eigen::Index r = 0; r < bi; ++r) Z(r, c) = z(r + bi * c);
  return true;
}

// Bartels–Stewart on quasi-triangular T: Tᵀ Y + Y T = C (Lyapunov) or Tᵀ Y T − Y = C (Stein),
// block column by block column; O(n³) in all. Throws ComputationError on a singular block.
MatrixXd SolveQuasiTriangular(const MatrixXd& T, const std::vector<Eigen::Index>& blocks,
                              const MatrixXd& C, bool stein) {
  const Eigen::Index n = T.rows();
  MatrixXd Y = MatrixXd::Zero(n, n);
  MatrixXd R(n, 2), W(n, 2), acc(2, 2), rhs(2, 2);
  for (size_t jb = 0; jb + 1 < blocks.size(); ++jb) {
    const Eigen::Index cj = blocks[jb], bj = blocks[jb + 1] - cj;
    // Column block j: Tᵀ Yⱼ (Tⱼⱼ) ∓ Yⱼ = Cⱼ − [Tᵀ] (Y(:, <j) T(<j, j)).
    R.leftCols(bj) = C.middleCols(cj, bj);
    if (cj > 0) {
      W.leftCols(bj).noalias() = Y.leftCols(cj) * T.block(0, cj, cj, bj);
      if (stein) {
        R.leftCols(bj).noalias() -= T.transpose() * W.leftCols(bj);
      } else {
        R.leftCols(bj) -= W.leftCols(bj);
      }
    }
    // Forward substitution over block rows (Tᵀ is lower quasi-triangular). The (at most 2 × 2)
    // accumulations are plain dot products over contiguous columns: with Eigen's dynamic block
    // expressions here the n² small blocks cost more than the O(n³) products above.
    for (size_t ib = 0; ib + 1 < blocks.size(); ++ib) {
      const Eigen::Index ci = blocks[ib], bi = blocks[ib + 1] - ci;
      for (Eigen::Index c = 0; c < bj; ++c) {
        const double* ycol = Y.data() + (cj + c) * n;  // column major: Y(0.., cj + c)
        for (Eigen::Index r = 0; r < bi; ++r) {
          const double* tcol = T.data() + (ci + r) * n;  // T(0.., ci + r)
          double sum = 0.0;
          for (Eigen::Index k = 0; k < ci; ++k) sum += tcol[k] * ycol[k];
          acc(r, c) = sum;
        }
      }
      for (Eigen::Index c = 0; c < bj; ++c) {
        for (Eigen::Index r = 0; r < bi; ++r) {
          double a = acc(r, c);
          if (stein) {
            a = acc(r, 0) * T(cj, cj + c) + (bj == 2 ? acc(r, 1) * T(cj + 1, cj + c) : 0.0);
          }
          rhs(r, c) = R(ci + r, c) - a;
        }
      }
      if (!SolveBlock(T, ci, bi, cj, bj, stein, rhs.topLeftCorner(bi, bj),
                      Y.block(ci, cj, bi, bj))) {
        throw ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                               " operator is singular (eigenvalues " +
                               (stein ? "with λᵢλⱼ = 1" : "with λᵢ + λⱼ = 0") + ")");
      }
    }
  }
  if (!Y.allFinite()) {
    throw ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                           " solve overflowed (operator numerically singular)");
  }
  return Y;
}

// The closed-loop Lyapunov (Stein) operator Ω(N) = FᵀN + NF (FᵀNF − N) on the real Schur form of
// F, computed once and reused for every right-hand side of the Newton steps and the condition
// estimate. The adjoint Ω*(N) = FN + NFᵀ (FNFᵀ − N) uses the same form, flipped: with P the
// reversal permutation, Fᵀ = (UP)(P Tᵀ P)(UP)ᵀ and P Tᵀ P is again upper quasi-triangular.
class SchurEquationSolver {
 public:
  SchurEquationSolver(RealSchurForm schur, bool stein) : stein_(stein), s_(std::move(schur)) {
    // Singular (to working precision) when λᵢ + λⱼ ≈ 0 (λᵢλⱼ ≈ 1): refuse rather than return
    // a solution dominated by rounding. Computed eigenvalues are known to ~eps·‖T‖, which moves
    // λᵢ + λⱼ by that much and λᵢλⱼ by that times max|λ|; 1e3 of those is "zero". (Not ‖T‖²
    // for Stein: a non-normal closed loop like DAREX 2.3's, ‖T‖ = 1e7 with |λ| < 1, would
    // read as singular and lose its Newton steps.)
    const VectorXcd& ev = s_.eigenvalues;
    const double scale = std::max(s_.T.norm(), 1.0);
    const double lmax = ev.size() > 0 ? ev.cwiseAbs().maxCoeff() : 0.0;
    const double thr = 1e3 * kEps * scale * (stein ? std::max(1.0, lmax) : 1.0);
    for (Eigen::Index j = 0; j < ev.size(); ++j) {
      for (Eigen::Index i = 0; i < ev.size(); ++i) {
        const cd d = stein ? ev(j) * std::conj(ev(i)) - 1.0 : std::conj(ev(i)) + ev(j);
        if (std::abs(d) <= thr) {
          throw ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                                 " operator is singular (eigenvalues " +
                                 (stein ? "with λᵢλⱼ = 1" : "with λᵢ + λⱼ = 0") + ")");
        }
      }
    }
    blocks_ = BlockStarts(s_.T);
    flipped_T_ = s_.T.transpose().reverse();
    flipped_blocks_ = BlockStarts(flipped_T_);
  }

  const RealSchurForm& schur() const { return s_; }

  // Ω(N) = M in the original coordinates.
  MatrixXd Solve(const MatrixXd& M) const {
    const MatrixXd C = s_.U.transpose() * M * s_.U;
    return s_.U * SolveQuasiTriangular(s_.T, blocks_, C, stein_) * s_.U.transpose();
  }

  // In Schur coordinates (Y = Uᵀ N U, a Frobenius isometry): Tᵀ Y + Y T = C (Tᵀ Y T − Y = C).
  MatrixXd SolveInSchurBasis(const MatrixXd& C) const {
    return SolveQuasiTriangular(s_.T, blocks_, C, stein_);
  }
  // The adjoint in Schur coordinates: T Y + Y Tᵀ = C (T Y Tᵀ − Y = C).
  MatrixXd SolveAdjointInSchurBasis(const MatrixXd& C) const {
    return SolveQuasiTriangular(flipped_T_, flipped_blocks_, C.reverse(), stein_).reverse();
  }

 private:
  bool stein_;
  RealSchurForm s_;
  std::vector<Eigen::Index> blocks_, flipped_blocks_;
  MatrixXd flipped_T_;
};

// Power iteration for ‖Ω⁻¹‖ (Frobenius-induced) in the Schur basis of the closed loop (the
// orthogonal change of basis leaves the norm unchanged): 5 steps of Ω⁻* Ω⁻¹.
double InverseOperatorNormEstimate(const SchurEquationSolver& solver) {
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

double StabilityMargin(const VectorXcd& poles, bool discrete) {
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    worst = std::max(worst, discrete ? std::abs(poles(i)) : poles(i).real());
  }
  return discrete ? 1.0 - worst : -worst;
}

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

RiccatiSummary Solve(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckProblem(p, discrete, o);
  const Eigen::Index n = p.A.rows();
  RiccatiSummary s;
  s.discrete = discrete;
  s.time_checks_s = Since(t0);

  // Scaling.
  const auto t_qz = std::chrono::steady_clock::now();
  VectorXd t = VectorXd::Ones(n);
  double rho = 1.0;
  if (o.balance) {
    MatrixXd Geff;
    if (p.has_b()) {
      Geff = RInvertible(p.R, o) ? MatrixXd(p.B * p.R.ldlt().solve(p.B.transpose()))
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
  s.time_qz_s = Since(t_qz);

  // Newton refinement (Kleinman / Hewer in residual-correction form: Ω_X(N) = −Res(X)) while the
  // residual falls. An iterate is accepted only if its closed loop is stable too (or the current
  // one is not): near-boundary problems such as CAREX 2.5 converge linearly towards a closed loop
  // on the axis and must not cross it by rounding. The real Schur form of each accepted closed
  // loop serves the next step, the reported poles and the condition estimate.
  const auto t_newton = std::chrono::steady_clock::now();
  auto residual = [&](const MatrixXd& Xc) {
    return discrete ? DareResidual(p, Xc) : CareResidual(p, Xc);
  };
  auto terms = [&](const MatrixXd& Xc) {
    return discrete ? DareTermsNorm(p, Xc) : CareTermsNorm(p, Xc);
  };
  auto closed_loop = [&](const MatrixXd& Xc) {
    return discrete ? DareClosedLoop(p, Xc) : CareClosedLoop(p, Xc);
  };
  MatrixXd res = residual(X);
  double rn = res.norm();
  s.schur_residual_norm = rn;
  double term_norm = terms(X);
  ClosedLoop cl = closed_loop(X);
  RealSchurForm schur = ComputeRealSchur(cl.F);
  bool stable = StabilityMargin(schur.eigenvalues, discrete) > 0.0;
  auto at_rounding_level = [&](double r, double tn) {
    return tn > 0.0 && r <= o.newton_skip_relative_residual * tn;
  };
  const bool skip_newton = at_rounding_level(rn, term_norm);
  // One Newton step from X with the residual `r` (double or double-double); `accept(‖Res(Xn)‖,
  // ‖N‖)` judges it. On success updates X, res, cl, schur, stable and returns true.
  auto newton_step =
      [&](const MatrixXd& r, const std::function<double(const MatrixXd&, MatrixXd*)>& measure,
          const std::function<bool(double, double)>& accept, double* next, double* step) {
        MatrixXd N;
        try {
          N = SchurEquationSolver(schur, discrete).Solve(-r);
        } catch (const ComputationError&) {
          return false;  // singular operator at this iterate: keep it
        }
        const MatrixXd Xn = Sym(X + N);
        if (!N.allFinite() || Xn == X) return false;  // the correction rounds away: converged
        MatrixXd rnew;
        const double rnn = measure(Xn, &rnew);
        *step = N.norm();
        if (!accept(rnn, *step)) return false;
        ClosedLoop cln = closed_loop(Xn);
        if (!cln.F.allFinite()) return false;
        RealSchurForm schur_n = ComputeRealSchur(cln.F);
        const bool stable_n = StabilityMargin(schur_n.eigenvalues, discrete) > 0.0;
        if (stable && !stable_n) return false;
        X = Xn;
        cl = std::move(cln);
        schur = std::move(schur_n);
        stable = stable_n;
        *next = rnn;
        res = std::move(rnew);
        return true;
      };
  auto measure_double = [&](const MatrixXd& Xc, MatrixXd* r) {
    *r = residual(Xc);
    return r->norm();
  };
  for (int k = 0; k < o.max_newton_steps && rn > 0.0 && !skip_newton; ++k) {
    double rnn = 0.0, step = 0.0;
    auto falls = [&](double r_new, double) { return r_new < rn; };
    if (!newton_step(res, measure_double, falls, &rnn, &step)) break;
    const double prev = rn;
    rn = rnn;
    ++s.newton_steps;
    // At the rounding floor, or no longer converging fast. (Near-boundary problems converge only
    // linearly, error halving per step, but their residual, quadratic in the error along the
    // nearly singular direction, still falls about 4x per step and passes this test.)
    if (at_rounding_level(rnn, terms(X)) || rnn > 0.5 * prev) break;
  }

  // ‖Ω⁻¹‖ of the closed loop, for the error bound that decides the double-double steps and for
  // the condition estimate.
  double omega_inv = std::numeric_limits<double>::quiet_NaN();
  auto inverse_operator_norm = [&]() {
    const auto tc = std::chrono::steady_clock::now();
    double v = std::numeric_limits<double>::infinity();
    try {
      v = InverseOperatorNormEstimate(SchurEquationSolver(schur, discrete));
    } catch (const ComputationError&) {
    }
    s.time_condition_s += Since(tc);
    return v;
  };
  if (o.max_extended_newton_steps > 0 || o.estimate_condition) omega_inv = inverse_operator_norm();
  const double xnorm = X.norm();
  // A residual evaluated in double is known only to ~u·(sum of the terms' norms), even when it
  // happens to round to 0 (CAREX 2.4), so that floor enters the bound.
  const double known_residual = std::max(rn, kEps * terms(X));
  s.forward_error_bound =
      xnorm > 0.0 ? omega_inv * known_residual / xnorm : std::numeric_limits<double>::quiet_NaN();
  if (o.max_extended_newton_steps > 0 &&
      s.forward_error_bound > o.extended_refinement_error_bound) {
    MatrixXd rdd = ResidualDD(p, X, discrete);
    double rddn = rdd.size() > 0 ? rdd.norm() : std::numeric_limits<double>::infinity();
    auto measure_dd = [&](const MatrixXd& Xc, MatrixXd* r) {
      *r = ResidualDD(p, Xc, discrete);
      return r->size() > 0 ? r->norm() : std::numeric_limits<double>::infinity();
    };
    // Judged by the corrections, not the residual: at this level the residual of the best double
    // X can exceed that of a worse one (DAREX 2.1: the rounded exact solution has a larger
    // residual than an X 6.5e-12 away), while Newton's corrections shrink until they round away.
    // The first must be consistent with the error bound (a first-order correction is at most
    // ‖Ω⁻¹‖‖Res‖; 10x for the estimate's slack), each next one at most half the previous.
    double prev_step = 10.0 * s.forward_error_bound * xnorm;
    for (int k = 0; k < o.max_extended_newton_steps && rdd.size() > 0 && rddn > 0.0; ++k) {
      // With the accurate residual the same bound may already say "done" (DAREX 4.1: X is exact
      // and its residual 0): no step, no Schur form to pay for.
      // Below u the correction would be under half an ulp of X: nothing left to gain.
      if (omega_inv * rddn / xnorm <= 0.5 * kEps) break;
      double next = 0.0, step = 0.0;
      auto shrinks = [&](double r_new, double n_norm) {
        return std::isfinite(r_new) && n_norm <= (k == 0 ? 1.0 : 0.5) * prev_step;
      };
      if (!newton_step(rdd, measure_dd, shrinks, &next, &step)) break;
      rdd = res;
      rddn = next;
      prev_step = step;
      ++s.extended_newton_steps;
    }
    res = residual(X);  // report the double-precision residual, as CareResidual / DareResidual
    rn = res.norm();
    if (s.extended_newton_steps > 0 && o.estimate_condition) omega_inv = inverse_operator_norm();
  }
  s.time_newton_s = Since(t_newton);

  s.X = X;
  s.K = cl.K;
  s.closed_loop_poles = schur.eigenvalues;
  s.residual_norm = rn;
  term_norm = terms(X);
  s.relative_residual = term_norm > 0.0 ? rn / term_norm : rn;
  s.stability_margin = StabilityMargin(s.closed_loop_poles, discrete);
  if (!(s.stability_margin > 0.0)) {
    throw ComputationError(
        "riccati: the computed solution does not stabilize the closed loop "
        "(largest " +
        std::string(discrete ? "|pole| " : "Re pole ") +
        Num(discrete ? 1.0 - s.stability_margin : -s.stability_margin) +
        "): no stabilizing solution");
  }
  if (o.estimate_condition) {
    const auto t_cond = std::chrono::steady_clock::now();
    // Condition estimate (Byers' first-order bound): ‖Ω⁻¹‖(‖Q‖ + 2‖A‖‖X‖ + ‖G‖‖X‖²)/‖X‖.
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
    const double xa = discrete ? (X * cl.F).norm() : xn;
    s.condition_estimate =
        xn > 0.0 ? omega_inv * (p.Q.norm() + 2.0 * p.A.norm() * xa + Geff.norm() * xa * xa) / xn
                 : omega_inv * p.Q.norm();
    s.time_condition_s += Since(t_cond);
  }
  s.solved = true;
  s.message = std::string(discrete ? "DARE" : "CARE") + " solved (ordered QZ" +
              (o.balance ? " with scaling" : "") + ", " + std::to_string(s.newton_steps) +
              " Newton step(s)" +
              (s.extended_newton_steps > 0 ? " + " + std::to_string(s.extended_newton_steps) +
                                                 " with a double-double residual"
                                           : "") +
              (skip_newton ? ", skipped: Schur residual at rounding level" : "") + ")";
  s.time_s = Since(t0);
  return s;
}

}  // namespace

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
    return p.A.transpose() * X * (MatrixXd::Identity(n, n) + p.G * X).partialPivLu().solve(p.A) -
           X + p.Q;
  }
  const MatrixXd T = p.A.transpose() * X * p.B + CrossOrZero(p);
  return p.A.transpose() * X * p.A - X -
         T * (p.R + p.B.transpose() * X * p.B).partialPivLu().solve(T.transpose()) + p.Q;
}

MatrixXd SolveLyapunov(const MatrixXd& F, const MatrixXd& M) {
  return SchurEquationSolver(ComputeRealSchur(F), false).Solve(M);
}
MatrixXd SolveStein(const MatrixXd& F, const MatrixXd& M) {
  return SchurEquationSolver(ComputeRealSchur(F), true).Solve(M);
}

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
    << newton_steps << " Newton step(s)";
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
    s << " " << ComplexText(closed_loop_poles(i));
  s << "\n  time                   " << time_s << " s (checks " << time_checks_s << ", QZ "
    << time_qz_s << ", Newton " << time_newton_s << ", condition " << time_condition_s << ")\n";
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
  if (p.Q.rows() != n || p.Q.cols() != n)
    r.Fail("Q", "expected " + std::to_string(n) + "x" + std::to_string(n) + ", got " + Shape(p.Q));
  if (p.has_b()) {
    if (p.B.rows() != n) r.Fail("B", "expected " + std::to_string(n) + " rows, got " + Shape(p.B));
    const Eigen::Index m = p.B.cols();
    if (p.R.rows() != m || p.R.cols() != m)
      r.Fail("R",
             "expected " + std::to_string(m) + "x" + std::to_string(m) + ", got " + Shape(p.R));
    if (p.S.size() > 0 && (p.S.rows() != n || p.S.cols() != m))
      r.Fail("S",
             "expected " + std::to_string(n) + "x" + std::to_string(m) + ", got " + Shape(p.S));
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
  j["extended_newton_steps"] = s.extended_newton_steps;
  j["forward_error_bound"] = s.forward_error_bound;
  j["time_s"] = s.time_s;
  j["phase_times_s"] = {{"checks", s.time_checks_s},
                        {"qz", s.time_qz_s},
                        {"newton", s.time_newton_s},
                        {"condition", s.time_condition_s}};
  return j;
}

}  // namespace vsds::synthesis
