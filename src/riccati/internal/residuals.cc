#include "riccati/internal/residuals.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "riccati/internal/double_double.h"
#include "riccati/internal/numeric_text.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXd;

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

MatrixXd CareResidualAt(const RiccatiProblem& p, const MatrixXd& X) {
  MatrixXd r = p.A.transpose() * X + X * p.A + p.Q;
  if (p.has_b()) {
    const MatrixXd T = X * p.B + CrossOrZero(p);
    r -= T * p.R.ldlt().solve(T.transpose());
  } else {
    r -= X * p.G * X;
  }
  return r;
}

MatrixXd DareResidualAt(const RiccatiProblem& p, const MatrixXd& X) {
  const Eigen::Index n = p.A.rows();
  if (!p.has_b()) {
    return p.A.transpose() * X * (MatrixXd::Identity(n, n) + p.G * X).partialPivLu().solve(p.A) -
           X + p.Q;
  }
  const MatrixXd T = p.A.transpose() * X * p.B + CrossOrZero(p);
  return p.A.transpose() * X * p.A - X -
         T * (p.R + p.B.transpose() * X * p.B).partialPivLu().solve(T.transpose()) + p.Q;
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

// Aᵀ X + X A − (X B + S) R⁻¹ (Bᵀ X + Sᵀ) + Q (or − X G X) into `res` = Q. X is symmetric (the
// solver symmetrizes), so Aᵀ X + X A = P + Pᵀ with P = Aᵀ X.
bool CareExtendedResidual(const RiccatiProblem& p, const DDMatrix& A, const DDMatrix& X,
                          DDMatrix* res) {
  const DDMatrix P = Mul(A, X, true);
  AddInPlace(res, P, 1.0);
  AddInPlace(res, Transposed(P), 1.0);
  if (p.has_b()) {
    DDMatrix T = Mul(X, DDMatrix(p.B));
    if (p.S.size() > 0) AddInPlace(&T, DDMatrix(p.S), 1.0);
    DDMatrix Z(0, 0);
    if (!SolveDD(DDMatrix(p.R), Transposed(T), &Z)) return false;
    AddInPlace(res, Mul(T, Z), -1.0);
  } else {
    AddInPlace(res, Mul(Mul(X, DDMatrix(p.G)), X), -1.0);
  }
  return true;
}

// Aᵀ X A − X − (Aᵀ X B + S)(R + Bᵀ X B)⁻¹(Bᵀ X A + Sᵀ) + Q (or Aᵀ X (I + G X)⁻¹ A − X + Q) into
// `res` = Q.
bool DareExtendedResidual(const RiccatiProblem& p, const DDMatrix& A, const DDMatrix& X,
                          DDMatrix* res) {
  const Eigen::Index n = p.A.rows();
  AddInPlace(res, X, -1.0);
  if (p.has_b()) {
    const DDMatrix B(p.B);
    const DDMatrix XA = Mul(X, A), XB = Mul(X, B);
    AddInPlace(res, Mul(A, XA, true), 1.0);
    DDMatrix T = Mul(A, XB, true);
    if (p.S.size() > 0) AddInPlace(&T, DDMatrix(p.S), 1.0);
    DDMatrix M = Mul(B, XB, true);
    AddInPlace(&M, DDMatrix(p.R), 1.0);
    DDMatrix Z(0, 0);
    if (!SolveDD(M, Transposed(T), &Z)) return false;
    AddInPlace(res, Mul(T, Z), -1.0);
  } else {
    DDMatrix IGX = Mul(DDMatrix(p.G), X);
    for (Eigen::Index i = 0; i < n; ++i) IGX(i, i) = IGX(i, i) + DD{1.0, 0.0};
    DDMatrix Y(0, 0);
    if (!SolveDD(IGX, A, &Y)) return false;
    AddInPlace(res, Mul(Mul(A, X, true), Y), 1.0);
  }
  return true;
}

}  // namespace

MatrixXd CrossOrZero(const RiccatiProblem& p) {
  return p.S.size() > 0 ? p.S : MatrixXd::Zero(p.A.rows(), p.B.cols());
}

bool RInvertible(const MatrixXd& R, const RiccatiOptions& o) {
  return R.size() > 0 && MinEigenvalue(R) > o.psd_tolerance * R.norm();
}

ClosedLoop ClosedLoopAt(const RiccatiProblem& p, const MatrixXd& X, bool discrete) {
  return discrete ? DareClosedLoop(p, X) : CareClosedLoop(p, X);
}

double StabilityMargin(const Eigen::VectorXcd& poles, bool discrete) {
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    worst = std::max(worst, discrete ? std::abs(poles(i)) : poles(i).real());
  }
  return discrete ? 1.0 - worst : -worst;
}

MatrixXd ResidualAt(const RiccatiProblem& p, const MatrixXd& X, bool discrete) {
  return discrete ? DareResidualAt(p, X) : CareResidualAt(p, X);
}

double TermsNorm(const RiccatiProblem& p, const MatrixXd& X, bool discrete) {
  return discrete ? DareTermsNorm(p, X) : CareTermsNorm(p, X);
}

MatrixXd ExtendedResidualAt(const RiccatiProblem& p, const MatrixXd& Xd, bool discrete) {
  const DDMatrix A(p.A), X(Xd);
  DDMatrix res(p.Q);
  const bool ok =
      discrete ? DareExtendedResidual(p, A, X, &res) : CareExtendedResidual(p, A, X, &res);
  return ok ? res.Rounded() : MatrixXd();
}

}  // namespace vsds::riccati::internal
