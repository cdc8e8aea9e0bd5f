#include "synthesis/uie_lqg.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/text.h"

namespace vsds::synthesis {

namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using cd = std::complex<double>;
using config::Discretization;

constexpr double kPi = 3.14159265358979323846;

// A pole for the reports: 5 digits, real poles without "+0i".
std::string PoleText(cd z) { return FormatComplex(z, 5, true); }

MatrixXd Pinv(const MatrixXd& M) { return M.completeOrthogonalDecomposition().pseudoInverse(); }

// Inverse for square well-conditioned M, pseudo-inverse otherwise; `what` names the quantity.
MatrixXd InverseOrPinv(const MatrixXd& M, const std::string& what) {
  if (M.rows() == M.cols()) {
    Eigen::FullPivLU<MatrixXd> lu(M);
    if (lu.rcond() > 1e-14) return lu.inverse();
    throw ComputationError("synthesize: " + what + " is singular (reciprocal condition " +
                           FormatSignificant(lu.rcond(), 6) + ")");
  }
  return Pinv(M);
}

riccati::RiccatiEquation Equation(bool discrete) {
  return discrete ? riccati::RiccatiEquation::kDare : riccati::RiccatiEquation::kCare;
}

// Gain of a dual (estimator-form) Riccati design for the pair (A, C): L = P Cᵀ V⁻¹ (continuous) or
// the predictor gain A P Cᵀ (V + C P Cᵀ)⁻¹ (discrete).
MatrixXd EstimatorGain(const MatrixXd& A, const MatrixXd& C, const MatrixXd& W, const MatrixXd& V,
                       bool discrete, const riccati::RiccatiOptions& ro, const std::string& what,
                       std::vector<std::string>* reports) {
  riccati::RiccatiProblem p;
  p.A = A.transpose();
  p.B = C.transpose();
  p.Q = W;
  p.R = V;
  try {
    const riccati::RiccatiSummary s = riccati::SolveRiccati(Equation(discrete), p, ro);
    if (reports) reports->push_back(what + ": " + s.BriefReport());
    return s.K.transpose();
  } catch (const ComputationError& e) {
    throw ComputationError("synthesize: " + what + ": " + e.what());
  } catch (const InputError& e) {
    throw InputError("synthesize: " + what + ": " + e.what());
  }
}

MatrixXd RegulatorGain(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       bool discrete, const riccati::RiccatiOptions& ro, const std::string& what,
                       std::vector<std::string>* reports) {
  riccati::RiccatiProblem p;
  p.A = A;
  p.B = B;
  p.Q = Q;
  p.R = R;
  try {
    const riccati::RiccatiSummary s = riccati::SolveRiccati(Equation(discrete), p, ro);
    if (reports) reports->push_back(what + ": " + s.BriefReport());
    return s.K;
  } catch (const ComputationError& e) {
    throw ComputationError("synthesize: " + what + ": " + e.what());
  } catch (const InputError& e) {
    throw InputError("synthesize: " + what + ": " + e.what());
  }
}

MatrixXd BlockDiag(const MatrixXd& a, const MatrixXd& b) {
  MatrixXd m = MatrixXd::Zero(a.rows() + b.rows(), a.cols() + b.cols());
  m.topLeftCorner(a.rows(), a.cols()) = a;
  m.bottomRightCorner(b.rows(), b.cols()) = b;
  return m;
}

// (Φ, Γ) of ẋ = F x + G v at Ts: exact ZOH, or the bilinear state transition.
DiscretePair Discretize(const MatrixXd& F, const MatrixXd& G, double Ts, Discretization method) {
  if (method == Discretization::kTustin) {
    const Eigen::Index n = F.rows();
    const MatrixXd I = MatrixXd::Identity(n, n);
    Eigen::PartialPivLU<MatrixXd> lu(I - 0.5 * Ts * F);
    return {lu.solve(I + 0.5 * Ts * F), lu.solve(G) * Ts};
  }
  return DiscretizeZoh(F, G, Ts);
}

}  // namespace

ControllerSs ControllerStateSpace(const config::GainSet& g, bool use_uie) {
  const bool discrete = g.sample_time_s > 0.0;
  const Eigen::Index nz = g.A.rows(), m = g.B.cols(), p = g.C.rows();
  const Eigen::Index nf = use_uie ? g.Af.rows() : 0;
  const Eigen::Index N = nz + p + nf;
  ControllerSs c;
  c.Ak = MatrixXd::Zero(N, N);
  c.Br = MatrixXd::Zero(N, p);
  c.By = MatrixXd::Zero(N, p);
  c.Ck = MatrixXd::Zero(m, N);
  c.Dr = g.Kr;
  c.Dy = MatrixXd::Zero(m, p);
  // u = −Kx ẑ − Kw x_w + Kr r − d,  d = Cf x_f + Kd (y − C ẑ)
  c.Ck.leftCols(nz) = -g.Kx;
  c.Ck.middleCols(nz, p) = -g.Kw;
  if (use_uie) {
    c.Ck.leftCols(nz) += g.Kd * g.C;
    c.Ck.rightCols(nf) = -g.Cf;
    c.Dy = -g.Kd;
  }
  // ẑ⁺ = A ẑ + B u_c + L (y − C ẑ)
  c.Ak.block(0, 0, nz, nz) = g.A - g.B * g.Kx - g.L * g.C;
  c.Ak.block(0, nz, nz, p) = -g.B * g.Kw;
  c.Br.topRows(nz) = g.B * g.Kr;
  c.By.topRows(nz) = g.L;
  // x_w⁺ = x_w + Ts (r − y)   or   ẋ_w = r − y
  const double ts = discrete ? g.sample_time_s : 1.0;
  if (discrete) c.Ak.block(nz, nz, p, p).setIdentity();
  c.Br.middleRows(nz, p) = ts * MatrixXd::Identity(p, p);
  c.By.middleRows(nz, p) = -ts * MatrixXd::Identity(p, p);
  // x_f⁺ = Af x_f + Bf d
  if (use_uie) {
    c.Ak.block(nz + p, 0, nf, nz) = -g.Bf * g.Kd * g.C;
    c.Ak.block(nz + p, nz + p, nf, nf) = g.Af + g.Bf * g.Cf;
    c.By.bottomRows(nf) = g.Bf * g.Kd;
  }
  return c;
}

