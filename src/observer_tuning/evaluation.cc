#include "observer_tuning/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "common/error.h"
#include "common/text.h"

namespace vsds::observer_tuning {

using observer::FilteredDerivative;
using observer::LinearEso;
using observer::MesoParams;
using observer::VelocityObserver;

namespace {
constexpr double kRadToDeg = 180.0 / kPi;
// The DOF keys of the JSON figures, index 0 plunge, 1 pitch.
const char* const kDofNames[2] = {"plunge", "pitch"};
// Standstill: scoring starts after the initial half-count error has decayed (every observer
// compared here settles from a half-count step far faster than this).
constexpr double kStandstillWarmupS = 0.2;
// Frequency sines: 1 s warm-up (4 time constants of the slowest compared pole), then ≥ 4 periods.
constexpr double kSineWarmupS = 1.0;
constexpr double kSineDurationS = 3.0;
// Standstill position: an arbitrary count, plus half a count to sit on the quantization edge.
constexpr double kStandstillCount = 1234.5;
}  // namespace

bool EvaluationOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!std::isfinite(rate_hz) || rate_hz < 100 || rate_hz > 1e6) {
    return fail("rate_hz must be between 100 Hz and 1 MHz");
  }
  if (!encoder.IsValid(error)) return false;
  if (frequencies_hz.empty()) return fail("frequencies_hz must not be empty");
  for (double f : frequencies_hz) {
    if (!(f > 0) || f >= rate_hz / 4) return fail("each frequency must be in (0, rate_hz/4)");
  }
  if (!(sine_amplitude.minCoeff() > 0)) return fail("sine amplitudes must be > 0");
  if (!(standstill_jitter_counts >= 0)) return fail("standstill_jitter_counts must be >= 0");
  if (!(standstill_duration_s > 2 * kStandstillWarmupS)) {
    return fail("standstill_duration_s must exceed 0.4 s");
  }
  // The runtime loop's bound (runtime/loop.cc), so that every cutoff the loop runs can be tuned
  // for.
  if (!(velocity_gain_correction_hz >= 0) || !(velocity_gain_correction_hz <= rate_hz / 4)) {
    return fail("velocity_gain_correction_hz must be in [0, rate_hz / 4]");
  }
  return true;
}

CorrectedVelocity::CorrectedVelocity(VelocityObserver& inner, double cutoff_hz, double rate_hz)
    : inner_(inner), cutoff_hz_(cutoff_hz), rate_hz_(rate_hz) {
  for (VelocityGainCorrection& c : correction_) c.Configure(cutoff_hz_, rate_hz_);
}

void CorrectedVelocity::Reset(const Eigen::Vector2d& q_first_measurement) noexcept {
  inner_.Reset(q_first_measurement);
  for (VelocityGainCorrection& c : correction_) c.Configure(cutoff_hz_, rate_hz_);
  velocity_ = inner_.velocity();
}

void CorrectedVelocity::Step(const Eigen::Vector2d& q_measured) noexcept {
  inner_.Step(q_measured);
  const Eigen::Vector2d q = inner_.position(), v = inner_.velocity();
  for (int i = 0; i < 2; ++i) velocity_[i] = correction_[i].Correct(q[i], v[i]);
}

