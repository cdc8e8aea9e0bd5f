#include "riccati/internal/problem_checks.h"

#include <algorithm>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/text.h"
#include "riccati/internal/lapack.h"
#include "riccati/internal/numeric_text.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using cd = std::complex<double>;

void RequireSymmetric(const MatrixXd& m, const char* name, const RiccatiOptions& o) {
  const double a = RelativeAsymmetry(m);
  if (a > o.symmetry_tolerance) {
    throw InputError(std::string("riccati: ") + name + " is not symmetric (relative asymmetry " +
                     FormatSignificant(a, 6) + " > " + FormatSignificant(o.symmetry_tolerance, 6) +
                     ")");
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

// Orthonormal basis of the numerical left null space {y : yᵀ B = 0} of an n × m matrix (the
// trailing columns of the full U of its SVD).
MatrixXd LeftNullSpace(const MatrixXd& b) {
  const Eigen::Index n = b.rows(), m = b.cols();
  if (m == 0) return MatrixXd::Identity(n, n);
  VectorXd s;
  MatrixXd u;
  SingularValuesAndLeftVectors(b, "B", &s, &u);
  const double thr = NullSpaceThreshold(n, m, s.size() > 0 ? s(0) : 0.0);
  Eigen::Index rank = 0;
  while (rank < s.size() && s(rank) > thr) ++rank;
  return u.rightCols(n - rank);
}

// PBH residual of the mode λ against the subspace spanned by `basis` (n × k, orthonormal):
// min over unit z of ‖(M − λI) basis z‖, relative to max(‖M‖_F, |λ|). Zero (to rounding) iff an
// eigenvector of M for λ lies in span(basis). Use M = A with the null space of Q (unobservable
// modes) and M = Aᵀ with the left null space of B (uncontrollable modes: yᵀ(A − λI) = 0, yᵀB = 0).
double RelativePbhResidual(const MatrixXd& M, double m_norm, cd lambda, const MatrixXd& basis) {
  MatrixXcd v = (M * basis).cast<cd>();
  v -= lambda * basis.cast<cd>();
  const double scale = std::max(m_norm, std::abs(lambda));
  const double smin = SmallestSingularValue(v, "the PBH test");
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

// The unobservable mode λ of (Qr, Ar) (PBH residual r): on the boundary it rules out a
// stabilizing solution; elsewhere it fails only the opt-in detectability check.
void CheckUnobservableMode(cd lambda, double r, bool discrete, double a_norm,
                           const RiccatiOptions& o) {
  if (BoundaryDistance(lambda, discrete, a_norm) <= kBoundaryModeTolerance) {
    throw ComputationError(
        "riccati: (Q, A) has an unobservable mode on the " +
        std::string(discrete ? "unit circle" : "imaginary axis") + " at λ = " +
        FormatComplex(lambda) + " (PBH smallest singular value " + FormatSignificant(r, 6) +
        " relative to ‖A‖); the pencil has eigenvalues on the boundary and no stabilizing "
        "solution exists");
  }
  if (o.require_detectable) {
    throw ComputationError(
        "riccati: (Q, A) is not detectable: the unstable mode λ = " + FormatComplex(lambda) +
        " is unobservable from Q (PBH smallest "
        "singular value " +
        FormatSignificant(r, 6) +
        " relative to ‖A‖); a stabilizing "
        "solution exists (require_detectable is an opt-in design check)");
  }
}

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
                               ") is not stabilizable: the mode λ = " + FormatComplex(lambda) +
                               " is uncontrollable (PBH smallest singular value " +
                               FormatSignificant(r, 6) +
                               " relative to ‖A‖); no stabilizing solution exists");
      }
    }
    if (unobservable_dirs.cols() == 0) continue;
    const double r = RelativePbhResidual(Ar, a_norm, lambda, unobservable_dirs);
    if (r < o.rank_tolerance) CheckUnobservableMode(lambda, r, discrete, a_norm, o);
  }
}

// `why` (may be empty) is appended to the message.
void RequirePsd(const MatrixXd& m, const char* name, const char* why, const RiccatiOptions& o) {
  const double mmin = MinEigenvalue(m);
  if (mmin < -o.psd_tolerance * std::max(1.0, m.norm())) {
    throw InputError(std::string("riccati: ") + name +
                     " is not positive semidefinite (smallest eigenvalue " +
                     FormatSignificant(mmin, 6) + ")" + why);
  }
}

// G form: G ⪰ 0 (and Q ⪰ 0 on request), then PBH on (A, G).
void CheckGForm(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  const Eigen::Index n = p.A.rows();
  RequireShape(p.G, n, n, "G");
  RequireFinite(p.G, "G");
  RequireSymmetric(p.G, "G", o);
  RequirePsd(p.G, "G", "; G = B R⁻¹ Bᵀ with R ≻ 0 is", o);
  if (o.require_psd_weights) RequirePsd(p.Q, "Q", "", o);
  if (o.check_pbh) CheckPbh(p.A, p.G, true, p.Q, discrete, "G", o);
}

// [Q S; Sᵀ R] ⪰ 0, for callers whose weights are costs (RiccatiOptions::require_psd_weights).
void RequirePsdWeights(const RiccatiProblem& p, const MatrixXd& S, double rmin,
                       const RiccatiOptions& o) {
  const Eigen::Index n = p.A.rows(), m = p.B.cols();
  MatrixXd W(n + m, n + m);
  W << Sym(p.Q), S, S.transpose(), Sym(p.R);
  const double wmin = MinEigenvalue(W);
  if (wmin < -o.psd_tolerance * std::max(1.0, W.norm())) {
    if (rmin > 0.0) {
      const MatrixXd Qs = p.Q - S * p.R.ldlt().solve(S.transpose());
      throw InputError(
          "riccati: Q - S R^-1 S^T is not positive semidefinite (smallest eigenvalue " +
          FormatSignificant(MinEigenvalue(Qs), 6) + ")");
    }
    throw InputError("riccati: [Q S; S^T R] is not positive semidefinite (smallest eigenvalue " +
                     FormatSignificant(wmin, 6) + ")");
  }
}

// B form: shapes of B, R, S; R ≻ 0 (CARE) or R ⪰ 0 (DARE); optional PSD weights; PBH on the
// feedback-reduced data.
void CheckBForm(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o) {
  const Eigen::Index n = p.A.rows();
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
      throw InputError("riccati: R is not positive definite (smallest eigenvalue " +
                       FormatSignificant(rmin, 6) + "); the CARE needs R ≻ 0");
    }
  } else if (rmin < -o.psd_tolerance * rscale) {
    throw InputError("riccati: R is not positive semidefinite (smallest eigenvalue " +
                     FormatSignificant(rmin, 6) + ")");
  }
  // Q and [Q S; Sᵀ R] may be indefinite unless the caller asks otherwise.
  if (o.require_psd_weights) RequirePsdWeights(p, S, rmin, o);
  if (!o.check_pbh) return;
  if (rmin > o.psd_tolerance * p.R.norm() && p.S.size() > 0) {
    const MatrixXd RinvSt = p.R.ldlt().solve(S.transpose());
    CheckPbh(p.A - p.B * RinvSt, p.B, false, Sym(p.Q - S * RinvSt), discrete, "B", o);
  } else {
    CheckPbh(p.A, p.B, false, p.Q, discrete, "B", o);
  }
}

}  // namespace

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
  if (p.has_b()) {
    CheckBForm(p, discrete, o);
  } else {
    CheckGForm(p, discrete, o);
  }
}

}  // namespace vsds::riccati::internal