namespace {

// Plant seen by the controller: continuous (A, B, C) or ZOH with the one-sample input delay.
struct PlantSs {
  MatrixXd A, B, C;
};

// The sampled plant with every delay between the command and its action: the one-sample
// computation delay plus the model's own input_delay_s, as one delay-augmented ZOH model
// (common/linear_systems.h; with input_delay_s = 0 it is [x; u_prev], the plain one-sample case).
// The continuous loop (Ts = 0) has no delay: a continuous state-space loop cannot represent one.
StateSpaceModel SampledDesignPlant(const StateSpaceModel& model, double Ts) {
  StateSpaceModel delayed = model;
  delayed.input_delay_s = model.input_delay_s + Ts;
  return DelayAugmentedDiscrete(delayed, Ts);
}

PlantSs TruePlant(const StateSpaceModel& model, double Ts) {
  if (Ts <= 0.0) return {model.A, model.B, model.C};
  const StateSpaceModel p = SampledDesignPlant(model, Ts);
  return {p.A, p.B, p.C};
}

ClosedLoopSystem Close(const PlantSs& P, const ControllerSs& K, double Ts) {
  const Eigen::Index np = P.A.rows(), nk = K.Ak.rows();
  ClosedLoopSystem cl;
  cl.sample_time_s = Ts;
  cl.A.resize(np + nk, np + nk);
  cl.A << P.A + P.B * K.Dy * P.C, P.B * K.Ck, K.By * P.C, K.Ak;
  cl.B.resize(np + nk, K.Br.cols());
  cl.B << P.B * K.Dr, K.Br;
  cl.C = MatrixXd::Zero(P.C.rows(), np + nk);
  cl.C.leftCols(np) = P.C;
  return cl;
}

cd FrequencyVariable(double f_hz, double Ts) {
  const double w = 2.0 * kPi * f_hz;
  return Ts > 0.0 ? std::exp(cd(0.0, w * Ts)) : cd(0.0, w);
}

// C (λI − A)⁻¹ B + D at λ (SISO value of the first channel).
cd Response(const MatrixXd& A, const MatrixXd& B, const MatrixXd& C, const MatrixXd& D, cd lambda) {
  const Eigen::Index n = A.rows();
  const MatrixXcd M = lambda * MatrixXcd::Identity(n, n) - A.cast<cd>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(B.col(0).cast<cd>());
  cd v = (C.row(0).cast<cd>() * x)(0);
  if (D.size() > 0) v += D(0, 0);
  return v;
}

double WrapDeg(double deg) {
  while (deg > 180.0) deg -= 360.0;
  while (deg <= -180.0) deg += 360.0;
  return deg;
}

}  // namespace

DofWeights DofWeights::FromScalars(int n, int m, int p, double ow, double iw, double uw, double pn,
                                   double mn, double sw, double vw, double tau_s) {
  DofWeights w;
  w.lqi_output_weight = ow * MatrixXd::Identity(p, p);
  w.lqi_integral_weight = iw * MatrixXd::Identity(p, p);
  w.lqi_input_weight = uw * MatrixXd::Identity(m, m);
  w.kalman_process_noise = pn * MatrixXd::Identity(n, n);
  w.kalman_measurement_noise = mn * MatrixXd::Identity(p, p);
  w.uie_state_weight = sw * MatrixXd::Identity(n, n);
  w.uie_output_weight = vw * MatrixXd::Identity(p, p);
  w.filter_time_constant_s = tau_s;
  return w;
}

std::string DofWeights::Validate(int n, int m, int p) const {
  auto check = [](const MatrixXd& M, int r, const char* name) -> std::string {
    if (M.rows() != r || M.cols() != r) {
      return std::string(name) + " must be " + std::to_string(r) + "x" + std::to_string(r) +
             ", got " + std::to_string(M.rows()) + "x" + std::to_string(M.cols());
    }
    return "";
  };
  for (const std::string& e : {check(lqi_output_weight, p, "lqi.output_weight"),
                               check(lqi_integral_weight, p, "lqi.integral_weight"),
                               check(lqi_input_weight, m, "lqi.input_weight"),
                               check(kalman_process_noise, n, "kalman.process_noise"),
                               check(kalman_measurement_noise, p, "kalman.measurement_noise"),
                               check(uie_state_weight, n, "uie.state_weight"),
                               check(uie_output_weight, p, "uie.output_weight")}) {
    if (!e.empty()) return e;
  }
  if (!(filter_time_constant_s > 0.0)) return "uie.filter_time_constant_s must be > 0";
  return "";
}

