#pragma once
// Internal (Ceres jets). The parameterization the output-error refinement works in. SISO, order n,
// parameters
//   θ = [denominator (n) | numerator c (n) | d (only when D is fitted)]
// chosen so that (a) every parameter value is a stable model and every stable strictly proper
// (or proper) transfer function of order n has one parameter vector up to the discrete
// relabelling of equal structures, so there are no continuous redundant directions (a full
// (A, B, C) has n² of them: the similarity transforms, which make the normal equations singular),
// and (b) the map is smooth, so Ceres sees exact derivatives.
//
// Continuous: Schwarz form in normalized time s̃ = s/ω (ω = time_scale_rad_s, the geometric mean
//   of the initial pole magnitudes, so that all entries are O(1)):
//     A = ω·S(b),  S = tridiag(sub = -b_n..-b_2, diag = 0..0,-b_1, super = 1),  B = ω·e_n,
//     C = c, D = d,  b_k = exp(θ_k).
//   S is Hurwitz iff every b_k > 0 (Schwarz 1956; the b_k are ratios of Routh-array entries), so
//   the exponential reparameterization makes stability unconditional without constraints.
// Discrete: controllable companion form of the denominator z^n + a_1 z^{n-1} + ... + a_n built
//   from reflection (Schur-Cohn / PARCOR) coefficients k_m = tanh(θ_m) ∈ (-1, 1) by the
//   Levinson step-up recursion; the polynomial q(w) is Schur stable iff every |k_m| < 1. The
//   denominator is q scaled to radius r = max_pole_radius (kMaxDiscretePoleRadius unless unstable
//   models are allowed), a_i = r^i q_i, i.e. its roots
//   are r times those of q: every pole lies in |z| < r even when tanh(θ) rounds to ±1 (large |θ|,
//   which a near-integrating mode drives the refinement to), so a marginal mode cannot turn into
//   an unstable one by rounding (it used to: DaISy flutter order 8 came out with |z| > 1).
//   A = companion(a), B = e_1, C = c, D = d.
#include <ceres/jet.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "common/state_space.h"
#include "identify/types.h"

namespace vsds::identify {

// Bound on the pole radius of the discrete structure. 1 − 1e-5: a time constant of 10^5 samples,
// beyond what any record of a stable plant can tell from an integrator (the DaISy records have
// 10^3 samples; a 10 kHz drive log would need ζ < 3e-4 at 60 Hz to reach it), and far enough
// from 1 that rounding in the companion form cannot push a pole across the unit circle.
constexpr double kMaxDiscretePoleRadius = 1.0 - 1e-5;

// With IdentifyOptions::allow_unstable the discrete bound is raised to the radius whose growth
// over the longest estimation record is kMaxUnstableGrowth (r^N = 1e8, at most kMaxUnstableRadius):
// an unstable mode must still be simulated over the record, and a free response that grows by
// 1e8 keeps the least-squares initial state and the Jacobian within double precision's reach
// (their conditioning scales with the growth squared, 1e16).
constexpr double kMaxUnstableGrowth = 1e8;
constexpr double kMaxUnstableRadius = 1.5;
double UnstablePoleRadiusBound(int longest_record_samples);

// The jets below are sized for the largest order identification supports (kMaxOrder, types.h).
// 2n (denominator, numerator) + d + the input delay's fraction.
constexpr int kMaxModelParams = 2 * kMaxOrder + 2;
using ParamJet = ceres::Jet<double, kMaxModelParams>;

struct ModelStructure {
  TimeDomain time_domain = TimeDomain::kContinuous;
  int order = 2;
  bool fit_d = false;
  // ω of the Schwarz form (continuous only).
  double time_scale_rad_s = 1.0;
  // The data's sample time (the ZOH step for continuous models; the model's for discrete ones).
  double sample_time_s = 1.0;

