#include "observer/meso.h"

#include <cmath>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "common/error.h"
#include "common/linear_systems.h"

namespace vsds::observer {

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
  a << -p.p1, 1.0, 0.0,     //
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

Eigen::Vector3d ExactSlopeInput(const MesoParams& p, double n, double rate_hz) {
  const DiscretePair d =
      DiscretizeZoh(MesoErrorDynamics(p, n), Eigen::Vector3d(-1.0, 0.0, 0.0), 1.0 / rate_hz);
  return d.Bd.col(0);
}

Eigen::Vector3cd DiscreteLinearizedPoles(const MesoParams& p, double rate_hz) {
  return Eigen::EigenSolver<Eigen::Matrix3d>(ExactTransition(p, 1.0, rate_hz), false).eigenvalues();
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

// One sample in error coordinates: ε = z − [y_prev; 0; 0], ε ← Φ ε + γ s, z = ε + [y; 0; 0].
inline void ApplyStep(const Eigen::Matrix3d& phi, const Eigen::Vector3d& gamma,
                      const Eigen::Vector2d& y_prev, const Eigen::Vector2d& y, double rate_hz,
                      MesoState* z) {
  MesoState eps = *z;
  eps.row(0) -= y_prev.transpose();
  const Eigen::RowVector2d slope = (rate_hz * (y - y_prev)).transpose();
  *z = phi * eps + gamma * slope;
  z->row(0) += y.transpose();
}

// Index and weight of n in the table.
inline void Locate(double n, int* i, double* w) {
  const double t = (n < 0.0 ? 0.0 : n) * kTransitionTableIntervals;
  int k = static_cast<int>(t);
  if (k >= kTransitionTableIntervals) k = kTransitionTableIntervals - 1;
  *i = k;
  *w = t - k;
}
}  // namespace

DiscreteMeso::DiscreteMeso(const MesoParams& params, double rate_hz)
    : params_(params), rate_hz_(rate_hz) {
  CheckConfiguration(params, rate_hz, "MESO");
  for (int i = 0; i <= kTransitionTableIntervals; ++i) {
    const double n = static_cast<double>(i) / kTransitionTableIntervals;
    // One augmented expm gives both: expm([A b; 0 0] T) = [Φ γ; 0 1].
    Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
    m.topLeftCorner<3, 3>() = MesoErrorDynamics(params, n) / rate_hz;
    m(0, 3) = -1.0 / rate_hz;
    const Eigen::Matrix4d e = m.exp();
    phi_[i] = e.topLeftCorner<3, 3>();
    gamma_[i] = e.topRightCorner<3, 1>();
  }
}

void DiscreteMeso::Reset(const Eigen::Vector2d& q) noexcept {
  z_.setZero();
  z_.row(0) = q.transpose();
  y_prev_ = q;
  rejected_ = 0;
}

Eigen::Matrix3d DiscreteMeso::TransitionFor(double n) const noexcept {
  int i;
  double w;
  Locate(n, &i, &w);
  return (1.0 - w) * phi_[i] + w * phi_[i + 1];
}

Eigen::Vector3d DiscreteMeso::SlopeInputFor(double n) const noexcept {
  int i;
  double w;
  Locate(n, &i, &w);
  return (1.0 - w) * gamma_[i] + w * gamma_[i + 1];
}

namespace {
// Below this squared error (|e| < 1 mm or 1 mrad) n = 1 − eᵀe/2 differs from 1 by < 5e-7: the
// step uses the exact n = 1 node and skips the interpolation. The gains change by < 5e-7
// relative, far below the precision to which any p is tuned (and below the table's own
// interpolation error elsewhere); the saving is the runtime's typical cost.
constexpr double kLinearRegionSquaredError = 1e-6;
}  // namespace

void DiscreteMeso::Advance(const Eigen::Vector2d& y) noexcept {
  // Written out in scalars: this is the runtime's per-sample cost (benchmarked < 100 ns).
  constexpr int kLast = kTransitionTableIntervals;
  const double e0[2] = {z_(0, 0) - y_prev_[0], z_(0, 1) - y_prev_[1]};
  const double slope[2] = {rate_hz_ * (y[0] - y_prev_[0]), rate_hz_ * (y[1] - y_prev_[1])};
  const double ee0 = e0[0] * e0[0] + e0[1] * e0[1];
  int i = kLast - 1;
  double w = 1.0;
  if (ee0 >= kLinearRegionSquaredError) Locate(1.0 / std::sqrt(ee0 + 1.0), &i, &w);
  // Predicted end-of-sample error with the start n (first row of the step only).
  const Eigen::Matrix3d& a0 = phi_[i];
  const Eigen::Matrix3d& a1 = phi_[i + 1];
  double v = 1.0 - w;
  const double r0 = v * a0(0, 0) + w * a1(0, 0), r1 = v * a0(0, 1) + w * a1(0, 1),
               r2 = v * a0(0, 2) + w * a1(0, 2), g0 = v * gamma_[i][0] + w * gamma_[i + 1][0];
  double em[2];
  for (int d = 0; d < 2; ++d) {
    const double e1 = r0 * e0[d] + r1 * z_(1, d) + r2 * z_(2, d) + g0 * slope[d];
    em[d] = 0.5 * (e0[d] + e1);
  }
  // Hold n at its midpoint value over the sample.
  const double eem = em[0] * em[0] + em[1] * em[1];
  double m[3][3], g[3];
  if (eem < kLinearRegionSquaredError) {
    const Eigen::Matrix3d& b = phi_[kLast];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] = b(r, c);
      g[r] = gamma_[kLast][r];
    }
  } else {
    Locate(1.0 / std::sqrt(eem + 1.0), &i, &w);
    const Eigen::Matrix3d& b0 = phi_[i];
    const Eigen::Matrix3d& b1 = phi_[i + 1];
    const Eigen::Vector3d& c0 = gamma_[i];
    const Eigen::Vector3d& c1 = gamma_[i + 1];
    v = 1.0 - w;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] = v * b0(r, c) + w * b1(r, c);
      g[r] = v * c0[r] + w * c1[r];
    }
  }
  for (int d = 0; d < 2; ++d) {
    const double x0 = e0[d], x1 = z_(1, d), x2 = z_(2, d);
    z_(0, d) = m[0][0] * x0 + m[0][1] * x1 + m[0][2] * x2 + g[0] * slope[d] + y[d];
    z_(1, d) = m[1][0] * x0 + m[1][1] * x1 + m[1][2] * x2 + g[1] * slope[d];
    z_(2, d) = m[2][0] * x0 + m[2][1] * x1 + m[2][2] * x2 + g[2] * slope[d];
  }
  y_prev_ = y;
}

