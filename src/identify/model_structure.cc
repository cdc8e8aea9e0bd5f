#include "identify/internal/model_structure.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "common/error.h"
#include "common/linear_systems.h"

namespace vsds::identify {

DiscretizedModel Discretize(const ModelStructure& s, const double* theta) {
  const int n = s.order, p = s.num_params();
  VSDS_CHECK(p <= kMaxModelParams, "Discretize: too many parameters");
  std::vector<ParamJet> th(p);
  for (int i = 0; i < p; ++i) th[i] = ParamJet(theta[i], i);
  MatrixT<ParamJet> A, B, C, D;
  BuildStateSpace(s, th.data(), &A, &B, &C, &D);
  MatrixT<ParamJet> Ad, Bd, Bd1;
  if (s.time_domain == TimeDomain::kContinuous && s.has_fractional_delay()) {
    // ε = fraction·Ts: Ad = e^{A(Ts−ε)} e^{Aε}, Γ₀ = ∫₀^{Ts−ε} e^{As} ds B,
    // Γ₁ = e^{A(Ts−ε)} ∫₀^ε e^{As} ds B, from two exponentials of [A B; 0 0] (jets through both).
    const ParamJet eps = (s.fit_delay ? th[s.delay_param_index()] : ParamJet(s.delay_fraction)) *
                         ParamJet(s.sample_time_s);
    MatrixT<ParamJet> M = MatrixT<ParamJet>::Zero(n + 1, n + 1);
    M.topLeftCorner(n, n) = A;
    M.topRightCorner(n, 1) = B;
    const MatrixT<ParamJet> late =
        ExpmTaylor(MatrixT<ParamJet>(M * (ParamJet(s.sample_time_s) - eps)));
    const MatrixT<ParamJet> early = ExpmTaylor(MatrixT<ParamJet>(M * eps));
    const MatrixT<ParamJet> late_A = late.topLeftCorner(n, n);
    Ad = late_A * early.topLeftCorner(n, n);
    Bd = late.topRightCorner(n, 1);
    Bd1 = late_A * early.topRightCorner(n, 1);
  } else if (s.time_domain == TimeDomain::kContinuous) {
    MatrixT<ParamJet> M = MatrixT<ParamJet>::Zero(n + 1, n + 1);
    M.topLeftCorner(n, n) = A * ParamJet(s.sample_time_s);
    M.topRightCorner(n, 1) = B * ParamJet(s.sample_time_s);
    const MatrixT<ParamJet> E = ExpmTaylor(M);
    Ad = E.topLeftCorner(n, n);
    Bd = E.topRightCorner(n, 1);
  } else {
    Ad = A;
    Bd = B;
  }
  DiscretizedModel dm;
  dm.n = n;
  dm.p = p;
  const auto value = [](const MatrixT<ParamJet>& m) { return JetValues(m); };
  const auto deriv = [](const MatrixT<ParamJet>& m, int k) { return JetDerivatives(m, k); };
  dm.Ad = value(Ad);
  dm.Bd = value(Bd);
  dm.C = value(C);
  dm.D = value(D);
  for (int k = 0; k < p; ++k) {
    dm.dAd.push_back(deriv(Ad, k));
    dm.dBd.push_back(deriv(Bd, k));
    dm.dC.push_back(deriv(C, k));
    dm.dD.push_back(deriv(D, k));
  }
  if (Bd1.size() > 0) {
    dm.Bd1 = value(Bd1);
    for (int k = 0; k < p; ++k) dm.dBd1.push_back(deriv(Bd1, k));
  }
  return dm;
}

bool DiscretizedModel::AllFinite() const {
  const auto finite = [](const std::vector<Eigen::MatrixXd>& v) {
    return std::all_of(v.begin(), v.end(), [](const Eigen::MatrixXd& m) { return m.allFinite(); });
  };
  return Ad.allFinite() && Bd.allFinite() && C.allFinite() && D.allFinite() && Bd1.allFinite() &&
         finite(dAd) && finite(dBd) && finite(dC) && finite(dD) && finite(dBd1);
}

StateSpaceModel ModelFor(const ModelStructure& s, const Eigen::VectorXd& theta) {
  StateSpaceModel m;
  BuildStateSpace<double>(s, theta.data(), &m.A, &m.B, &m.C, &m.D);
  m.time_domain = s.time_domain;
  m.sample_time_s = s.time_domain == TimeDomain::kDiscrete ? s.sample_time_s : 0.0;
  if (s.has_delay()) m.input_delay_s = s.DelaySeconds(theta.data());
  return m;
}

namespace {

// Monic polynomial coefficients [1, a_1, ..., a_n] with the given roots (complex roots in
// conjugate pairs, so the result is real).
Eigen::VectorXd PolyFromRoots(const Eigen::VectorXcd& roots) {
  std::vector<std::complex<double>> c(1, 1.0);
  for (Eigen::Index i = 0; i < roots.size(); ++i) {
    std::vector<std::complex<double>> next(c.size() + 1, 0.0);
    for (size_t j = 0; j < c.size(); ++j) {
      next[j] += c[j];
      next[j + 1] -= roots[i] * c[j];
    }
    c = next;
  }
  Eigen::VectorXd a(c.size());
  for (size_t j = 0; j < c.size(); ++j) a[j] = c[j].real();
  return a;
}

// Schwarz parameters b_1..b_n of a Hurwitz polynomial [1, a_1, ..., a_n]: with ρ_k the first
// column of the Routh array (ρ_{-1} = ρ_0 = 1), b_k = ρ_k / ρ_{k-2}.
Eigen::VectorXd SchwarzFromPoly(const Eigen::VectorXd& a) {
  const int n = static_cast<int>(a.size()) - 1;
  std::vector<std::vector<double>> rows(n + 1);
  for (int j = 0; j <= n; j += 2) rows[0].push_back(a[j]);
  for (int j = 1; j <= n; j += 2) rows[1].push_back(a[j]);
  std::vector<double> rho(n + 1);
  rho[0] = 1.0;
  // A tiny positive floor keeps the Routh recursion defined for a nearly marginal polynomial
  // (the poles were pushed into the open left half-plane before, so this only guards rounding).
  constexpr double kRouthFloor = 1e-10;
  for (int k = 1; k <= n; ++k) {
    if (k >= 2) {
      const auto& r2 = rows[k - 2];
      const auto& r1 = rows[k - 1];
      const double ratio = r2[0] / r1[0];
      std::vector<double> r;
      for (size_t j = 0; j + 1 < r2.size(); ++j) {
        const double next1 = j + 1 < r1.size() ? r1[j + 1] : 0.0;
        r.push_back(r2[j + 1] - ratio * next1);
      }
      if (r.empty()) r.push_back(0.0);
      rows[k] = r;
    }
    if (rows[k].empty()) rows[k].push_back(0.0);
    rows[k][0] = std::max(rows[k][0], kRouthFloor);
    rho[k] = rows[k][0];
  }
  Eigen::VectorXd b(n);
  for (int k = 1; k <= n; ++k) b[k - 1] = rho[k] / (k >= 2 ? rho[k - 2] : 1.0);
  return b;
}

// Reflection coefficients of a Schur-stable polynomial [1, a_1, ..., a_n] (Levinson step-down).
Eigen::VectorXd ReflectionFromPoly(const Eigen::VectorXd& poly) {
  const int n = static_cast<int>(poly.size()) - 1;
  std::vector<double> a(poly.data(), poly.data() + poly.size());
  Eigen::VectorXd k(n);
  // |k| < 1 is guaranteed for a stable polynomial; the clamp guards rounding for poles within
  // 1e-6 of the unit circle.
  constexpr double kMaxReflection = 1.0 - 1e-9;
  for (int m = n; m >= 1; --m) {
    const double km = std::clamp(a[m], -kMaxReflection, kMaxReflection);
    k[m - 1] = km;
    std::vector<double> prev(m, 0.0);
    prev[0] = 1.0;
    for (int i = 1; i < m; ++i) prev[i] = (a[i] - km * a[m - i]) / (1.0 - km * km);
    a.assign(prev.begin(), prev.end());
  }
  return k;
}

}  // namespace

double UnstablePoleRadiusBound(int longest_record_samples) {
  VSDS_CHECK(longest_record_samples > 0, "UnstablePoleRadiusBound: empty record");
  return std::min(kMaxUnstableRadius,
                  std::pow(kMaxUnstableGrowth, 1.0 / static_cast<double>(longest_record_samples)));
}

Eigen::VectorXd ParametersFromModel(ModelStructure* s, const StateSpaceModel& model,
                                    bool* stabilized) {
  const int n = s->order;
  VSDS_CHECK(model.num_states() == n, "ParametersFromModel: order mismatch");
  VSDS_CHECK(model.time_domain == s->time_domain, "ParametersFromModel: time domain mismatch");
  Eigen::VectorXcd poles = Eigen::EigenSolver<Eigen::MatrixXd>(model.A).eigenvalues();
  *stabilized = false;
  Eigen::VectorXd theta(s->num_params());
  Eigen::MatrixXd At = model.A, Bt = model.B;  // target realization (time-scaled if continuous)
  if (s->time_domain == TimeDomain::kContinuous) {
    // ω: geometric mean of the pole magnitudes, floored so that an integrator-like pole does not
    // make it zero (1e-3 of the Nyquist rate is far below anything the data can resolve).
    const double floor_rad_s = 1e-3 * M_PI / s->sample_time_s;
    double log_sum = 0.0;
    for (Eigen::Index i = 0; i < n; ++i)
      log_sum += std::log(std::max(std::abs(poles[i]), floor_rad_s));
    const double w = std::exp(log_sum / n);
    s->time_scale_rad_s = w;
    // Poles in the closed right half-plane are mirrored; a minimum damping margin of 1e-4 of the
    // pole magnitude keeps the Routh recursion well defined.
    constexpr double kMinRelativeDamping = 1e-4;
    for (Eigen::Index i = 0; i < n; ++i) {
      std::complex<double> l = poles[i] / w;
      const double margin = kMinRelativeDamping * std::max(std::abs(l), floor_rad_s / w);
      if (l.real() > -margin) {
        *stabilized = true;
        l = {-std::max(std::abs(l.real()), margin), l.imag()};
      }
      poles[i] = l;
    }
    theta.head(n) = SchwarzFromPoly(PolyFromRoots(poles)).array().log();
    At /= w;
    Bt /= w;
  } else {
    // The start model's poles stay 9e-5 inside the structure's bound (0.9999 for the stable
    // bound): the reflection coefficients of a pole on the bound would be ±1, θ = ±inf.
    constexpr double kStartMargin = 9e-5;
    const double max_radius = s->max_pole_radius - kStartMargin;
    const bool stable_structure = s->max_pole_radius <= 1.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      std::complex<double> l = poles[i];
      if (std::abs(l) >= max_radius || (stable_structure && std::abs(l) > 1.0)) {
        *stabilized = true;
        if (stable_structure && std::abs(l) > 1.0) l = 1.0 / std::conj(l);
        if (std::abs(l) > max_radius) l *= max_radius / std::abs(l);
      }
      poles[i] = l / s->max_pole_radius;  // the roots of q (see BuildStateSpace)
    }
    theta.head(n) = ReflectionFromPoly(PolyFromRoots(poles)).array().atanh();
  }
  // Numerator by matching the first n Markov parameters (with equal denominators this fixes the
  // transfer function): c K = M, K = [B_s, A_s B_s, ...] in the same (scaled) time.
  theta.segment(n, n).setZero();
  if (s->fit_d) theta[2 * n] = model.D(0, 0);
  if (s->fit_delay) theta[s->delay_param_index()] = s->delay_fraction;  // the start value
  StateSpaceModel structured = ModelFor(*s, theta);
  Eigen::MatrixXd As = structured.A, Bs = structured.B;
  if (s->time_domain == TimeDomain::kContinuous) {
    As /= s->time_scale_rad_s;
    Bs /= s->time_scale_rad_s;
  }
  Eigen::MatrixXd K(n, n);
  Eigen::RowVectorXd M(n);
  Eigen::VectorXd ks = Bs.col(0), kt = Bt.col(0);
  for (int k = 0; k < n; ++k) {
    K.col(k) = ks;
    M[k] = model.C.row(0).dot(kt);
    ks = As * ks;
    kt = At * kt;
  }
  theta.segment(n, n) = K.transpose().fullPivLu().solve(M.transpose());
  if (!theta.allFinite()) {
    throw ComputationError(
        "the initial model cannot be put into the refinement's structure "
        "(non-finite parameters)");
  }
  return theta;
}

