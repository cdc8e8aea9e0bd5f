#include "riccati/internal/double_double.h"

#include <cmath>
#include <utility>

namespace vsds::riccati::internal {

DDMatrix::DDMatrix(const Eigen::MatrixXd& m) : DDMatrix(m.rows(), m.cols()) {
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) (*this)(i, j) = DD{m(i, j), 0.0};
}

Eigen::MatrixXd DDMatrix::Rounded() const {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = (*this)(i, j).hi + (*this)(i, j).lo;
  return m;
}

DDMatrix Mul(const DDMatrix& a, const DDMatrix& b, bool transpose_a) {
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

}  // namespace vsds::riccati::internal