bool SynthesisOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) return fail("rate_hz must be a positive number");
  if (!(max_search_rate_hz >= rate_hz)) return fail("max_search_rate_hz must be >= rate_hz");
  if (points_per_decade < 10) return fail("points_per_decade must be >= 10");
  std::string e;
  if (!riccati.IsValid(&e)) return fail("riccati options: " + e);
  return true;
}

config::GainSet ContinuousGains(const StateSpaceModel& model, const DofWeights& w,
                                const riccati::RiccatiOptions& ro,
                                std::vector<std::string>* reports) {
  const std::string bad = model.Validate();
  if (!bad.empty()) throw InputError("synthesize: model '" + model.name + "': " + bad);
  if (model.time_domain != TimeDomain::kContinuous) {
    throw InputError("synthesize: model '" + model.name + "' must be continuous-time");
  }
  if (model.D.norm() != 0.0) {
    throw InputError(
        "synthesize: model '" + model.name +
        "': D must be zero (the UIE-LQG structure assumes a strictly proper drive model)");
  }
  const int n = model.num_states(), m = model.num_inputs(), p = model.num_outputs();
  const std::string wbad = w.Validate(n, m, p);
  if (!wbad.empty()) throw InputError("synthesize: weights for '" + model.name + "': " + wbad);
  const MatrixXd &A = model.A, &B = model.B, &C = model.C;

  config::GainSet g;
  g.A = A;
  g.B = B;
  g.C = C;
  g.D = model.D;
  // LQI on [x; x_w], ẋ_w = r − y.
  MatrixXd Aa = MatrixXd::Zero(n + p, n + p), Ba = MatrixXd::Zero(n + p, m);
  Aa.topLeftCorner(n, n) = A;
  Aa.bottomLeftCorner(p, n) = -C;
  Ba.topRows(n) = B;
  const MatrixXd Qa = BlockDiag(C.transpose() * w.lqi_output_weight * C, w.lqi_integral_weight);
  const MatrixXd K =
      RegulatorGain(Aa, Ba, Qa, w.lqi_input_weight, false, ro, "LQI (continuous)", reports);
  g.Kx = K.leftCols(n);
  g.Kw = K.rightCols(p);
  g.L = EstimatorGain(A, C, w.kalman_process_noise, w.kalman_measurement_noise, false, ro,
                      "Kalman (continuous)", reports);
  const MatrixXd Lv = EstimatorGain(A - g.L * C, C, w.uie_state_weight, w.uie_output_weight, false,
                                    ro, "UIE (continuous)", reports);
  g.Kd = Pinv(B) * Lv;
  g.Kr = InverseOrPinv(C * (B * g.Kx - A).partialPivLu().solve(B), "the DC gain C (B Kx - A)^-1 B");
  const double tau = w.filter_time_constant_s;
  g.Af = -MatrixXd::Identity(m, m) / tau;
  g.Bf = MatrixXd::Identity(m, m) / tau;
  g.Cf = MatrixXd::Identity(m, m);
  g.sample_time_s = 0.0;
  return g;
}