StateSpaceModel DiscreteToContinuous(const StateSpaceModel& d) {
  VSDS_CHECK(d.time_domain == TimeDomain::kDiscrete, "DiscreteToContinuous: not discrete");
  const double ts = d.sample_time_s;
  const Eigen::Index n = d.A.rows();
  Eigen::EigenSolver<Eigen::MatrixXd> es(d.A);
  Eigen::VectorXcd lambda = es.eigenvalues();
  const Eigen::MatrixXcd V = es.eigenvectors();
  Eigen::VectorXcd sv(n);
  // A pole at z = 0 (a pure delay the subspace step may return) has no continuous equivalent;
  // it becomes a pole 1e6 times faster than the sample rate's decay, i.e. negligible dynamics.
  constexpr double kMinRadius = 1e-6;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::complex<double> l = lambda[i];
    if (std::abs(l.imag()) <= 1e-12 * std::abs(l) && l.real() < 0) l = -l;
    if (std::abs(l) < kMinRadius) l = kMinRadius;
    sv[i] = std::log(l) / ts;
  }
  StateSpaceModel c = d;
  c.time_domain = TimeDomain::kContinuous;
  c.sample_time_s = 0.0;
  Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  if (!lu.isInvertible()) {
    throw ComputationError(
        "the subspace model has a defective A (repeated poles): cannot convert "
        "it to continuous time; try another order or --time-domain discrete");
  }
  c.A = (V * sv.asDiagonal() * lu.inverse()).real();
  const DiscretePair gamma = DiscretizeZoh(c.A, Eigen::MatrixXd::Identity(n, n), ts);
  c.B = gamma.Bd.fullPivLu().solve(d.B);
  return c;
}

}  // namespace vsds::identify