  // Input delay τ = (delay_samples + delay_fraction)·sample_time_s (continuous structures; a
  // discrete structure's delay is whole samples, delay_fraction = 0). With fit_delay the fraction
  // is the last parameter θ[delay_param_index()] ∈ [0, 1] (bounded in the solver) instead of
  // delay_fraction: the exact delayed ZOH (common/linear_systems.h DiscretizeZohDelayed) is smooth
  // in ε = fraction·Ts, so its derivative is carried by the jets like the other parameters, and
  // fraction 1 with d samples is the same model as fraction 0 with d + 1 (the outer search over d
  // in identify.cc moves across that seam).
  int delay_samples = 0;
  double delay_fraction = 0.0;
  bool fit_delay = false;
  // Discrete structures: every pole lies inside this radius (kMaxDiscretePoleRadius: stable;
  // UnstablePoleRadiusBound with IdentifyOptions::allow_unstable).
  double max_pole_radius = kMaxDiscretePoleRadius;

  int num_params() const { return 2 * order + (fit_d ? 1 : 0) + (fit_delay ? 1 : 0); }
  int delay_param_index() const { return 2 * order + (fit_d ? 1 : 0); }
  bool has_delay() const { return fit_delay || delay_samples > 0 || delay_fraction > 0.0; }
  // The Γ₁ u[k−d−1] term is present (a fractional delay, fixed or fitted).
  bool has_fractional_delay() const { return fit_delay || delay_fraction > 0.0; }
  // τ in seconds for parameters θ.
  double DelaySeconds(const double* theta) const {
    const double f = fit_delay ? theta[delay_param_index()] : delay_fraction;
    return (delay_samples + f) * sample_time_s;
  }
};

template <typename T>
using MatrixT = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;

// The values, and the derivatives with respect to parameter k, of a matrix of parameter jets.
inline Eigen::MatrixXd JetValues(const MatrixT<ParamJet>& m) {
  Eigen::MatrixXd v(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) v.data()[i] = m.data()[i].a;
  return v;
}
inline Eigen::MatrixXd JetDerivatives(const MatrixT<ParamJet>& m, int k) {
  Eigen::MatrixXd v(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) v.data()[i] = m.data()[i].v[k];
  return v;
}

// The model's matrices for parameters θ (continuous A, B, C, D or discrete ones).
template <typename T>
void BuildStateSpace(const ModelStructure& s, const T* theta, MatrixT<T>* A, MatrixT<T>* B,
                     MatrixT<T>* C, MatrixT<T>* D) {
  const int n = s.order;
  *A = MatrixT<T>::Zero(n, n);
  *B = MatrixT<T>::Zero(n, 1);
  *C = MatrixT<T>::Zero(1, n);
  *D = MatrixT<T>::Zero(1, 1);
  if (s.time_domain == TimeDomain::kContinuous) {
    using std::exp;
    const double w = s.time_scale_rad_s;
    for (int i = 0; i + 1 < n; ++i) {
      (*A)(i, i + 1) = T(w);
      (*A)(i + 1, i) = -w * exp(theta[n - 1 - i]);  // -b_{n-i}, b_k = exp(θ_{k-1})
    }
    (*A)(n - 1, n - 1) = -w * exp(theta[0]);  // -b_1
    (*B)(n - 1, 0) = T(w);
  } else {
    using std::tanh;
    // Step-up: a^(m)_i = a^(m-1)_i + k_m a^(m-1)_{m-i}, a^(m)_m = k_m.
    std::vector<T> a(n + 1, T(0)), prev(n + 1, T(0));
    a[0] = T(1);
    for (int m = 1; m <= n; ++m) {
      const T k = tanh(theta[m - 1]);
      prev = a;
      for (int i = 1; i < m; ++i) a[i] = prev[i] + k * prev[m - i];
      a[m] = k;
    }
    double scale = 1.0;  // r^(j+1)
    for (int j = 0; j < n; ++j) {
      scale *= s.max_pole_radius;
      (*A)(0, j) = -a[j + 1] * scale;
    }
    for (int i = 1; i < n; ++i) (*A)(i, i - 1) = T(1);
    (*B)(0, 0) = T(1);
  }
  for (int j = 0; j < n; ++j) (*C)(0, j) = theta[n + j];
  if (s.fit_d) (*D)(0, 0) = theta[2 * n];
}

inline double ScalarPart(double x) { return x; }
template <int N>
double ScalarPart(const ceres::Jet<double, N>& x) {
  return x.a;
}

// expm(M) by scaling and squaring with a degree-16 Taylor polynomial on ‖M/2^k‖₁ ≤ 1/2 (truncation
// error < 0.5^17/17! ≈ 2e-20, below double precision). Templated so that jets carry exact
// derivatives of the discretization (the derivative of the approximation, equal to that of expm
// to rounding).
template <typename T>
MatrixT<T> ExpmTaylor(const MatrixT<T>& M) {
  const Eigen::Index n = M.rows();
  double norm = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    double col = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) col += std::abs(ScalarPart(M(i, j)));
    norm = std::max(norm, col);
  }
  // A non-finite entry (an overflowed iterate of the refinement) has no exponential: NaN lets
  // the caller see it (Discretize's callers refuse non-finite matrices) instead of halving an
  // infinite norm forever. A finite norm needs at most ~1025 halvings (DBL_MAX ≈ 2^1024).
  if (!std::isfinite(norm)) {
    return MatrixT<T>::Constant(n, n, T(std::numeric_limits<double>::quiet_NaN()));
  }
  int squarings = 0;
  while (norm > 0.5) {
    norm *= 0.5;
    ++squarings;
  }
  const MatrixT<T> X = M * T(std::ldexp(1.0, -squarings));
  MatrixT<T> result = MatrixT<T>::Identity(n, n);
  MatrixT<T> term = MatrixT<T>::Identity(n, n);
  constexpr int kTaylorDegree = 16;
  for (int k = 1; k <= kTaylorDegree; ++k) {
    term = (term * X) * T(1.0 / k);
    result += term;
  }
  for (int i = 0; i < squarings; ++i) result = result * result;
  return result;
}

