#pragma once
// Internal to the riccati stage: the LAPACK calls of the Riccati solver, over Eigen types (this
// header does not include lapacke.h). Each wrapper copies its input (LAPACK overwrites it) and
// throws ComputationError with the LAPACK routine and info code when the routine fails.
#include <Eigen/Dense>

namespace vsds::riccati::internal {

// Eigenvalues of a real square matrix (dgeev, no vectors).
Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& m);

// Singular values (descending) and the full n × n left singular vectors of an n × m matrix
// (dgesvd, JOBU = 'A'); `what` names the matrix in the failure message.
void SingularValuesAndLeftVectors(const Eigen::MatrixXd& m, const char* what,
                                  Eigen::VectorXd* singular_values, Eigen::MatrixXd* u);

// Smallest singular value of a complex matrix (zgesvd, values only); +inf for an empty matrix.
// `what` names the computation in the failure message.
double SmallestSingularValue(const Eigen::MatrixXcd& m, const char* what);

// Diagonal scaling of a square matrix by dgebal ('S': scale only, no permutation), in LAPACK's
// row-major call. False when dgebal reports an error (the caller then does not scale).
bool BalancingScale(const Eigen::MatrixXd& m, Eigen::VectorXd* scale);

// Real Schur form F = U T Uᵀ (dgees, no ordering): T upper quasi-triangular with 1×1 and 2×2
// diagonal blocks, U orthogonal.
struct RealSchurForm {
  Eigen::MatrixXd T, U;
  Eigen::VectorXcd eigenvalues;
};
RealSchurForm RealSchur(const Eigen::MatrixXd& F);

// Which eigenvalues an ordered decomposition moves to the top left.
enum class StableRegion { kLeftHalfPlane, kInsideUnitCircle };

// An ordered Schur form or QZ: the first `stable_count` columns of `right_vectors` span the
// invariant (deflating) subspace of the selected eigenvalues; eigenvalue i is
// (alphar(i) + i·alphai(i)) / beta(i) (beta = 1 for a Schur form, 0 for an infinite one).
struct OrderedDecomposition {
  Eigen::MatrixXd right_vectors;
  Eigen::VectorXd alphar, alphai, beta;
  int stable_count = 0;
};
// Ordered real Schur form of L with its left-half-plane eigenvalues first (dgees, SORT = 'S').
OrderedDecomposition OrderedRealSchur(const Eigen::MatrixXd& L);
// Ordered QZ of the pencil (L, M) with the eigenvalues of `region` first (dgges, right vectors).
OrderedDecomposition OrderedQz(const Eigen::MatrixXd& L, const Eigen::MatrixXd& M,
                               StableRegion region);

}  // namespace vsds::riccati::internal