void ScoreMotion(VelocityObserver& obs, const PreparedMotion& m, DofErrors out[2]) {
  const int n = m.motion.samples();
  double se_v[2] = {0, 0}, peak[2] = {0, 0}, s_v[2] = {0, 0}, se_q[2] = {0, 0};
  obs.Reset(m.measured.col(0));
  for (int j = 0; j < n; ++j) {
    obs.Step(m.measured.col(j));
    if (j < m.first_scored_sample) continue;
    const Eigen::Vector2d ev = obs.velocity() - m.motion.v.col(j);
    const Eigen::Vector2d eq = obs.position() - m.motion.q.col(j);
    for (int d = 0; d < 2; ++d) {
      se_v[d] += ev[d] * ev[d];
      peak[d] = std::max(peak[d], std::abs(ev[d]));
      s_v[d] += m.motion.v(d, j) * m.motion.v(d, j);
      se_q[d] += eq[d] * eq[d];
    }
  }
  const double count = std::max(1, n - m.first_scored_sample);
  for (int d = 0; d < 2; ++d) {
    out[d].rms_velocity_error = std::sqrt(se_v[d] / count);
    out[d].peak_velocity_error = peak[d];
    out[d].rms_true_velocity = std::sqrt(s_v[d] / count);
    out[d].rms_position_error = std::sqrt(se_q[d] / count);
  }
}

DofErrors ScoreDof(VelocityObserver& obs, const PreparedMotion& m, int dof) {
  DofErrors e[2];
  ScoreMotion(obs, m, e);
  return e[dof];
}

std::complex<double> FitPhasor(const Eigen::VectorXd& x, double f_hz, double rate_hz,
                               int first_sample) {
  const int n = static_cast<int>(x.size());
  const double period = rate_hz / f_hz;
  const int periods = static_cast<int>(std::floor((n - first_sample) / period));
  VSDS_CHECK(periods >= 1, "FitPhasor: record shorter than one period");
  const int start = n - static_cast<int>(std::lround(periods * period));
  const double w = 2 * kPi * f_hz;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (int j = start; j < n; ++j) {
    const double t = j / rate_hz;
    const Eigen::Vector3d row(std::cos(w * t), std::sin(w * t), 1.0);
    ata += row * row.transpose();
    atb += row * x[j];
  }
  const Eigen::Vector3d c = ata.ldlt().solve(atb);
  // a cos ωt + b sin ωt = Re((a − j b) e^{jωt})
  return {c[0], -c[1]};
}

namespace {
// The linearized discrete MESO's state [q̂, v̂, ẑ3] per unit measurement phasor at f, with the
// timing convention above: z_k = Φ (z_{k−1} − e1 y_{k−1}) + γ R (y_k − y_{k−1}) + e1 y_k
// (meso.h), so Z = (zI − Φ)⁻¹ (z e1 − Φ e1 + γ R (z − 1)) Y.
Eigen::Vector3cd MesoStateResponse(const MesoParams& p, double rate_hz, double f_hz) {
  using C = std::complex<double>;
  const Eigen::Matrix3cd phi = observer::ExactTransition(p, 1.0, rate_hz).cast<C>();
  const Eigen::Vector3cd gamma = observer::ExactSlopeInput(p, 1.0, rate_hz).cast<C>();
  const Eigen::Vector3cd e1(1.0, 0.0, 0.0);
  const C z = std::polar(1.0, 2 * kPi * f_hz / rate_hz);
  const Eigen::Vector3cd rhs = z * e1 - phi * e1 + gamma * (rate_hz * (z - 1.0));
  return (z * Eigen::Matrix3cd::Identity() - phi).partialPivLu().solve(rhs);
}
}  // namespace

std::complex<double> MesoVelocityResponse(const MesoParams& p, double rate_hz, double f_hz) {
  return MesoStateResponse(p, rate_hz, f_hz)[1] / std::complex<double>(0.0, 2 * kPi * f_hz);
}

std::complex<double> CorrectedMesoVelocityResponse(const MesoParams& p, double rate_hz, double f_hz,
                                                   double cutoff_hz) {
  using C = std::complex<double>;
  if (!(cutoff_hz > 0)) return MesoVelocityResponse(p, rate_hz, f_hz);
  const Eigen::Vector3cd x = MesoStateResponse(p, rate_hz, f_hz);
  const C zinv = std::polar(1.0, -2 * kPi * f_hz / rate_hz);
  const BiquadCoefficients c = ButterworthLowPass(cutoff_hz, rate_hz);
  const C lp = (c.b0 + c.b1 * zinv + c.b2 * zinv * zinv) / (1.0 + c.a1 * zinv + c.a2 * zinv * zinv);
  const C gain_error_term = x[0] * (1.0 - zinv) * rate_hz - x[1] * (1.0 + zinv) * 0.5;
  return (x[1] + lp * gain_error_term) / C(0.0, 2 * kPi * f_hz);
}