void DiscreteMeso::Step(const Eigen::Vector2d& y) noexcept {
  if (!Finite(y)) {
    // Coast: let the measurement continue along the estimated velocity.
    ++rejected_;
    Advance(y_prev_ + z_.row(1).transpose() / rate_hz_);
    return;
  }
  Advance(y);
}

LinearEso::LinearEso(double bandwidth_rad_s, double rate_hz)
    : LinearEso(BandwidthGains(bandwidth_rad_s), rate_hz) {}

LinearEso::LinearEso(const MesoParams& gains, double rate_hz) : gains_(gains), rate_hz_(rate_hz) {
  CheckConfiguration(gains, rate_hz, "linear ESO");
  phi_ = ExactTransition(gains, 1.0, rate_hz);
  gamma_ = ExactSlopeInput(gains, 1.0, rate_hz);
}

void LinearEso::Reset(const Eigen::Vector2d& q) noexcept {
  z_.setZero();
  z_.row(0) = q.transpose();
  y_prev_ = q;
}

void LinearEso::Step(const Eigen::Vector2d& y) noexcept {
  const Eigen::Vector2d yk =
      Finite(y) ? y : Eigen::Vector2d(y_prev_ + z_.row(1).transpose() / rate_hz_);
  ApplyStep(phi_, gamma_, y_prev_, yk, rate_hz_, &z_);
  y_prev_ = yk;
}

}  // namespace vsds::observer
