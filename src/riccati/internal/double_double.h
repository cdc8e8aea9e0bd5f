#pragma once
// Internal to the riccati stage: double-double arithmetic (about 32 significant digits) for the
// Riccati residual that the last Newton steps need.
//
// The Newton correction is only as good as the residual it is fed. Evaluated in double, the
// residual of X has a rounding floor of ~u·(‖A‖‖X‖ + ‖G‖‖X‖² + ‖Q‖); when the closed-loop operator
// is nearly singular (CAREX 2.4: closed-loop pole −1.4e-6 against ‖A‖ = 2) that floor alone
// allows ‖Ω⁻¹‖·u·‖A‖‖X‖ ≈ 1e-10 relative error in X although the rounded data determine X to
// 1e-16. Evaluating the residual in double-double (Dekker's error-free product and Knuth's sum:
// exact for the double inputs, no FMA or quad library needed) and taking a few more Newton
// steps recovers those digits. The scalar operations are inline: they are the inner loop.
#include <Eigen/Dense>
#include <vector>

namespace vsds::riccati::internal {

// The unevaluated sum hi + lo with |lo| ≤ ulp(hi)/2.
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
  explicit DDMatrix(const Eigen::MatrixXd& m);
  DD& operator()(Eigen::Index i, Eigen::Index j) { return v[static_cast<size_t>(i * cols + j)]; }
  const DD& operator()(Eigen::Index i, Eigen::Index j) const {
    return v[static_cast<size_t>(i * cols + j)];
  }
  // hi + lo of every entry.
  Eigen::MatrixXd Rounded() const;
};

// a·b, or aᵀ·b with transpose_a.
DDMatrix Mul(const DDMatrix& a, const DDMatrix& b, bool transpose_a = false);
DDMatrix Transposed(const DDMatrix& a);
// a += sign·b (sign > 0: add, otherwise subtract).
void AddInPlace(DDMatrix* a, const DDMatrix& b, double sign);
// Solves M Z = Rhs by Gaussian elimination with partial pivoting in double-double. Returns false
// when M is singular to working precision.
bool SolveDD(DDMatrix m, DDMatrix rhs, DDMatrix* z);

}  // namespace vsds::riccati::internal