namespace {

// The "dare" design at Ts on the delay-augmented ZOH plant: LQI, Kalman and UIE gains by DARE,
// the DC gain K_r of the sampled loop and the ZOH of G_f.
config::GainSet DareGains(const StateSpaceModel& model, const DofWeights& w, double Ts,
                          const riccati::RiccatiOptions& ro, std::vector<std::string>* reports) {
  const Eigen::Index n = model.num_states(), m = model.num_inputs(), p = model.num_outputs();
  config::GainSet g;
  g.sample_time_s = Ts;
  const double tau = w.filter_time_constant_s;
  const DiscretePair d = DiscretizeZoh(model.A, model.B, Ts);
  // z = [x; u_prev]: the command computed at sample k acts during sample k+1. A model with
  // input_delay_s τ adds its delay states (exact delayed ZOH): z = [x; w_1..w_q], w_j = u[k−j],
  // q = states of the delay τ + Ts, so the observer predicts through the whole dead time and the
  // LQI is designed on the plant it will really drive.
  const StateSpaceModel plant = SampledDesignPlant(model, Ts);
  const Eigen::Index nz = plant.num_states();
  g.A = plant.A;
  g.B = plant.B;
  g.C = plant.C;
  g.D = MatrixXd::Zero(p, m);
  // LQI: x_w⁺ = x_w + Ts (r − y). Weights are the continuous ones times Ts (the sampled
  // integral of the cost), so gains tend to the continuous ones as Ts → 0.
  MatrixXd Aa = MatrixXd::Zero(nz + p, nz + p), Ba = MatrixXd::Zero(nz + p, m);
  Aa.topLeftCorner(nz, nz) = g.A;
  Aa.bottomLeftCorner(p, nz) = -Ts * g.C;
  Aa.bottomRightCorner(p, p).setIdentity();
  Ba.topRows(nz) = g.B;
  const MatrixXd Qa =
      Ts * BlockDiag(g.C.transpose() * w.lqi_output_weight * g.C, w.lqi_integral_weight);
  const MatrixXd K =
      RegulatorGain(Aa, Ba, Qa, Ts * w.lqi_input_weight, true, ro, "LQI (DARE)", reports);
  g.Kx = K.leftCols(nz);
  g.Kw = K.rightCols(p);
  // Kalman: process noise W·Ts on x (none on the delay state, it is known), measurement V/Ts.
  const MatrixXd Wd = BlockDiag(Ts * w.kalman_process_noise, MatrixXd::Zero(nz - n, nz - n));
  g.L = EstimatorGain(g.A, g.C, Wd, w.kalman_measurement_noise / Ts, true, ro, "Kalman (DARE)",
                      reports);
  const MatrixXd Wu = BlockDiag(Ts * w.uie_state_weight, MatrixXd::Zero(nz - n, nz - n));
  const MatrixXd Lv = EstimatorGain(g.A - g.L * g.C, g.C, Wu, w.uie_output_weight / Ts, true, ro,
                                    "UIE (DARE)", reports);
  // The unknown input acts through the ZOH input matrix on x: K_d = Bd† L_v[x rows].
  g.Kd = Pinv(d.Bd) * Lv.topRows(n);
  const MatrixXd I = MatrixXd::Identity(nz, nz);
  g.Kr = InverseOrPinv(g.C * (I - g.A + g.B * g.Kx).partialPivLu().solve(g.B),
                       "the discrete DC gain C (I - A + B Kx)^-1 B");
  const DiscretePair f =
      DiscretizeZoh(-MatrixXd::Identity(m, m) / tau, MatrixXd::Identity(m, m) / tau, Ts);
  g.Af = f.Ad;
  g.Bf = f.Bd;
  g.Cf = MatrixXd::Identity(m, m);
  return g;
}

// The continuous controller discretized at Ts ("zoh" or "tustin"): observer
// ẑ' = (A − L C) ẑ + B u_c + L y and G_f; the feedback gains are the continuous ones.
config::GainSet DiscretizedControllerGains(const StateSpaceModel& model,
                                           const config::GainSet& cont, double Ts,
                                           Discretization method,
                                           std::vector<std::string>* reports) {
  const Eigen::Index n = model.num_states(), m = model.num_inputs(), p = model.num_outputs();
  const MatrixXd &A = model.A, &B = model.B, &C = model.C;
  if (model.input_delay_s > 0.0) {
    throw InputError("synthesize: model '" + model.name + "' has input_delay_s " +
                     FormatSignificant(model.input_delay_s, 6) + " s: discretization \"" +
                     ToString(method) +
                     "\" discretizes the continuous controller, which cannot represent a delay; "
                     "use \"dare\" (designed on the delay-augmented sampled plant)");
  }
  config::GainSet g;
  g.sample_time_s = Ts;
  MatrixXd G(n, m + p);
  G << B, cont.L;
  const DiscretePair o = Discretize(A - cont.L * C, G, Ts, method);
  g.C = C;
  g.D = MatrixXd::Zero(p, m);
  g.L = o.Bd.rightCols(p);
  g.B = o.Bd.leftCols(m);
  g.A = o.Ad + g.L * C;
  g.Kx = cont.Kx;
  g.Kw = cont.Kw;
  g.Kr = cont.Kr;
  g.Kd = cont.Kd;
  const DiscretePair f = Discretize(cont.Af, cont.Bf, Ts, method);
  g.Af = f.Ad;
  g.Bf = f.Bd;
  g.Cf = cont.Cf;
  if (reports) {
    reports->push_back(std::string("discrete gains: continuous controller discretized by ") +
                       ToString(method));
  }
  return g;
}

}  // namespace

config::GainSet DiscreteGains(const StateSpaceModel& model, const config::GainSet& cont,
                              const DofWeights& w, double Ts, Discretization method,
                              const riccati::RiccatiOptions& ro,
                              std::vector<std::string>* reports) {
  if (method == Discretization::kDare) return DareGains(model, w, Ts, ro, reports);
  return DiscretizedControllerGains(model, cont, Ts, method, reports);
}

ClosedLoopSystem SampledClosedLoop(const StateSpaceModel& model, const config::GainSet& discrete,
                                   bool use_uie) {
  VSDS_CHECK(discrete.sample_time_s > 0.0, "SampledClosedLoop needs a discrete gain set");
  return Close(TruePlant(model, discrete.sample_time_s), ControllerStateSpace(discrete, use_uie),
               discrete.sample_time_s);
}

ClosedLoopSystem ContinuousClosedLoop(const StateSpaceModel& model, const config::GainSet& cont,
                                      bool use_uie) {
  return Close(TruePlant(model, 0.0), ControllerStateSpace(cont, use_uie), 0.0);
}

