#include "control/dof_controller.h"

#include <cmath>

#include "common/error.h"
#include "config/controller_config.h"

namespace vsds::control {

DofController::DofController(const config::DofConfig& dof, bool use_uie)
    : g_(dof.discrete), use_uie_(use_uie), Ts_(dof.discrete.sample_time_s) {
  const auto n = g_.A.rows();
  const std::string where = "controller config: dofs." + dof.name + ".discrete";
  if (g_.B.cols() != 1 || g_.C.rows() != 1) {
    throw InputError(where + ": DofController runs single-input single-output DOFs, got " +
                     std::to_string(g_.B.cols()) + " input(s) and " + std::to_string(g_.C.rows()) +
                     " output(s)");
  }
  if (g_.A.cols() != n || g_.B.rows() != n || g_.C.cols() != n || g_.Kx.cols() != n ||
      g_.L.rows() != n || g_.Kw.size() != 1 || g_.Kr.size() != 1 || g_.Kd.size() != 1 ||
      g_.Af.rows() != g_.Af.cols() || g_.Bf.rows() != g_.Af.rows() ||
      g_.Cf.cols() != g_.Af.rows()) {
    throw InputError(where + ": inconsistent matrix shapes");
  }
  if (!(Ts_ > 0.0)) throw InputError(where + ": sample_time_s must be > 0");
  if (dof.friction_compensation && use_uie_) {
    const std::string problem = dof.friction_compensation->Validate();
    if (!problem.empty()) {
      throw InputError("controller config: dofs." + dof.name + ".friction_compensation." + problem);
    }
    friction_ = dof.friction_compensation;
  }
  z_ = Eigen::VectorXd::Zero(n);
  z_next_ = Eigen::VectorXd::Zero(n);
  xf_ = Eigen::VectorXd::Zero(g_.Af.rows());
  xf_next_ = Eigen::VectorXd::Zero(g_.Af.rows());
}

void DofController::Reset() noexcept {
  z_.setZero();
  xf_.setZero();
  xw_ = 0.0;
  d_hat_ = y_hat_ = u_c_ = u_ff_ = 0.0;
}

double DofController::Step(double r, double y, double velocity) noexcept {
  if (!std::isfinite(r) || !std::isfinite(y)) return 0.0;
  const Eigen::Index n = z_.size(), nf = xf_.size();
  // Plain loops: no temporaries, no allocation.
  double yh = 0.0, kxz = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    yh += g_.C(0, i) * z_(i);
    kxz += g_.Kx(0, i) * z_(i);
  }
  const double e = y - yh;
  double d = 0.0;
  if (use_uie_) {
    for (Eigen::Index i = 0; i < nf; ++i) d += g_.Cf(0, i) * xf_(i);
    d += g_.Kd(0, 0) * e;
  }
  const double uc = -kxz - g_.Kw(0, 0) * xw_ + g_.Kr(0, 0) * r;
  for (Eigen::Index i = 0; i < n; ++i) {
    double acc = g_.B(i, 0) * uc + g_.L(i, 0) * e;
    for (Eigen::Index k = 0; k < n; ++k) acc += g_.A(i, k) * z_(k);
    z_next_(i) = acc;
  }
  z_.swap(z_next_);
  if (use_uie_) {
    for (Eigen::Index i = 0; i < nf; ++i) {
      double acc = g_.Bf(i, 0) * d;
      for (Eigen::Index k = 0; k < nf; ++k) acc += g_.Af(i, k) * xf_(k);
      xf_next_(i) = acc;
    }
    xf_.swap(xf_next_);
  }
  xw_ += Ts_ * (r - y);
  d_hat_ = d;
  y_hat_ = yh;
  u_c_ = uc;
  u_ff_ = friction_ ? friction_->Voltage(velocity) : 0.0;
  return uc - d + u_ff_;
}

}  // namespace vsds::control
