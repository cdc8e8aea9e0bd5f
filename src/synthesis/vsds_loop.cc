#include "synthesis/vsds_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/velocity_gain_correction.h"
#include "observer/meso.h"
#include "synthesis/uie_lqg.h"

namespace vsds::synthesis {

namespace {

using Eigen::MatrixXd;
using cd = std::complex<double>;

constexpr const char* kDofNames[2] = {"plunge", "pitch"};

// The airfoil's linearization at U with zero springs (the support force F_s takes their place),
// `added` moving with each DOF.
sim::LinearizedAirfoil BareAirfoil(const sim::Scenario& airfoil, double u,
                                   const Eigen::Vector2d& added) {
  sim::Scenario s = airfoil;
  s.plunge = VirtualLaw::FromCoefficients({0.0}, 0.0, "support");
  s.pitch = s.plunge;
  return sim::LinearizeAboutEquilibrium(s, u, added);
}

// Ideal force loop: x = [q; q̇], F_s[k] = k_0 q[k] + c q̇[k] held over the period.
MatrixXd IdealTransition(const VsdsLoop& loop, double u, double Ts) {
  const sim::LinearizedAirfoil lin = BareAirfoil(loop.airfoil, u, Eigen::Vector2d::Zero());
  MatrixXd B = MatrixXd::Zero(4, 2);
  B.bottomRows(2) = -lin.M.inverse();
  const DiscretePair d = DiscretizeZoh(lin.A, B, Ts);
  MatrixXd K = MatrixXd::Zero(2, 4);
  for (int i = 0; i < 2; ++i) {
    K(i, i) = loop.dof[i].law.LinearStiffness();
    K(i, 2 + i) = loop.dof[i].law.damping;
  }
  return d.Ad + d.Bd * K;  // Bd carries the −M⁻¹
}

// Index bookkeeping of the realized loop's state.
struct Layout {
  int nx = 0;           // plant: [q; q̇; x_d,plunge; x_d,pitch]
  int nd[2] = {0, 0};   // drive orders
  int w0[2] = {0, 0};   // first delay state of each input
  int nw[2] = {0, 0};   // delay states of each input
  int z0 = 0;           // MESO z_{k−1}: [z1 z2 z3] per DOF
  int yp0 = 0;          // MESO's previous measurement per DOF
  int vc0 = 0;          // velocity gain correction's filter states [s1 s2] per DOF (nvc each)
  int nvc = 0;          // 2 with the correction, else 0
  int xi0[2] = {0, 0};  // controller states
  int nxi[2] = {0, 0};
  int n = 0;
};

// The velocity gain correction (common/velocity_gain_correction.h) as rows of X[k], from this
// period's MESO rows z (3 × n) and the previous period's MESO state in X: its input
// x = (ẑ1[k] − ẑ1[k−1]) / T − (ẑ2[k] + ẑ2[k−1]) / 2 and its output y = b0 x + s1.
struct CorrectionRows {
  MatrixXd x, y;
};
CorrectionRows CorrectionSignals(const Layout& L, int i, const MatrixXd& z, double ts,
                                 const BiquadCoefficients& c) {
  CorrectionRows r;
  r.x = z.row(0) / ts - 0.5 * z.row(1);
  r.x(0, L.z0 + 3 * i) -= 1.0 / ts;
  r.x(0, L.z0 + 3 * i + 1) -= 0.5;
  r.y = c.b0 * r.x;
  r.y(0, L.vc0 + 2 * i) += 1.0;
  return r;
}

MatrixXd RealizedTransition(const VsdsLoop& loop, double u, double Ts) {
  const Eigen::Vector2d mr(loop.dof[0].moving_inertia, loop.dof[1].moving_inertia);
  const sim::LinearizedAirfoil lin = BareAirfoil(loop.airfoil, u, mr);
  Layout L;
  for (int i = 0; i < 2; ++i) {
    const StateSpaceModel& m = loop.dof[i].drive;
    if (m.num_inputs() != 1 || m.num_outputs() != 1 || m.time_domain != TimeDomain::kContinuous ||
        m.D.norm() != 0.0) {
      throw InputError(std::string("VSDS loop: the ") + kDofNames[i] +
                       " drive model must be continuous, single-input single-output, D = 0");
    }
    L.nd[i] = m.num_states();
  }
  L.nx = 4 + L.nd[0] + L.nd[1];
  // Continuous plant ẋ = Ac x + Bc v, y = Cy x (F_s), q = x[0..1].
  const Eigen::Matrix2d minv = lin.M.inverse();
  Eigen::Matrix2d ct = lin.C;
  for (int i = 0; i < 2; ++i) ct(i, i) += loop.dof[i].viscous_friction;
  MatrixXd Ac = MatrixXd::Zero(L.nx, L.nx), Bc = MatrixXd::Zero(L.nx, 2);
  MatrixXd Fd = MatrixXd::Zero(2, L.nx);  // F_d = Fd x
  int off = 4;
  for (int i = 0; i < 2; ++i) {
    const StateSpaceModel& m = loop.dof[i].drive;
    Ac.block(off, off, L.nd[i], L.nd[i]) = m.A;
    Bc.block(off, i, L.nd[i], 1) = m.B;
    Fd.block(i, off, 1, L.nd[i]) = m.C;
    off += L.nd[i];
  }
  MatrixXd qdd = MatrixXd::Zero(2, L.nx);  // q̈ = qdd x
  qdd.leftCols(2) = -minv * lin.K;
  qdd.middleCols(2, 2) = -minv * ct;
  qdd -= minv * Fd;
  Ac.topRightCorner(2, L.nx - 2).setZero();
  Ac.block(0, 2, 2, 2).setIdentity();
  Ac.middleRows(2, 2) += qdd;
  MatrixXd Cy = Fd + mr.asDiagonal() * qdd;
  for (int i = 0; i < 2; ++i) Cy(i, 2 + i) += loop.dof[i].viscous_friction;

  // Exact delayed ZOH per input.
  DelayedDiscretePair dz[2];
  for (int i = 0; i < 2; ++i) {
    const double tau = loop.dof[i].drive.input_delay_s + loop.dof[i].io_delay_samples * Ts;
    dz[i] = DiscretizeZohDelayed(Ac, Bc.col(i), Ts, tau);
    L.nw[i] = DelayStates(tau, Ts);
  }
  L.w0[0] = L.nx;
  L.w0[1] = L.w0[0] + L.nw[0];
  L.z0 = L.w0[1] + L.nw[1];
  L.yp0 = L.z0 + 6;
  L.vc0 = L.yp0 + 2;
  L.nvc = loop.velocity_gain_correction_hz > 0 ? 2 : 0;
  L.xi0[0] = L.vc0 + 2 * L.nvc;
  ControllerSs K[2];
  for (int i = 0; i < 2; ++i) {
    K[i] = ControllerStateSpace(loop.dof[i].gains, loop.use_uie);
    if (K[i].Dr.size() != 1 || K[i].Dy.size() != 1) {
      throw InputError(std::string("VSDS loop: the ") + kDofNames[i] +
                       " controller must be single-input single-output");
    }
    L.nxi[i] = static_cast<int>(K[i].Ak.rows());
  }
  L.xi0[1] = L.xi0[0] + L.nxi[0];
  L.n = L.xi0[1] + L.nxi[1];
  const int n = L.n;

  // Maps of the state X[k] to this period's signals.
  MatrixXd Q = MatrixXd::Zero(2, n), Y = MatrixXd::Zero(2, n);
  Q.leftCols(2).setIdentity();
  Y.leftCols(L.nx) = Cy;
  const Eigen::Matrix3d phi = observer::ExactTransition(loop.meso, 1.0, loop.rate_hz);
  const Eigen::Vector3d gam = observer::ExactSlopeInput(loop.meso, 1.0, loop.rate_hz);
  const Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();
  MatrixXd Z[2], R = MatrixXd::Zero(2, n), U = MatrixXd::Zero(2, n);
  const BiquadCoefficients vc =
      L.nvc > 0 ? ButterworthLowPass(loop.velocity_gain_correction_hz, loop.rate_hz)
                : BiquadCoefficients{};
  CorrectionRows corr[2];
  for (int i = 0; i < 2; ++i) {
    // z[k] = Φ (z[k−1] − e1 y[k−1]) + γ (y[k] − y[k−1]) / T + e1 y[k]   (observer/meso.h)
    Z[i] = MatrixXd::Zero(3, n);
    Z[i].middleCols(L.z0 + 3 * i, 3) = phi;
    Z[i].col(L.yp0 + i) += -phi * e1 - gam / Ts;
    Z[i] += (gam / Ts + e1) * Q.row(i);
    const VirtualLaw& law = loop.dof[i].law;
    MatrixXd velocity = Z[i].row(1);
    if (L.nvc > 0) {
      corr[i] = CorrectionSignals(L, i, Z[i], Ts, vc);
      velocity += corr[i].y;
    }
    R.row(i) = law.LinearStiffness() * Z[i].row(0) + law.damping * velocity;
    U.row(i).segment(L.xi0[i], L.nxi[i]) = K[i].Ck;
    U.row(i) += K[i].Dr(0, 0) * R.row(i) + K[i].Dy(0, 0) * Y.row(i);
  }
  // X[k+1] = T X[k].
  MatrixXd T = MatrixXd::Zero(n, n);
  T.topLeftCorner(L.nx, L.nx) = dz[0].Ad;
  for (int i = 0; i < 2; ++i) {
    const int d = dz[i].delay_samples;
    auto delayed = [&](int j) -> MatrixXd {  // u_i[k − j] as a row of X
      if (j == 0) return U.row(i);
      MatrixXd r = MatrixXd::Zero(1, n);
      r(0, L.w0[i] + j - 1) = 1.0;
      return r;
    };
    T.topRows(L.nx) += dz[i].Bd0 * delayed(d);
    if (dz[i].fraction > 0.0) T.topRows(L.nx) += dz[i].Bd1 * delayed(d + 1);
    if (L.nw[i] > 0) T.row(L.w0[i]) = U.row(i);
    for (int j = 1; j < L.nw[i]; ++j) T(L.w0[i] + j, L.w0[i] + j - 1) = 1.0;
    T.middleRows(L.z0 + 3 * i, 3) = Z[i];
    T.row(L.yp0 + i) = Q.row(i);
    if (L.nvc > 0) {  // s1' = b1 x − a1 y + s2, s2' = b2 x − a2 y
      const int s1 = L.vc0 + 2 * i;
      T.row(s1) = vc.b1 * corr[i].x - vc.a1 * corr[i].y;
      T(s1, s1 + 1) += 1.0;
      T.row(s1 + 1) = vc.b2 * corr[i].x - vc.a2 * corr[i].y;
    }
    T.middleRows(L.xi0[i], L.nxi[i]) = K[i].Br * R.row(i) + K[i].By * Y.row(i);
    T.block(L.xi0[i], L.xi0[i], L.nxi[i], L.nxi[i]) += K[i].Ak;
  }
  return T;
}

double Ts(const VsdsLoop& loop) {
  if (!(loop.rate_hz > 0.0) || !std::isfinite(loop.rate_hz)) {
    throw InputError("VSDS loop: rate_hz must be a positive number");
  }
  return 1.0 / loop.rate_hz;
}

cd ToS(cd z, double ts) { return std::log(z) / ts; }

}  // namespace

VsdsLoop VsdsLoopOnRig(const config::ControllerConfig& config, const sim::RigParameters& rig,
                       const sim::Scenario& airfoil, const VirtualLaw laws[2], bool use_uie) {
  VsdsLoop loop;
  loop.airfoil = airfoil;
  loop.meso = config.meso;
  loop.rate_hz = config.rate_hz;
  loop.velocity_gain_correction_hz = config.velocity_gain_correction_hz;
  loop.use_uie = use_uie;
  const sim::DriveChainParameters* chains[2] = {&rig.plunge, &rig.pitch};
  for (int i = 0; i < 2; ++i) {
    const auto it = config.dofs.find(kDofNames[i]);
    if (it == config.dofs.end()) {
      throw InputError(std::string("VSDS loop: the controller config has no ") + kDofNames[i] +
                       " DOF");
    }
    VsdsLoopDof& d = loop.dof[i];
    d.drive = chains[i]->drive;
    d.io_delay_samples = rig.io_delay_samples;
    d.moving_inertia = chains[i]->moving_inertia;
    d.viscous_friction = chains[i]->friction.viscous;
    d.gains = it->second.discrete;
    d.law = laws[i];
  }
  return loop;
}

MatrixXd VsdsLoopTransition(const VsdsLoop& loop, double u) {
  const double ts = Ts(loop);
  return loop.force_loop == ForceLoop::kIdeal ? IdealTransition(loop, u, ts)
                                              : RealizedTransition(loop, u, ts);
}

VsdsLoopPoint AnalyzeVsdsLoop(const VsdsLoop& loop, double u) {
  const double ts = Ts(loop);
  const MatrixXd T = VsdsLoopTransition(loop, u);
  const Eigen::VectorXcd z = Eigen::EigenSolver<MatrixXd>(T, false).eigenvalues();
  VsdsLoopPoint p;
  p.airspeed_mps = u;
  p.states = static_cast<int>(T.rows());
  p.max_real_per_s = -std::numeric_limits<double>::infinity();
  std::vector<cd> s(z.size());
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    p.spectral_radius = std::max(p.spectral_radius, std::abs(z[i]));
    s[i] = ToS(z[i], ts);
    if (s[i].real() > p.max_real_per_s) {
      p.max_real_per_s = s[i].real();
      p.growth_frequency_hz = std::abs(s[i].imag()) / (2 * M_PI);
    }
  }
  // The ideal-spring airfoil's poles at U, each matched to the nearest unused closed-loop pole.
  sim::Scenario ideal = loop.airfoil;
  ideal.plunge = loop.dof[0].law;
  ideal.pitch = loop.dof[1].law;
  const Eigen::Vector4cd ip =
      Eigen::EigenSolver<Eigen::Matrix4d>(sim::LinearizeAboutEquilibrium(ideal, u).A, false)
          .eigenvalues();
  std::vector<int> order = {0, 1, 2, 3};
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::abs(ip[a].imag()) != std::abs(ip[b].imag())
               ? std::abs(ip[a].imag()) < std::abs(ip[b].imag())
               : ip[a].real() > ip[b].real();
  });
  std::vector<bool> used(s.size(), false);
  for (int k : order) {
    if (ip[k].imag() < 0.0) continue;
    int best = -1;
    for (size_t j = 0; j < s.size(); ++j) {
      if (used[j] || (ip[k].imag() > 0.0 && s[j].imag() < 0.0)) continue;
      if (best < 0 || std::abs(s[j] - ip[k]) < std::abs(s[best] - ip[k])) best = int(j);
    }
    if (best < 0) continue;
    used[best] = true;
    VsdsMode m;
    m.eigenvalue = s[best];
    m.ideal = ip[k];
    m.frequency_hz = std::abs(s[best].imag()) / (2 * M_PI);
    m.oscillatory = std::abs(s[best].imag()) > 1e-9 * std::max(1.0, std::abs(s[best]));
    m.damping_ratio = std::abs(s[best]) > 0.0 ? -s[best].real() / std::abs(s[best]) : 1.0;
    if (!m.oscillatory) m.damping_ratio = s[best].real() < 0 ? 1.0 : -1.0;
    p.modes.push_back(m);
  }
  for (size_t i = 0; i < p.modes.size(); ++i) {
    if (!p.modes[i].oscillatory) continue;
    if (p.flutter_mode < 0 || p.modes[i].damping_ratio < p.modes[p.flutter_mode].damping_ratio) {
      p.flutter_mode = int(i);
    }
  }
  return p;
}

