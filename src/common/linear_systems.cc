#include "common/linear_systems.h"

#include <cmath>
#include <limits>
#include <string>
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

void SplitDelay(double input_delay_s, double Ts, int* delay_samples, double* fraction) {
  if (!(input_delay_s >= 0.0) || !std::isfinite(input_delay_s)) {
    throw InputError("input delay must be a finite number >= 0 s, got " +
                     std::to_string(input_delay_s));
  }
  VSDS_CHECK(Ts > 0.0, "SplitDelay: sample time must be positive");
  const double samples = input_delay_s / Ts;
  const double whole = std::round(samples);
  if (std::abs(samples - whole) <= kWholeSampleTolerance * std::max(1.0, samples)) {
    *delay_samples = static_cast<int>(whole);
    *fraction = 0.0;
    return;
  }
  *delay_samples = static_cast<int>(std::floor(samples));
  *fraction = samples - *delay_samples;
}

int DelayStates(double input_delay_s, double Ts) {
  int d = 0;
  double f = 0.0;
  SplitDelay(input_delay_s, Ts, &d, &f);
  return d + (f > 0.0 ? 1 : 0);
}

DelayedDiscretePair DiscretizeZohDelayed(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                         double Ts, double input_delay_s) {
  VSDS_CHECK(A.rows() == A.cols() && B.rows() == A.rows(), "DiscretizeZohDelayed: shape mismatch");
  VSDS_CHECK(Ts > 0.0, "DiscretizeZohDelayed: sample time must be positive");
  DelayedDiscretePair r;
  SplitDelay(input_delay_s, Ts, &r.delay_samples, &r.fraction);
  const Eigen::Index n = A.rows(), m = B.cols();
  if (r.fraction == 0.0) {
    const DiscretePair p = DiscretizeZoh(A, B, Ts);
    r.Ad = p.Ad;
    r.Bd0 = p.Bd;
    r.Bd1 = Eigen::MatrixXd::Zero(n, m);
    return r;
  }
  const double eps = r.fraction * Ts;
  const DiscretePair late = DiscretizeZoh(A, B, Ts - eps);  // e^{A(Ts−ε)}, Γ₀
  const DiscretePair early = DiscretizeZoh(A, B, eps);      // e^{Aε}, ∫₀^ε e^{As} ds B
  r.Ad = late.Ad * early.Ad;
  r.Bd0 = late.Bd;
  r.Bd1 = late.Ad * early.Bd;
  return r;
}

StateSpaceModel DelayAugmentedDiscrete(const StateSpaceModel& model, double Ts) {
  VSDS_CHECK(Ts > 0.0, "DelayAugmentedDiscrete: sample time must be positive");
  const Eigen::Index n = model.num_states(), m = model.num_inputs(), p = model.num_outputs();
  Eigen::MatrixXd Ad, Bd0, Bd1;
  int d = 0;
  double f = 0.0;
  if (model.time_domain == TimeDomain::kContinuous) {
    const DelayedDiscretePair dp = DiscretizeZohDelayed(model.A, model.B, Ts, model.input_delay_s);
    Ad = dp.Ad;
    Bd0 = dp.Bd0;
    Bd1 = dp.Bd1;
    d = dp.delay_samples;
    f = dp.fraction;
  } else {
    if (std::abs(model.sample_time_s - Ts) > 1e-12 * Ts) {
      throw InputError("model '" + model.name + "' is discrete at " +
                       std::to_string(model.sample_time_s) + " s, not at " + std::to_string(Ts) +
                       " s");
    }
    SplitDelay(model.input_delay_s, Ts, &d, &f);
    if (f != 0.0) {
      throw InputError("model '" + model.name +
                       "': key 'input_delay_s' of a discrete model must be "
                       "a whole number of samples");
    }
    Ad = model.A;
    Bd0 = model.B;
    Bd1 = Eigen::MatrixXd::Zero(n, m);
  }
  const int q = d + (f > 0.0 ? 1 : 0);
  const Eigen::Index N = n + static_cast<Eigen::Index>(q) * m;
  StateSpaceModel r = model;
  r.time_domain = TimeDomain::kDiscrete;
  r.sample_time_s = Ts;
  r.input_delay_s = 0.0;
  r.A = Eigen::MatrixXd::Zero(N, N);
  r.B = Eigen::MatrixXd::Zero(N, m);
  r.C = Eigen::MatrixXd::Zero(p, N);
  r.D = Eigen::MatrixXd::Zero(p, m);
  r.A.topLeftCorner(n, n) = Ad;
  r.C.leftCols(n) = model.C;
  // Columns of w_j (j = 1..q) start at n + (j−1)·m.
  auto w_col = [&](int j) { return n + static_cast<Eigen::Index>(j - 1) * m; };
  if (d == 0) {
    r.B.topRows(n) = Bd0;
  } else {
    r.A.block(0, w_col(d), n, m) = Bd0;
  }
  if (f > 0.0) r.A.block(0, w_col(d + 1), n, m) = Bd1;
  if (q >= 1) r.B.block(w_col(1), 0, m, m).setIdentity();
  for (int j = 2; j <= q; ++j) r.A.block(w_col(j), w_col(j - 1), m, m).setIdentity();
  // Feedthrough on u(t_k − τ): w_d when ε = 0, else w_{d+1} (the value held at t_k − τ).
  const int jd = f > 0.0 ? d + 1 : d;
  if (jd == 0) {
    r.D = model.D;
  } else {
    r.C.middleCols(w_col(jd), m) = model.D;
  }
  return r;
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