namespace {

// Tracking figures of T(r→y): |T| at DC (continuous λ = 0, discrete λ = 1) and the phase lag and
// magnitude at 2 and 3 Hz.
void TrackingFigures(const ClosedLoopSystem& cl, LoopReport* rep) {
  const double Ts = cl.sample_time_s;
  const cd t0 = Response(cl.A, cl.B, cl.C, MatrixXd(), Ts > 0.0 ? cd(1.0, 0.0) : cd(0.0, 0.0));
  rep->dc_gain = std::abs(t0);
  const cd t2 = Response(cl.A, cl.B, cl.C, MatrixXd(), FrequencyVariable(2.0, Ts));
  const cd t3 = Response(cl.A, cl.B, cl.C, MatrixXd(), FrequencyVariable(3.0, Ts));
  rep->phase_lag_2hz_deg = -std::arg(t2) * 180.0 / kPi;
  rep->phase_lag_3hz_deg = -std::arg(t3) * 180.0 / kPi;
  rep->magnitude_2hz = std::abs(t2);
  rep->magnitude_3hz = std::abs(t3);
}

// Loop gain at the plant input, L = −K_y P at λ (1 + L = 0 is the characteristic equation).
cd LoopGain(const PlantSs& P, const ControllerSs& K, cd lambda) {
  return -Response(K.Ak, K.By, K.Ck, K.Dy, lambda) * Response(P.A, P.B, P.C, MatrixXd(), lambda);
}

// One point of the frequency sweep: the loop gain at the plant input and |T(r→y)|.
struct SweepPoint {
  double f_hz;
  cd loop;
  double tracking;
};

// Phase crossover between two sweep points (L crosses the negative real axis): keeps the gain
// margin of smallest magnitude.
void UpdateGainMargin(const SweepPoint& a, const SweepPoint& b, LoopReport* rep) {
  if ((a.loop.imag() > 0.0) == (b.loop.imag() > 0.0) || a.loop.imag() == 0.0) return;
  const double t = a.loop.imag() / (a.loop.imag() - b.loop.imag());
  const double re = a.loop.real() + t * (b.loop.real() - a.loop.real());
  if (!(re < 0.0)) return;
  const double gm = -20.0 * std::log10(-re);
  if (std::abs(gm) < std::abs(rep->gain_margin_db)) {
    rep->gain_margin_db = gm;
    rep->gain_margin_frequency_hz = a.f_hz + t * (b.f_hz - a.f_hz);
  }
}

// Gain crossover |L| = 1 between two sweep points: keeps the phase margin of smallest magnitude.
void UpdatePhaseMargin(const SweepPoint& a, const SweepPoint& b, LoopReport* rep) {
  const double m0 = std::abs(a.loop), m1 = std::abs(b.loop);
  if (!((m0 - 1.0) * (m1 - 1.0) < 0.0)) return;
  const double t = (1.0 - m0) / (m1 - m0);
  const double fc = a.f_hz + t * (b.f_hz - a.f_hz);
  const cd lc = a.loop + t * (b.loop - a.loop);
  const double pm = WrapDeg(180.0 + std::arg(lc) * 180.0 / kPi);
  if (std::abs(pm) < std::abs(rep->phase_margin_deg)) {
    rep->phase_margin_deg = pm;
    rep->crossover_frequency_hz = fc;
  }
}

// Margins at the plant input and the −3 dB tracking bandwidth from a log-spaced sweep from
// 0.01 Hz to Nyquist (1e5 Hz for a continuous loop), crossings interpolated linearly.
void SweepMargins(const PlantSs& P, const ControllerSs& K, const ClosedLoopSystem& cl,
                  int points_per_decade, LoopReport* rep) {
  const double Ts = cl.sample_time_s;
  const double f_lo = 0.01;
  const double f_hi = Ts > 0.0 ? 0.4999 / Ts : 1e5;
  const int npts = static_cast<int>(std::ceil(std::log10(f_hi / f_lo) * points_per_decade)) + 1;
  auto T = [&](double f) {
    return Response(cl.A, cl.B, cl.C, MatrixXd(), FrequencyVariable(f, Ts));
  };
  auto loop = [&](double f) { return LoopGain(P, K, FrequencyVariable(f, Ts)); };
  SweepPoint prev{f_lo, loop(f_lo), std::abs(T(f_lo))};
  auto track_peak = [&](const SweepPoint& pt) {
    const double sens = 1.0 / std::abs(1.0 + pt.loop);
    if (!(sens <= rep->sensitivity_peak)) {
      rep->sensitivity_peak = sens;
      rep->sensitivity_peak_frequency_hz = pt.f_hz;
    }
  };
  track_peak(prev);
  bool bw_found = false;
  const double bw_level = rep->dc_gain / std::sqrt(2.0);
  for (int i = 1; i < npts; ++i) {
    const double f = f_lo * std::pow(f_hi / f_lo, static_cast<double>(i) / (npts - 1));
    SweepPoint cur{f, loop(f), prev.tracking};
    UpdateGainMargin(prev, cur, rep);
    UpdatePhaseMargin(prev, cur, rep);
    track_peak(cur);
    if (!bw_found) {
      cur.tracking = std::abs(T(f));
      if (cur.tracking < bw_level && prev.tracking >= bw_level) {
        rep->bandwidth_hz = prev.f_hz + (bw_level - prev.tracking) /
                                            (cur.tracking - prev.tracking) * (f - prev.f_hz);
        bw_found = true;
      }
    }
    prev = cur;
  }
}

double Sensitivity(const PlantSs& P, const ControllerSs& K, double Ts, double f_hz) {
  return 1.0 / std::abs(1.0 + LoopGain(P, K, FrequencyVariable(f_hz, Ts)));
}

// The largest |S| over [band_lo, band_hi] on 200 log-spaced points (|S| is smooth there: the
// disturbance band lies far below the crossover, the ripple band's peak is broad).
double BandMaxSensitivity(const PlantSs& P, const ControllerSs& K, double Ts, double band_lo,
                          double band_hi) {
  constexpr int kBandPoints = 200;
  double m = 0.0;
  for (int i = 0; i < kBandPoints; ++i) {
    const double f = band_lo * std::pow(band_hi / band_lo, i / (kBandPoints - 1.0));
    m = std::max(m, Sensitivity(P, K, Ts, f));
  }
  return m;
}

// |S| = 1 / |1 + L| at 2 and 3 Hz and its largest value over [band_lo, band_hi].
void SensitivityFigures(const PlantSs& P, const ControllerSs& K, double Ts, double band_lo,
                        double band_hi, LoopReport* rep) {
  rep->sensitivity_2hz = Sensitivity(P, K, Ts, 2.0);
  rep->sensitivity_3hz = Sensitivity(P, K, Ts, 3.0);
  if (!(band_lo > 0.0 && band_hi >= band_lo)) return;
  rep->sensitivity_band_max = BandMaxSensitivity(P, K, Ts, band_lo, band_hi);
}

}  // namespace