VsdsOnset FindVsdsOnset(const VsdsLoop& loop, double lo, double hi, int points, double tol) {
  if (!(lo >= 0.0) || !(hi > lo) || points < 2 || !(tol > 0.0)) {
    throw InputError("VSDS loop: onset search needs 0 <= speed_min < speed_max and >= 2 points");
  }
  VsdsOnset o;
  o.speed_min_mps = lo;
  o.speed_max_mps = hi;
  auto growth = [&](double u) { return AnalyzeVsdsLoop(loop, u).max_real_per_s; };
  double a = lo, ga = growth(lo);
  if (ga >= 0.0) {
    o.found = true;
    o.unstable_at_min = true;
    o.speed_mps = lo;
    return o;
  }
  double b = a;
  bool bracket = false;
  for (int k = 1; k < points && !bracket; ++k) {
    b = lo + (hi - lo) * k / (points - 1);
    if (growth(b) >= 0.0) {
      bracket = true;
    } else {
      a = b;
    }
  }
  if (!bracket) return o;
  while (b - a > tol * b) {
    const double m = 0.5 * (a + b);
    (growth(m) >= 0.0 ? b : a) = m;
  }
  o.found = true;
  o.speed_mps = b;
  const VsdsLoopPoint p = AnalyzeVsdsLoop(loop, b);
  // The pole that crossed: the one with the largest growth rate; aeroelastic if a mode is it.
  o.frequency_hz = p.growth_frequency_hz;
  for (const VsdsMode& m : p.modes) {
    if (m.eigenvalue.real() == p.max_real_per_s) o.aeroelastic = true;
  }
  return o;
}

}  // namespace vsds::synthesis