// Discrete-time matrices (ZOH at sample_time_s for continuous structures) and their derivatives
// with respect to every model parameter, for the sensitivity simulation.
// With an input delay (ModelStructure::has_delay) the recursion is
//   x[k+1] = Ad x[k] + Bd u[k−d] + Bd1 u[k−d−1]   (Bd = Γ₀, Bd1 = Γ₁; Bd1 empty without a
// fractional delay).
struct DiscretizedModel {
  int n = 0, p = 0;
  Eigen::MatrixXd Ad, Bd, C, D;
  std::vector<Eigen::MatrixXd> dAd, dBd, dC, dD;  // one per parameter
  Eigen::MatrixXd Bd1;
  std::vector<Eigen::MatrixXd> dBd1;
  // Every matrix and derivative is finite: false for parameters far outside any sensible model
  // (an overflowed exponential), which the refinement then refuses as a step.
  bool AllFinite() const;
};
DiscretizedModel Discretize(const ModelStructure& s, const double* theta);

// The model (continuous or discrete, as the structure) for θ, as a StateSpaceModel.
StateSpaceModel ModelFor(const ModelStructure& s, const Eigen::VectorXd& theta);

// θ of the structure whose transfer function matches `model` (which must have the structure's
// time domain and order). Poles the structure cannot represent are first moved inside it (a note
// is set in *stabilized): unstable ones are reflected into the stable region (the continuous
// structure and the default discrete bound), and any pole beyond the discrete bound
// max_pole_radius is scaled to just inside it. For continuous
// structures this also sets s->time_scale_rad_s from the model's poles. With s->fit_delay the
// delay parameter starts at s->delay_fraction (the model's own input_delay_s is not used: the
// structure's delay is what the data were shifted by).
Eigen::VectorXd ParametersFromModel(ModelStructure* s, const StateSpaceModel& model,
                                    bool* stabilized);

// The map from a discrete model to continuous time that inverts the ZOH: A = logm(Ad)/Ts (via the
// eigen-decomposition; a negative real eigenvalue, which has no real logarithm, is replaced by
// its magnitude), then B from B_d = ∫₀^Ts e^{Aσ}dσ B.
StateSpaceModel DiscreteToContinuous(const StateSpaceModel& discrete);

}  // namespace vsds::identify