LoopReport AnalyzeLoop(const StateSpaceModel& model, const config::GainSet& gains, bool sampled,
                       bool use_uie, int points_per_decade, double band_lo_hz, double band_hi_hz) {
  const double Ts = sampled ? gains.sample_time_s : 0.0;
  const PlantSs P = TruePlant(model, Ts);
  const ControllerSs K = ControllerStateSpace(gains, use_uie);
  const ClosedLoopSystem cl = Close(P, K, Ts);
  LoopReport rep;
  rep.closed_loop_poles = Eigen::EigenSolver<MatrixXd>(cl.A, false).eigenvalues();
  // Classical margins, bandwidth and phase lag are single-loop figures: MIMO loops get poles
  // (and the spectral radius) only.
  if (model.num_inputs() != 1 || model.num_outputs() != 1) return rep;
  TrackingFigures(cl, &rep);
  SweepMargins(P, K, cl, points_per_decade, &rep);
  SensitivityFigures(P, K, Ts, band_lo_hz, band_hi_hz, &rep);
  return rep;
}

double SampledSensitivityMax(const StateSpaceModel& model, const config::GainSet& discrete,
                             bool use_uie, double lo_hz, double hi_hz) {
  const double Ts = discrete.sample_time_s;
  VSDS_CHECK(Ts > 0.0 && lo_hz > 0.0 && hi_hz >= lo_hz,
             "SampledSensitivityMax needs a discrete gain set and a band");
  return BandMaxSensitivity(TruePlant(model, Ts), ControllerStateSpace(discrete, use_uie), Ts,
                            lo_hz, hi_hz);
}

namespace {

double SpectralRadius(const VectorXcd& poles) {
  double r = 0.0;
  for (Eigen::Index i = 0; i < poles.size(); ++i) r = std::max(r, std::abs(poles(i)));
  return r;
}

// Spectral radius of the sampled UIE-LQG loop designed at `rate_hz` (infinity when the design
// itself fails at that rate).
double SampledRadiusAt(const StateSpaceModel& model, const config::GainSet& cont,
                       const DofWeights& w, double rate_hz, const SynthesisOptions& o) {
  try {
    const config::GainSet d =
        DiscreteGains(model, cont, w, 1.0 / rate_hz, o.method, o.riccati, nullptr);
    const ClosedLoopSystem cl = SampledClosedLoop(model, d, true);
    return SpectralRadius(Eigen::EigenSolver<MatrixXd>(cl.A, false).eigenvalues());
  } catch (const ComputationError&) {
    return std::numeric_limits<double>::infinity();
  }
}

std::string LoopText(const LoopReport& r, const char* title, double Ts) {
  std::ostringstream s;
  s.precision(4);
  s << "    " << title << ":\n      poles";
  if (Ts > 0.0) s << " (z; as s = ln z / Ts in Hz)";
  s << ":";
  for (Eigen::Index i = 0; i < r.closed_loop_poles.size(); ++i) {
    const cd z = r.closed_loop_poles(i);
    if (z.imag() < 0.0) continue;  // print one of each conjugate pair
    s << " " << PoleText(z);
    if (Ts > 0.0 && std::abs(z) > 0.0) {
      const cd sp = std::log(z) / Ts / (2.0 * kPi);
      s << " [" << PoleText(sp) << " Hz]";
    } else if (Ts == 0.0) {
      s << " [" << FormatSignificant(std::abs(z) / (2.0 * kPi), 4) << " Hz]";
    }
  }
  s << "\n      gain margin " << FormatSignificant(r.gain_margin_db, 4) << " dB";
  if (std::isfinite(r.gain_margin_frequency_hz))
    s << " at " << FormatSignificant(r.gain_margin_frequency_hz, 4) << " Hz";
  s << ", phase margin " << FormatSignificant(r.phase_margin_deg, 4) << " deg";
  if (std::isfinite(r.crossover_frequency_hz))
    s << " at " << FormatSignificant(r.crossover_frequency_hz, 4) << " Hz";
  s << " (loop broken at the plant input)\n      tracking: DC gain "
    << FormatSignificant(r.dc_gain, 6) << ", bandwidth " << FormatSignificant(r.bandwidth_hz, 4)
    << " Hz, phase lag r->y " << FormatSignificant(r.phase_lag_2hz_deg, 4) << " deg at 2 Hz, "
    << FormatSignificant(r.phase_lag_3hz_deg, 4) << " deg at 3 Hz (negative: lead); |T| "
    << FormatSignificant(r.magnitude_2hz, 5) << " / " << FormatSignificant(r.magnitude_3hz, 5)
    << " at 2 / 3 Hz\n";
  s << "      disturbance rejection |S|: " << FormatSignificant(r.sensitivity_2hz, 4) << " / "
    << FormatSignificant(r.sensitivity_3hz, 4) << " at 2 / 3 Hz";
  if (std::isfinite(r.sensitivity_band_max)) {
    s << ", at most " << FormatSignificant(r.sensitivity_band_max, 4) << " over the design band";
  }
  s << "; peak " << FormatSignificant(r.sensitivity_peak, 4) << " at "
    << FormatSignificant(r.sensitivity_peak_frequency_hz, 4) << " Hz\n";
  return s.str();
}

std::string MatText(const MatrixXd& m) {
  std::ostringstream s;
  s.precision(6);
  s << "[";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (i) s << "; ";
    for (Eigen::Index j = 0; j < m.cols(); ++j) s << (j ? " " : "") << m(i, j);
  }
  s << "]";
  return s.str();
}