std::complex<double> FilteredDerivativeResponse(double tau_s, double rate_hz, double f_hz) {
  const double a = std::exp(-1.0 / (tau_s * rate_hz));
  const double w = 2 * kPi * f_hz;
  const std::complex<double> zinv = std::polar(1.0, -w / rate_hz);
  return (1.0 - a) * rate_hz * (1.0 - zinv) / (1.0 - a * zinv) / std::complex<double>(0.0, w);
}

EvaluationSet::EvaluationSet(const EvaluationOptions& options) : options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("observer evaluation: " + why);
  uint64_t k = 0;
  for (const TestMotion& m : BuiltinMotions(options.rate_hz)) {
    motions_.push_back(Prepare(m, options.seed + 1000 * (++k), 0.0));
  }
  for (double f : options.frequencies_hz) {
    sines_.push_back(Prepare(
        SineMotion(f, options.sine_amplitude, kSineDurationS, kSineWarmupS, options.rate_hz),
        options.seed + 1000 * (++k), 0.0));
  }
  const Eigen::Vector2d res = options.encoder.resolution();
  TestMotion still;
  still.name = "standstill";
  still.description = "at rest on a count edge";
  still.rate_hz = options.rate_hz;
  still.warmup_s = kStandstillWarmupS;
  const int n = static_cast<int>(std::lround(options.standstill_duration_s * options.rate_hz));
  still.q = (res * kStandstillCount).replicate(1, n);
  still.v.setZero(2, n);
  standstill_ = Prepare(still, options.seed + 1000 * (++k), options.standstill_jitter_counts);
}

PreparedMotion EvaluationSet::Prepare(const TestMotion& m, uint64_t seed,
                                      double extra_noise_counts) const {
  PreparedMotion p;
  p.motion = m;
  EncoderModel enc(options_.encoder, seed);
  p.measured.resize(2, m.samples());
  for (int j = 0; j < m.samples(); ++j)
    p.measured.col(j) = enc.Measure(m.q.col(j), extra_noise_counts);
  p.first_scored_sample =
      std::min(m.samples() - 1, static_cast<int>(std::lround(m.warmup_s * m.rate_hz)));
  return p;
}

void EvaluationSet::AddMotion(const TestMotion& m) {
  if (std::abs(m.rate_hz - options_.rate_hz) > 1e-9 * options_.rate_hz) {
    throw InputError("motion '" + m.name + "' is sampled at " + std::to_string(m.rate_hz) +
                     " Hz, not the loop rate " + std::to_string(options_.rate_hz) + " Hz");
  }
  motions_.push_back(Prepare(m, options_.seed + 7777 * (motions_.size() + 1), 0.0));
}

// The velocity the loop uses: bit for bit the observer's own when the correction is off.
CorrectedVelocity EvaluationSet::LoopVelocity(VelocityObserver& observer) const {
  return CorrectedVelocity(observer, options_.velocity_gain_correction_hz, options_.rate_hz);
}

std::vector<double> EvaluationSet::TuningErrors(VelocityObserver& observer) const {
  CorrectedVelocity obs = LoopVelocity(observer);
  std::vector<double> errors;
  for (const PreparedMotion& m : motions_) {
    if (!m.motion.tuning) continue;
    DofErrors e[2];
    ScoreMotion(obs, m, e);
    for (int d = 0; d < 2; ++d) errors.push_back(e[d].relative_rms_percent());
  }
  return errors;
}

