#include "observer/meso.h"

#include <cmath>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "common/error.h"

namespace vsds::observer {

bool MesoParams::IsValid(std::string* error) const {
  std::ostringstream why;
  const double p[3] = {p1, p2, p3};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(p[i]) || p[i] <= 0.0) {
      why << "p" << (i + 1) << " must be a finite number > 0, got " << p[i];
      if (error) *error = why.str();
      return false;
    }
  }
  if (!(p1 * p2 > p3)) {
    why << "p1·p2 must exceed p3 for a stable observer (Routh–Hurwitz), got p1·p2 = " << p1 * p2
        << " <= p3 = " << p3;
    if (error) *error = why.str();
    return false;
  }
  return true;
}

MesoParams BandwidthGains(double w) { return MesoParams{3.0 * w, 3.0 * w * w, w * w * w}; }

MesoState MesoDerivative(const MesoParams& p, const MesoState& z, const Eigen::Vector2d& y) {
  const Eigen::Vector2d e = z.row(0).transpose() - y;
  const double n = 1.0 / std::sqrt(e.squaredNorm() + 1.0);
  MesoState dz;
  dz.row(0) = (z.row(1).transpose() - p.p1 * e).transpose();
  dz.row(1) = (z.row(2).transpose() - p.p2 * n * e).transpose();
  dz.row(2) = (-p.p3 * n * e).transpose();
  return dz;
}

Eigen::Matrix3d MesoErrorDynamics(const MesoParams& p, double n) {
  Eigen::Matrix3d a;
  a << -p.p1, 1.0, 0.0,  //
      -p.p2 * n, 0.0, 1.0,  //
      -p.p3 * n, 0.0, 0.0;
  return a;
}

StateSpaceModel LinearizedMeso(const MesoParams& p) {
  StateSpaceModel m;
  m.name = "meso_linearized";
  m.time_domain = TimeDomain::kContinuous;
  m.A = MesoErrorDynamics(p, 1.0);
  m.B = Eigen::Vector3d(p.p1, p.p2, p.p3);
  m.C = Eigen::Matrix3d::Identity();
  m.D = Eigen::Vector3d::Zero();
  m.input = {"q_measured", ""};
  m.output = {"z", ""};
  return m;
}

Eigen::Vector3cd LinearizedPoles(const MesoParams& p) {
  return Eigen::EigenSolver<Eigen::Matrix3d>(MesoErrorDynamics(p, 1.0), false).eigenvalues();
}

Eigen::Matrix3d ExactTransition(const MesoParams& p, double n, double rate_hz) {
  const Eigen::Matrix3d at = MesoErrorDynamics(p, n) / rate_hz;
  return at.exp();
}

Eigen::Vector3cd DiscreteLinearizedPoles(const MesoParams& p, double rate_hz) {
  return Eigen::EigenSolver<Eigen::Matrix3d>(ExactTransition(p, 1.0, rate_hz), false)
      .eigenvalues();
}

namespace {
void CheckConfiguration(const MesoParams& p, double rate_hz, const char* who) {
  std::string why;
  if (!p.IsValid(&why)) throw InputError(std::string(who) + ": " + why);
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw InputError(std::string(who) + ": rate_hz must be a finite number > 0");
  }
}

bool Finite(const Eigen::Vector2d& y) { return std::isfinite(y[0]) && std::isfinite(y[1]); }

// One held step in error coordinates: z ← [y; 0; 0] + Φ (z − [y; 0; 0]).
inline void ApplyStep(const Eigen::Matrix3d& phi, const Eigen::Vector2d& y, MesoState* z) {
  MesoState eps = *z;
  eps.row(0) -= y.transpose();
  *z = phi * eps;
  z->row(0) += y.transpose();
}
}  // namespace

DiscreteMeso::DiscreteMeso(const MesoParams& params, double rate_hz)
    : params_(params), rate_hz_(rate_hz) {
  CheckConfiguration(params, rate_hz, "MESO");
  for (int i = 0; i <= kTransitionTableIntervals; ++i) {
    table_[i] = ExactTransition(params, static_cast<double>(i) / kTransitionTableIntervals, rate_hz);
  }
}

void DiscreteMeso::Reset(const Eigen::Vector2d& q) noexcept {
  z_.setZero();
  z_.row(0) = q.transpose();
  rejected_ = 0;
}

Eigen::Matrix3d DiscreteMeso::TransitionFor(double n) const noexcept {
  const double t = n * kTransitionTableIntervals;
  int i = static_cast<int>(t);
  if (i < 0) i = 0;
  if (i >= kTransitionTableIntervals) i = kTransitionTableIntervals - 1;
  const double w = t - i;
  return (1.0 - w) * table_[i] + w * table_[i + 1];
}

void DiscreteMeso::Step(const Eigen::Vector2d& y) noexcept {
  if (!Finite(y)) {
    // Coast as if the measurement agreed with the estimate (e = 0, n = 1).
    ++rejected_;
    ApplyStep(table_[kTransitionTableIntervals], z_.row(0).transpose(), &z_);
    return;
  }
  const Eigen::Vector2d e = z_.row(0).transpose() - y;
  const double n = 1.0 / std::sqrt(e.squaredNorm() + 1.0);
  ApplyStep(TransitionFor(n), y, &z_);
}

LinearEso::LinearEso(double bandwidth_rad_s, double rate_hz)
    : LinearEso(BandwidthGains(bandwidth_rad_s), rate_hz) {}

LinearEso::LinearEso(const MesoParams& gains, double rate_hz) : gains_(gains), rate_hz_(rate_hz) {
  CheckConfiguration(gains, rate_hz, "linear ESO");
  phi_ = ExactTransition(gains, 1.0, rate_hz);
}

void LinearEso::Reset(const Eigen::Vector2d& q) noexcept {
  z_.setZero();
  z_.row(0) = q.transpose();
}

void LinearEso::Step(const Eigen::Vector2d& y) noexcept {
  ApplyStep(phi_, Finite(y) ? y : Eigen::Vector2d(z_.row(0).transpose()), &z_);
}

}  // namespace vsds::observer