// The unstable poles (one of each conjugate pair) as " z=... (f Hz)".
std::string UnstablePolesText(const VectorXcd& poles, double Ts) {
  std::ostringstream msg;
  msg.precision(5);
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    if (std::abs(poles(i)) >= 1.0 && poles(i).imag() >= 0.0) {
      msg << " z=" << PoleText(poles(i)) << " ("
          << FormatSignificant(std::abs(std::log(poles(i)) / Ts) / (2 * kPi), 4) << " Hz)";
    }
  }
  return msg.str();
}

// The three fastest continuous closed-loop poles as " f Hz" each, fastest first.
std::string FastestPolesText(const VectorXcd& continuous_poles) {
  std::vector<double> fast;
  for (Eigen::Index i = 0; i < continuous_poles.size(); ++i) {
    fast.push_back(std::abs(continuous_poles(i)) / (2 * kPi));
  }
  std::sort(fast.rbegin(), fast.rend());
  std::string text;
  for (size_t i = 0; i < std::min<size_t>(3, fast.size()); ++i)
    text += " " + FormatSignificant(fast[i], 4) + " Hz";
  return text;
}

// Lowest stable rate above the requested one (doubling, then bisection), as the end of the
// unstable-loop message with the advice that follows from it.
std::string LowestStableRateAdvice(const StateSpaceModel& model, const config::GainSet& cont,
                                   const DofWeights& w, const SynthesisOptions& o) {
  double lo = o.rate_hz, hi = 0.0;
  for (double r = 2.0 * o.rate_hz; r <= o.max_search_rate_hz * (1 + 1e-12); r *= 2.0) {
    if (SampledRadiusAt(model, cont, w, r, o) < 1.0) {
      hi = r;
      break;
    }
    lo = r;
  }
  if (!(hi > 0.0)) {
    return "; no stable rate up to " + FormatSignificant(o.max_search_rate_hz, 4) +
           " Hz: lower the LQI/Kalman/UIE weights (slower closed-loop poles)";
  }
  for (int it = 0; it < 14; ++it) {
    const double mid = std::sqrt(lo * hi);
    if (SampledRadiusAt(model, cont, w, mid, o) < 1.0)
      hi = mid;
    else
      lo = mid;
  }
  char buf[160];
  std::snprintf(buf, sizeof(buf), "; lowest stable rate found: %.0f Hz (unstable at %.0f Hz)",
                std::ceil(hi), std::floor(lo));
  return std::string(buf) + "; raise rate_hz or lower the LQI/Kalman/UIE weights";
}

// ComputationError for an unstable sampled-data loop (UIE-LQG, or else its LQG part): the
// offending poles, the fast continuous poles behind them and what to change. No rate search for
// a plant with an input delay: a faster loop removes only the computation delay, not the plant's
// own (and the delay-augmented design grows by τ·rate states per doubling).
[[noreturn]] void ThrowUnstableSampledLoop(const DofSynthesisSummary& s,
                                           const StateSpaceModel& model, const DofWeights& w,
                                           const SynthesisOptions& o, double rho_lqg) {
  const bool lqg_unstable = s.spectral_radius < 1.0;
  std::ostringstream msg;
  msg.precision(5);
  msg << "synthesize: DOF '" << s.name << "': the sampled-data closed loop at " << o.rate_hz
      << " Hz (ZOH plant + one-sample delay"
      << (model.input_delay_s > 0.0
              ? " + input delay " + FormatSignificant(model.input_delay_s * 1e3, 4) + " ms"
              : "")
      << " + discrete " << (lqg_unstable ? "LQG" : "UIE-LQG")
      << " controller) is unstable: spectral radius "
      << (lqg_unstable ? rho_lqg : s.spectral_radius) << "; unstable poles:"
      << UnstablePolesText(
             lqg_unstable ? s.sampled_lqg_loop.closed_loop_poles : s.sampled_loop.closed_loop_poles,
             1.0 / o.rate_hz)
      << "; fastest continuous closed-loop poles:"
      << FastestPolesText(s.continuous_loop.closed_loop_poles);
  if (model.input_delay_s > 0.0) {
    msg << "; the plant's input delay of " << FormatSignificant(model.input_delay_s * 1e3, 4)
        << " ms limits the loop bandwidth whatever the rate: lower the UIE/LQI/Kalman weights "
           "(slower closed-loop poles)";
  } else {
    msg << LowestStableRateAdvice(model, s.continuous, w, o);
  }
  throw ComputationError(msg.str());
}

}  // namespace