double EvaluationSet::TuningObjective(VelocityObserver& obs) const {
  const std::vector<double> e = TuningErrors(obs);
  double sum = 0;
  for (double x : e) sum += x;
  return e.empty() ? NAN : sum / e.size();
}

Eigen::Vector2d EvaluationSet::StandstillNoiseCountsPerS(VelocityObserver& observer) const {
  CorrectedVelocity obs = LoopVelocity(observer);
  DofErrors e[2];
  ScoreMotion(obs, standstill_, e);
  const Eigen::Vector2d res = options_.encoder.resolution();
  return Eigen::Vector2d(e[0].rms_velocity_error / res[0], e[1].rms_velocity_error / res[1]);
}

ObserverScore EvaluationSet::Score(VelocityObserver& observer, const std::string& name,
                                   const std::string& description) const {
  CorrectedVelocity obs = LoopVelocity(observer);
  ObserverScore s;
  s.observer = name;
  s.description = description;
  double sum_t = 0, sum_v = 0;
  int n_t = 0, n_v = 0;
  for (const PreparedMotion& m : motions_) {
    MotionScore ms;
    ms.motion = m.motion.name;
    ms.tuning = m.motion.tuning;
    ScoreMotion(obs, m, ms.dof);
    for (int d = 0; d < 2; ++d) {
      (ms.tuning ? sum_t : sum_v) += ms.dof[d].relative_rms_percent();
      ++(ms.tuning ? n_t : n_v);
    }
    s.motions.push_back(ms);
  }
  s.tuning_objective = n_t ? sum_t / n_t : NAN;
  s.validation_objective = n_v ? sum_v / n_v : NAN;
  s.max_phase_lag_deg = -INFINITY;
  for (const PreparedMotion& m : sines_) {
    FrequencyScore fs;
    const double f = options_.frequencies_hz[s.frequencies.size()];
    fs.frequency_hz = f;
    Eigen::Matrix2Xd est(2, m.motion.samples());
    obs.Reset(m.measured.col(0));
    for (int j = 0; j < m.motion.samples(); ++j) {
      obs.Step(m.measured.col(j));
      est.col(j) = obs.velocity();
    }
    for (int d = 0; d < 2; ++d) {
      const std::complex<double> truth =
          FitPhasor(m.motion.v.row(d).transpose(), f, options_.rate_hz, m.first_scored_sample);
      const std::complex<double> e =
          FitPhasor(est.row(d).transpose(), f, options_.rate_hz, m.first_scored_sample);
      const std::complex<double> g = e / truth;
      fs.phase_lag_deg[d] = -std::arg(g) * kRadToDeg;
      fs.gain_error_percent[d] = 100.0 * (std::abs(g) - 1.0);
      s.max_phase_lag_deg = std::max(s.max_phase_lag_deg, fs.phase_lag_deg[d]);
    }
    s.frequencies.push_back(fs);
  }
  DofErrors e[2];
  ScoreMotion(obs, standstill_, e);
  const Eigen::Vector2d res = options_.encoder.resolution();
  for (int d = 0; d < 2; ++d) {
    double sum_q = 0;
    for (const MotionScore& ms : s.motions) sum_q += ms.dof[d].rms_position_error;
    s.mean_position_error_counts[d] = sum_q / std::max<size_t>(1, s.motions.size()) / res[d];
    s.standstill_noise[d] = e[d].rms_velocity_error;
    s.standstill_noise_counts_per_s[d] = e[d].rms_velocity_error / res[d];
  }
  return s;
}

