#include "common/linear_systems.h"

#include <limits>
#include <unsupported/Eigen/MatrixFunctions>

#include "common/error.h"

namespace vsds {

DiscretePair DiscretizeZoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double Ts) {
  VSDS_CHECK(A.rows() == A.cols() && B.rows() == A.rows(), "DiscretizeZoh: shape mismatch");
  VSDS_CHECK(Ts > 0.0, "DiscretizeZoh: sample time must be positive");
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * Ts;
  M.topRightCorner(n, m) = B * Ts;
  const Eigen::MatrixXd E = M.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

StateSpaceModel ToDiscreteZoh(const StateSpaceModel& c, double Ts) {
  VSDS_CHECK(c.time_domain == TimeDomain::kContinuous, "ToDiscreteZoh needs a continuous model");
  StateSpaceModel d = c;
  const DiscretePair p = DiscretizeZoh(c.A, c.B, Ts);
  d.A = p.Ad;
  d.B = p.Bd;
  d.time_domain = TimeDomain::kDiscrete;
  d.sample_time_s = Ts;
  return d;
}

Eigen::VectorXcd Poles(const StateSpaceModel& model) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(model.A, false).eigenvalues();
}

Eigen::MatrixXd DcGain(const StateSpaceModel& m) {
  const Eigen::Index n = m.A.rows();
  const Eigen::MatrixXd M = m.time_domain == TimeDomain::kContinuous
                                ? Eigen::MatrixXd(-m.A)
                                : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) - m.A);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
  if (!lu.isInvertible()) {
    throw ComputationError("model '" + m.name + "' has a pole at " +
                           (m.time_domain == TimeDomain::kContinuous ? "s = 0" : "z = 1") +
                           ": its DC gain is infinite");
  }
  return m.C * lu.solve(m.B) + m.D;
}

double FitPercent(const Eigen::Ref<const Eigen::VectorXd>& y,
                  const Eigen::Ref<const Eigen::VectorXd>& y_hat) {
  VSDS_CHECK(y.size() == y_hat.size() && y.size() > 0, "FitPercent: sizes");
  const double den = (y.array() - y.mean()).matrix().norm();
  if (!(den > 0)) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (1.0 - (y - y_hat).norm() / den);
}

Eigen::MatrixXd SimulateDiscrete(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& Bd,
                                 const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                 const Eigen::VectorXd& x0, const Eigen::MatrixXd& u) {
  VSDS_CHECK(u.cols() == Bd.cols(), "SimulateDiscrete: input columns != inputs");
  Eigen::MatrixXd y(u.rows(), C.rows());
  Eigen::VectorXd x = x0;
  for (Eigen::Index k = 0; k < u.rows(); ++k) {
    const Eigen::VectorXd uk = u.row(k).transpose();
    y.row(k) = (C * x + D * uk).transpose();
    x = Ad * x + Bd * uk;
  }
  return y;
}

}  // namespace vsds
