#include "riccati/internal/bartels_stewart.h"

#include <algorithm>
#include <complex>
#include <string>
#include <utility>

#include "common/error.h"
#include "riccati/internal/numeric_text.h"

namespace vsds::riccati::internal {

namespace {

using Eigen::MatrixXd;
using cd = std::complex<double>;

// What a singular block or operator throws (eigenvalues with λᵢ + λⱼ = 0, resp. λᵢλⱼ = 1).
ComputationError SingularOperator(bool stein) {
  return ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                          " operator is singular (eigenvalues " +
                          (stein ? "with λᵢλⱼ = 1" : "with λᵢ + λⱼ = 0") + ")");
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
        throw SingularOperator(stein);
      }
    }
  }
  if (!Y.allFinite()) {
    throw ComputationError(std::string("riccati: the ") + (stein ? "Stein" : "Lyapunov") +
                           " solve overflowed (operator numerically singular)");
  }
  return Y;
}

}  // namespace

SchurEquationSolver::SchurEquationSolver(RealSchurForm schur, bool stein)
    : stein_(stein), s_(std::move(schur)) {
  // Singular (to working precision) when λᵢ + λⱼ ≈ 0 (λᵢλⱼ ≈ 1): refuse rather than return
  // a solution dominated by rounding. Computed eigenvalues are known to ~eps·‖T‖, which moves
  // λᵢ + λⱼ by that much and λᵢλⱼ by that times max|λ|; 1e3 of those is "zero". (Not ‖T‖²
  // for Stein: a non-normal closed loop like DAREX 2.3's, ‖T‖ = 1e7 with |λ| < 1, would
  // read as singular and lose its Newton steps.)
  const Eigen::VectorXcd& ev = s_.eigenvalues;
  const double scale = std::max(s_.T.norm(), 1.0);
  const double lmax = ev.size() > 0 ? ev.cwiseAbs().maxCoeff() : 0.0;
  const double thr = 1e3 * kEps * scale * (stein ? std::max(1.0, lmax) : 1.0);
  for (Eigen::Index j = 0; j < ev.size(); ++j) {
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      const cd d = stein ? ev(j) * std::conj(ev(i)) - 1.0 : std::conj(ev(i)) + ev(j);
      if (std::abs(d) <= thr) throw SingularOperator(stein);
    }
  }
  blocks_ = BlockStarts(s_.T);
  flipped_T_ = s_.T.transpose().reverse();
  flipped_blocks_ = BlockStarts(flipped_T_);
}

MatrixXd SchurEquationSolver::Solve(const MatrixXd& M) const {
  const MatrixXd C = s_.U.transpose() * M * s_.U;
  return s_.U * SolveQuasiTriangular(s_.T, blocks_, C, stein_) * s_.U.transpose();
}

MatrixXd SchurEquationSolver::SolveInSchurBasis(const MatrixXd& C) const {
  return SolveQuasiTriangular(s_.T, blocks_, C, stein_);
}

MatrixXd SchurEquationSolver::SolveAdjointInSchurBasis(const MatrixXd& C) const {
  return SolveQuasiTriangular(flipped_T_, flipped_blocks_, C.reverse(), stein_).reverse();
}

}  // namespace vsds::riccati::internal