namespace {
// Minimizes f over [lo, hi] (log10 of the parameter): scan then golden section.
BestBaseline MinimizeLog10(const std::function<double(double)>& f, double lo, double hi) {
  constexpr int kScanPoints = 13;
  // Golden-section tolerance in decades: 0.2 % in the parameter, far below what changes a score.
  constexpr double kToleranceDecades = 1e-3;
  int best = 0;
  double fbest = INFINITY;
  for (int i = 0; i < kScanPoints; ++i) {
    const double x = lo + (hi - lo) * i / (kScanPoints - 1);
    const double v = f(x);
    if (v < fbest) fbest = v, best = i;
  }
  const double step = (hi - lo) / (kScanPoints - 1);
  double a = std::max(lo, lo + step * (best - 1)), b = std::min(hi, lo + step * (best + 1));
  const double g = (std::sqrt(5.0) - 1) / 2;
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  while (b - a > kToleranceDecades) {
    if (fc < fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
  }
  const double x = fc < fd ? c : d;
  const double fx = std::min(fc, fd);
  if (fbest < fx) return {std::pow(10.0, lo + step * best), fbest};
  return {std::pow(10.0, x), fx};
}
}  // namespace

BestBaseline BestFilteredDerivative(const EvaluationSet& set) {
  const double rate = set.options().rate_hz;
  // τ from one sample period to 100 ms (beyond that the lag at 2-3 Hz exceeds 50°).
  return MinimizeLog10(
      [&](double x) {
        FilteredDerivative fd(std::pow(10.0, x), rate);
        return set.TuningObjective(fd);
      },
      std::log10(1.0 / rate), -1.0);
}

BestBaseline BestLinearEso(const EvaluationSet& set) {
  const double rate = set.options().rate_hz;
  // ω from 10 rad/s to a fifth of the rate (rad/s): beyond, the poles approach the sample rate.
  return MinimizeLog10(
      [&](double x) {
        LinearEso eso(std::pow(10.0, x), rate);
        return set.TuningObjective(eso);
      },
      1.0, std::log10(2 * kPi * rate / 5.0));
}

namespace {
std::string Pair(const char* f, double a, double b) {
  return FormatNumber(f, a) + " / " + FormatNumber(f, b);
}
std::string Describe(const MesoParams& p) {
  char b[128];
  std::snprintf(b, sizeof b, "p1=%.5g p2=%.5g p3=%.5g", p.p1, p.p2, p.p3);
  return b;
}
}  // namespace

Comparison CompareWithBaselines(const MesoParams& candidate, const EvaluationSet& set) {
  const double rate = set.options().rate_hz;
  Comparison c;
  observer::DiscreteMeso meso(candidate, rate);
  c.observers.push_back(set.Score(meso, "MESO", Describe(candidate)));
  observer::DiscreteMeso hand(HandTunedMesoGains(), rate);
  c.observers.push_back(
      set.Score(hand, "MESO hand-tuned", Describe(HandTunedMesoGains()) + " (source)"));
  const BestBaseline fd = BestFilteredDerivative(set);
  FilteredDerivative fdo(fd.parameter, rate);
  c.observers.push_back(
      set.Score(fdo, "filtered deriv.",
                FormatNumber("tau=%.4g ms", 1e3 * fd.parameter) + " (best on tuning motions)"));
  const BestBaseline le = BestLinearEso(set);
  LinearEso leo(le.parameter, rate);
  c.observers.push_back(
      set.Score(leo, "linear ESO",
                FormatNumber("omega=%.4g rad/s", le.parameter) + " (best on tuning motions)"));
  return c;
}

std::string Comparison::Table() const {
  std::ostringstream o;
  constexpr int kLabel = 26, kCell = 22;
  auto row = [&](const std::string& label,
                 const std::function<std::string(const ObserverScore&)>& cell) {
    std::string line = label;
    line.resize(kLabel, ' ');
    for (const ObserverScore& s : observers) {
      std::string c = cell(s);
      if (static_cast<int>(c.size()) < kCell) c.insert(0, kCell - c.size(), ' ');
      line += c;
    }
    o << line << "\n";
  };
  for (size_t i = 0; i < observers.size(); ++i) {
    o << "[" << i + 1 << "] " << observers[i].observer << ": " << observers[i].description << "\n";
  }
  o << "\n";
  row("values: plunge / pitch", [](const ObserverScore& s) { return "[" + s.observer + "]"; });
  o << "RMS velocity error, % of RMS true velocity (* = tuning motion)\n";
  if (!observers.empty()) {
    for (size_t m = 0; m < observers[0].motions.size(); ++m) {
      const MotionScore& ms0 = observers[0].motions[m];
      row("  " + ms0.motion + (ms0.tuning ? "*" : ""), [&](const ObserverScore& s) {
        return Pair("%.2f", s.motions[m].dof[0].relative_rms_percent(),
                    s.motions[m].dof[1].relative_rms_percent());
      });
    }
  }
  row("  mean, validation",
      [](const ObserverScore& s) { return FormatNumber("%.3f", s.validation_objective); });
  row("  mean, tuning*",
      [](const ObserverScore& s) { return FormatNumber("%.3f", s.tuning_objective); });
  o << "RMS / peak velocity error on validation motions, mm/s / mrad/s\n";
  if (!observers.empty()) {
    for (size_t m = 0; m < observers[0].motions.size(); ++m) {
      if (observers[0].motions[m].tuning) continue;
      row("  " + observers[0].motions[m].motion + " RMS", [&](const ObserverScore& s) {
        return Pair("%.3g", 1e3 * s.motions[m].dof[0].rms_velocity_error,
                    1e3 * s.motions[m].dof[1].rms_velocity_error);
      });
      row("  " + observers[0].motions[m].motion + " peak", [&](const ObserverScore& s) {
        return Pair("%.3g", 1e3 * s.motions[m].dof[0].peak_velocity_error,
                    1e3 * s.motions[m].dof[1].peak_velocity_error);
      });
    }
  }
  if (!observers.empty()) {
    for (size_t f = 0; f < observers[0].frequencies.size(); ++f) {
      const double hz = observers[0].frequencies[f].frequency_hz;
      row("phase lag " + FormatNumber("%g", hz) + " Hz, deg", [&](const ObserverScore& s) {
        return Pair("%.3f", s.frequencies[f].phase_lag_deg[0], s.frequencies[f].phase_lag_deg[1]);
      });
      row("gain error " + FormatNumber("%g", hz) + " Hz, %", [&](const ObserverScore& s) {
        return Pair("%.3f", s.frequencies[f].gain_error_percent[0],
                    s.frequencies[f].gain_error_percent[1]);
      });
    }
  }
  row("standstill, counts/s", [](const ObserverScore& s) {
    return Pair("%.1f", s.standstill_noise_counts_per_s[0], s.standstill_noise_counts_per_s[1]);
  });
  row("standstill, mm/s, mrad/s", [](const ObserverScore& s) {
    return Pair("%.3g", 1e3 * s.standstill_noise[0], 1e3 * s.standstill_noise[1]);
  });
  row("position RMS, counts", [](const ObserverScore& s) {
    return Pair("%.3f", s.mean_position_error_counts[0], s.mean_position_error_counts[1]);
  });
  return o.str();
}

Json ScoreToJson(const ObserverScore& s) {
  Json j;
  j["observer"] = s.observer;
  j["description"] = s.description;
  j["tuning_objective_percent"] = s.tuning_objective;
  j["validation_objective_percent"] = s.validation_objective;
  j["max_phase_lag_deg"] = s.max_phase_lag_deg;
  Json motions = Json::array();
  for (const MotionScore& m : s.motions) {
    Json jm;
    jm["motion"] = m.motion;
    jm["tuning"] = m.tuning;
    for (int d = 0; d < 2; ++d) {
      jm[kDofNames[d]] = {{"rms_velocity_error", m.dof[d].rms_velocity_error},
                          {"peak_velocity_error", m.dof[d].peak_velocity_error},
                          {"rms_true_velocity", m.dof[d].rms_true_velocity},
                          {"relative_rms_percent", m.dof[d].relative_rms_percent()},
                          {"rms_position_error", m.dof[d].rms_position_error}};
    }
    motions.push_back(jm);
  }
  j["motions"] = motions;
  Json freq = Json::array();
  for (const FrequencyScore& f : s.frequencies) {
    Json jf;
    jf["frequency_hz"] = f.frequency_hz;
    for (int d = 0; d < 2; ++d) {
      jf[kDofNames[d]] = {{"phase_lag_deg", f.phase_lag_deg[d]},
                          {"gain_error_percent", f.gain_error_percent[d]}};
    }
    freq.push_back(jf);
  }
  j["frequencies"] = freq;
  j["mean_position_error_counts"] = {{"plunge", s.mean_position_error_counts[0]},
                                     {"pitch", s.mean_position_error_counts[1]}};
  for (int d = 0; d < 2; ++d) {
    j["standstill"][kDofNames[d]] = {{"rms_velocity", s.standstill_noise[d]},
                                     {"rms_counts_per_s", s.standstill_noise_counts_per_s[d]}};
  }
  return j;
}

namespace {

MotionScore MotionScoreFromJson(const JsonReader& r) {
  MotionScore m;
  m.motion = r.GetString("motion");
  m.tuning = r.GetBool("tuning");
  for (int d = 0; d < 2; ++d) {
    const JsonReader e = r.Child(kDofNames[d]);
    m.dof[d] = {e.GetDoubleOrNan("rms_velocity_error"), e.GetDoubleOrNan("peak_velocity_error"),
                e.GetDoubleOrNan("rms_true_velocity"), e.GetDoubleOrNan("rms_position_error")};
  }
  return m;
}

FrequencyScore FrequencyScoreFromJson(const JsonReader& r) {
  FrequencyScore f;
  f.frequency_hz = r.GetDoubleOrNan("frequency_hz");
  for (int d = 0; d < 2; ++d) {
    const JsonReader e = r.Child(kDofNames[d]);
    f.phase_lag_deg[d] = e.GetDoubleOrNan("phase_lag_deg");
    f.gain_error_percent[d] = e.GetDoubleOrNan("gain_error_percent");
  }
  return f;
}

}  // namespace

ObserverScore ScoreFromJson(const JsonReader& r) {
  ObserverScore s;
  s.observer = r.GetString("observer");
  s.description = r.GetString("description");
  s.tuning_objective = r.GetDoubleOrNan("tuning_objective_percent");
  s.validation_objective = r.GetDoubleOrNan("validation_objective_percent");
  s.max_phase_lag_deg = r.GetDoubleOrNan("max_phase_lag_deg");
  for (const JsonReader& m : r.GetObjects("motions")) s.motions.push_back(MotionScoreFromJson(m));
  for (const JsonReader& f : r.GetObjects("frequencies")) {
    s.frequencies.push_back(FrequencyScoreFromJson(f));
  }
  const JsonReader position = r.Child("mean_position_error_counts");
  const JsonReader standstill = r.Child("standstill");
  for (int d = 0; d < 2; ++d) {
    s.mean_position_error_counts[d] = position.GetDoubleOrNan(kDofNames[d]);
    const JsonReader e = standstill.Child(kDofNames[d]);
    s.standstill_noise[d] = e.GetDoubleOrNan("rms_velocity");
    s.standstill_noise_counts_per_s[d] = e.GetDoubleOrNan("rms_counts_per_s");
  }
  return s;
}

Comparison ComparisonFromJson(const JsonReader& r, const std::string& key) {
  Comparison c;
  for (const JsonReader& s : r.GetObjects(key)) c.observers.push_back(ScoreFromJson(s));
  return c;
}

Json Comparison::ToJson() const {
  Json j = Json::array();
  for (const ObserverScore& s : observers) j.push_back(ScoreToJson(s));
  return j;
}

}  // namespace vsds::observer_tuning