DofSynthesisSummary SynthesizeDof(const std::string& name, const StateSpaceModel& model,
                                  const DofWeights& w, const SynthesisOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string err;
  if (!o.IsValid(&err)) throw InputError("synthesize: " + err);
  DofSynthesisSummary s;
  s.name = name;
  s.method = o.method;
  s.continuous = ContinuousGains(model, w, o.riccati, &s.riccati_reports);
  s.discrete = DiscreteGains(model, s.continuous, w, 1.0 / o.rate_hz, o.method, o.riccati,
                             &s.riccati_reports);
  s.continuous_loop = AnalyzeLoop(model, s.continuous, false, true, o.points_per_decade);
  const double* band = o.disturbance_band_hz;
  s.sampled_loop =
      AnalyzeLoop(model, s.discrete, true, true, o.points_per_decade, band[0], band[1]);
  s.sampled_lqg_loop =
      AnalyzeLoop(model, s.discrete, true, false, o.points_per_decade, band[0], band[1]);
  s.plant_input_delay_s = model.input_delay_s;
  s.spectral_radius = SpectralRadius(s.sampled_loop.closed_loop_poles);
  s.stability_margin = 1.0 - s.spectral_radius;
  s.decay_rate_per_s = -std::log(s.spectral_radius) * o.rate_hz;
  const double rho_lqg = SpectralRadius(s.sampled_lqg_loop.closed_loop_poles);
  if (!(s.spectral_radius < 1.0) || !(rho_lqg < 1.0)) {
    ThrowUnstableSampledLoop(s, model, w, o, rho_lqg);
  }
  s.solved = true;
  s.message = std::string("synthesized (") + ToString(o.method) + " at " +
              FormatSignificant(o.rate_hz, 6) + " Hz)";
  s.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::string DofSynthesisSummary::BriefReport() const {
  if (!solved) return name + ": " + message;
  std::ostringstream s;
  s.precision(4);
  s << name << ": " << message << ", sampled spectral radius " << spectral_radius << " (margin "
    << stability_margin << ", decay " << decay_rate_per_s << " 1/s), PM "
    << sampled_loop.phase_margin_deg << " deg, GM " << sampled_loop.gain_margin_db << " dB, lag "
    << sampled_loop.phase_lag_2hz_deg << "/" << sampled_loop.phase_lag_3hz_deg << " deg at 2/3 Hz";
  return s.str();
}

std::string DofSynthesisSummary::FullReport() const {
  if (!solved) return name + ": " + message + "\n";
  std::ostringstream s;
  s.precision(6);
  s << "  " << name << " (" << message << ", " << FormatSignificant(time_s * 1e3, 3) << " ms)\n";
  s << "    continuous gains: Kx=" << MatText(continuous.Kx) << " Kw=" << MatText(continuous.Kw)
    << " Kr=" << MatText(continuous.Kr)
    << "\n                      L=" << MatText(continuous.L.transpose())
    << "^T Kd=" << MatText(continuous.Kd) << " Gf=1/("
    << FormatSignificant(-1.0 / continuous.Af(0, 0), 6) << " s + 1)\n";
  s << "    discrete gains:   Kx=" << MatText(discrete.Kx) << " Kw=" << MatText(discrete.Kw)
    << " Kr=" << MatText(discrete.Kr)
    << "\n                      L=" << MatText(discrete.L.transpose())
    << "^T Kd=" << MatText(discrete.Kd) << " Af=" << MatText(discrete.Af)
    << " Bf=" << MatText(discrete.Bf) << "\n";
  if (integral_weight_scale != 1.0) {
    s << "    LQI integral weight x" << FormatSignificant(integral_weight_scale, 4)
      << " (the design's disturbance_rejection requirement)\n";
  }
  if (std::isfinite(sensitivity_ripple_max)) {
    s << "    UIE state weight x" << FormatSignificant(uie_weight_scale, 4)
      << " (the requirement's ripple band: |S| at most "
      << FormatSignificant(sensitivity_ripple_max, 4) << " there)\n";
  }
  for (const std::string& r : riccati_reports) s << "    " << r << "\n";
  s << LoopText(continuous_loop, "continuous loop (plant + continuous UIE-LQG, no delay)", 0.0);
  const std::string delay_text =
      plant_input_delay_s > 0.0
          ? " + model input delay " + FormatSignificant(plant_input_delay_s * 1e3, 4) + " ms"
          : "";
  s << LoopText(
      sampled_loop,
      ("sampled loop (ZOH plant + one-sample delay" + delay_text + " + discrete UIE-LQG)").c_str(),
      discrete.sample_time_s);
  s << "      spectral radius " << FormatSignificant(spectral_radius, 8) << ", margin 1-rho "
    << FormatSignificant(stability_margin, 4) << ", slowest decay "
    << FormatSignificant(decay_rate_per_s, 4) << " 1/s\n";
  s << LoopText(sampled_lqg_loop, "sampled loop, standard LQG (d_e = 0)", discrete.sample_time_s);
  return s.str();
}

}  // namespace vsds::synthesis
