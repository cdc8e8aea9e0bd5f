#include "riccati/internal/lapack.h"

#include <lapacke.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "common/error.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

lapack_logical SelectLeftHalfPlane(const double* ar, const double* ai, const double* b) {
  (void)ai;
  // Finite eigenvalue with negative real part (β > 0 is LAPACK's convention).
  return (*b != 0.0 && (*ar / *b) < 0.0) ? 1 : 0;
}

lapack_logical SelectInsideUnitCircle(const double* ar, const double* ai, const double* b) {
  return std::hypot(*ar, *ai) < std::abs(*b) ? 1 : 0;
}

lapack_logical SelectLeftHalfPlaneMatrix(const double* wr, const double* wi) {
  (void)wi;
  return *wr < 0.0 ? 1 : 0;
}

// dgees / dgges report info = N + 2 when reordering perturbed eigenvalues near the boundary.
std::string ReorderingNote(lapack_int info, lapack_int n) {
  return info == n + 2 ? ": reordering changed eigenvalues near the boundary)" : ")";
}

// The outputs of an N × N ordered decomposition, sized for LAPACK to fill (β = 1: a Schur form
// has no infinite eigenvalues).
OrderedDecomposition Allocated(lapack_int N) {
  OrderedDecomposition d;
  d.right_vectors.resize(N, N);
  d.alphar.resize(N);
  d.alphai.resize(N);
  d.beta = VectorXd::Ones(N);
  return d;
}

}  // namespace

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
  for (lapack_int i = 0; i < n; ++i) ev(i) = std::complex<double>(wr(i), wi(i));
  return ev;
}

void SingularValuesAndLeftVectors(const MatrixXd& m, const char* what, VectorXd* singular_values,
                                  MatrixXd* u) {
  const lapack_int n = static_cast<lapack_int>(m.rows()), k = static_cast<lapack_int>(m.cols());
  MatrixXd a = m;
  u->resize(n, n);
  singular_values->resize(std::min(n, k));
  VectorXd superb(std::max<lapack_int>(1, std::min(n, k)));
  const lapack_int info =
      LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'A', 'N', n, k, a.data(), n, singular_values->data(),
                     u->data(), n, nullptr, 1, superb.data());
  if (info != 0)
    throw ComputationError(std::string("riccati: SVD of ") + what + " failed (LAPACK dgesvd info " +
                           std::to_string(info) + ")");
}

double SmallestSingularValue(const MatrixXcd& m, const char* what) {
  const lapack_int r = static_cast<lapack_int>(m.rows()), c = static_cast<lapack_int>(m.cols());
  if (r == 0 || c == 0) return std::numeric_limits<double>::infinity();
  MatrixXcd a = m;  // column major, overwritten
  VectorXd s(std::min(r, c));
  VectorXd superb(std::max<lapack_int>(1, std::min(r, c)));
  const lapack_int info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'N', 'N', r, c,
                                         reinterpret_cast<lapack_complex_double*>(a.data()), r,
                                         s.data(), nullptr, 1, nullptr, 1, superb.data());
  if (info != 0)
    throw ComputationError(std::string("riccati: SVD failed in ") + what + " (zgesvd info " +
                           std::to_string(info) + ")");
  return s.minCoeff();
}

bool BalancingScale(const MatrixXd& m, VectorXd* scale) {
  const lapack_int n = static_cast<lapack_int>(m.rows());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> a = m;
  lapack_int ilo = 0, ihi = 0;
  scale->resize(n);
  return LAPACKE_dgebal(LAPACK_ROW_MAJOR, 'S', n, a.data(), n, &ilo, &ihi, scale->data()) == 0;
}

RealSchurForm RealSchur(const MatrixXd& F) {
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
  for (lapack_int i = 0; i < n; ++i) s.eigenvalues(i) = std::complex<double>(wr(i), wi(i));
  return s;
}

OrderedDecomposition OrderedRealSchur(const MatrixXd& L) {
  const lapack_int N = static_cast<lapack_int>(L.rows());
  MatrixXd a = L;
  OrderedDecomposition d = Allocated(N);
  lapack_int sdim = 0;
  const lapack_int info =
      LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'S', SelectLeftHalfPlaneMatrix, N, a.data(), N, &sdim,
                    d.alphar.data(), d.alphai.data(), d.right_vectors.data(), N);
  if (info != 0) {
    throw ComputationError(
        "riccati: the ordered Schur decomposition of the Hamiltonian failed "
        "(LAPACK dgees info " +
        std::to_string(info) + ReorderingNote(info, N));
  }
  d.stable_count = static_cast<int>(sdim);
  return d;
}

OrderedDecomposition OrderedQz(const MatrixXd& L, const MatrixXd& M, StableRegion region) {
  const lapack_int N = static_cast<lapack_int>(L.rows());
  MatrixXd a = L, b = M, vsl(1, 1);
  OrderedDecomposition d = Allocated(N);
  lapack_int sdim = 0;
  const lapack_int info = LAPACKE_dgges(
      LAPACK_COL_MAJOR, 'N', 'V', 'S',
      region == StableRegion::kInsideUnitCircle ? SelectInsideUnitCircle : SelectLeftHalfPlane, N,
      a.data(), N, b.data(), N, &sdim, d.alphar.data(), d.alphai.data(), d.beta.data(), vsl.data(),
      1, d.right_vectors.data(), N);
  if (info != 0) {
    throw ComputationError("riccati: the ordered QZ decomposition failed (LAPACK dgges info " +
                           std::to_string(info) + ReorderingNote(info, N));
  }
  d.stable_count = static_cast<int>(sdim);
  return d;
}

}  // namespace vsds::riccati::internal
