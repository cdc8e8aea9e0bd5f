#include "identify/validation.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <sstream>
#include <unsupported/Eigen/FFT>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/text.h"

namespace vsds::identify {

namespace {

// Normalized correlation Σ_k a[k] b[k−lag] / sqrt(Σa² Σb²) (lag may be negative).
double Correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int lag, double norm) {
  const Eigen::Index N = a.size();
  double s = 0;
  if (lag >= 0) {
    s = a.segment(lag, N - lag).dot(b.head(N - lag));
  } else {
    s = a.head(N + lag).dot(b.segment(-lag, N + lag));
  }
  return s / norm;
}

// Adds the correlation r at `lag` to the test (after its band is set).
void Record(int lag, double r, CorrelationTest* t) {
  ++t->lags_tested;
  t->lags.push_back(lag);
  t->values.push_back(r);
  if (std::abs(r) > t->worst) {
    t->worst = std::abs(r);
    t->worst_lag = lag;
  }
  if (std::abs(r) > t->band) ++t->lags_outside;
}

}  // namespace

CorrelationTest ResidualWhitenessTest(const Eigen::VectorXd& e, int max_lag) {
  CorrelationTest t;
  t.name = "residual autocorrelation";
  const Eigen::Index N = e.size();
  max_lag = static_cast<int>(std::min<Eigen::Index>(max_lag, N / 4));
  t.max_lag = max_lag;
  t.band = kNormalQuantile99 / std::sqrt(static_cast<double>(N));
  const Eigen::VectorXd ec = e.array() - e.mean();
  const double norm = ec.squaredNorm();
  if (!(norm > 0) || max_lag < 1) return t;
  for (int lag = 1; lag <= max_lag; ++lag) {
    Record(lag, Correlation(ec, ec, lag, norm), &t);
  }
  t.pass = t.lags_outside == 0;
  return t;
}

CorrelationTest InputResidualTest(const Eigen::VectorXd& u, const Eigen::VectorXd& e, int max_lag) {
  CorrelationTest t;
  t.name = "input-residual cross-correlation";
  const Eigen::Index N = e.size();
  max_lag = static_cast<int>(std::min<Eigen::Index>(max_lag, N / 4));
  t.max_lag = max_lag;
  const Eigen::VectorXd ec = e.array() - e.mean(), uc = u.array() - u.mean();
  const double ne = ec.squaredNorm(), nu = uc.squaredNorm();
  if (!(ne > 0) || !(nu > 0) || max_lag < 1) return t;
  // Var of the normalized cross-correlation of independent series: (1/N) Σ_k ρ_e(k) ρ_u(k).
  double p = 1.0;
  for (int k = 1; k <= max_lag; ++k) {
    p += 2.0 * Correlation(ec, ec, k, ne) * Correlation(uc, uc, k, nu);
  }
  p = std::max(p, 1e-3);
  t.band = kNormalQuantile99 * std::sqrt(p / static_cast<double>(N));
  const double norm = std::sqrt(ne * nu);
  for (int lag = -max_lag; lag <= max_lag; ++lag) {
    Record(lag, Correlation(ec, uc, lag, norm), &t);
  }
  t.pass = t.lags_outside == 0;
  return t;
}

std::vector<double> PoleFrequenciesHz(const StateSpaceModel& model) {
  const Eigen::VectorXcd p = Poles(model);
  std::vector<double> f;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    if (model.time_domain == TimeDomain::kContinuous) {
      f.push_back(std::abs(p[i]) / (2 * M_PI));
    } else {
      const std::complex<double> z = std::abs(p[i]) > 0 ? p[i] : std::complex<double>(1e-300);
      f.push_back(std::abs(std::log(z)) / (2 * M_PI * model.sample_time_s));
    }
  }
  return f;
}

double SlowestDecaySeconds(const StateSpaceModel& model) {
  const Eigen::VectorXcd p = Poles(model);
  double slowest = 0.0;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double rate = model.time_domain == TimeDomain::kContinuous
                            ? -p[i].real()
                            : -std::log(std::max(std::abs(p[i]), 1e-300)) / model.sample_time_s;
    const double tau = rate > 0 ? 1.0 / rate : std::numeric_limits<double>::infinity();
    slowest = std::max(slowest, tau);
  }
  return slowest;
}

std::string SlowPoleWarning(const StateSpaceModel& model, double record_s, bool stable_structure) {
  char buf[512];
  if (!stable_structure) {
    const Eigen::VectorXcd p = Poles(model);
    double growth = 0;  // per second, of the fastest-growing mode
    for (Eigen::Index i = 0; i < p.size(); ++i) {
      growth = std::max(growth, model.time_domain == TimeDomain::kContinuous
                                    ? p[i].real()
                                    : std::log(std::abs(p[i])) / model.sample_time_s);
    }
    if (!(growth > 0)) return "";
    std::snprintf(buf, sizeof buf,
                  "the model is unstable (a mode grows by e every %.3g s, %.3g times over the "
                  "longest estimation record): right for an open-loop unstable plant, but its "
                  "simulations diverge and it needs a stabilizing loop",
                  1.0 / growth, std::exp(growth * record_s));
    return buf;
  }
  const double tau = SlowestDecaySeconds(model);
  if (!(tau > kSlowPoleRecordMultiple * record_s)) return "";
  std::snprintf(
      buf, sizeof buf,
      "a pole decays with time constant %.3g s, %s times the longest estimation record "
      "(%.3g s): these data cannot tell it from an integrating or unstable mode. The model "
      "structure is stable, so an integrating or unstable plant comes out as its best "
      "stable approximation (discrete SISO models: --allow-unstable fits it as it is)",
      tau, FormatNumber("%.0f", tau / record_s).c_str(), record_s);
  return buf;
}

namespace {

struct Spectra {
  int nfft = 0, segs = 0;
  std::vector<double> puu, pyy;
  std::vector<std::complex<double>> pyu;
  int lo_bin = 1, hi_bin = 1;
};

// Segment length: the largest power of two giving at least `min_segments` half-overlapping
// segments of an N-sample record, at least 32 samples, at most 2^15 (resolution beyond what a
// low-order model needs), never more than N.
int WelchSegment(Eigen::Index N, int min_segments) {
  int nfft = 32;
  while (nfft * 2 <= 32768 && (N - 2 * nfft) / nfft + 1 >= min_segments) nfft *= 2;
  return static_cast<int>(std::min<Eigen::Index>(nfft, N));
}

// Welch spectra with segments of `nfft` samples (0: WelchSegment(N, 8); the variance of the
// estimate falls as 1/segments, and 8 keeps the H1 estimate's relative error near 10 % at
// coherence 0.9).
Spectra Welch(const Eigen::VectorXd& u, const Eigen::VectorXd& y, int nfft = 0) {
  Spectra sp;
  const Eigen::Index N = u.size();
  if (nfft <= 0) nfft = WelchSegment(N, 8);
  nfft = static_cast<int>(std::min<Eigen::Index>(nfft, N));
  const int hop = nfft / 2;
  const int segs = static_cast<int>((N - nfft) / hop + 1);
  sp.nfft = nfft;
  sp.segs = segs;
  std::vector<double> win(nfft);
  for (int k = 0; k < nfft; ++k) win[k] = 0.5 - 0.5 * std::cos(2 * M_PI * k / nfft);
  const int bins = nfft / 2 + 1;
  std::vector<double> puu(bins, 0.0), pyy(bins, 0.0);
  std::vector<std::complex<double>> pyu(bins, 0.0);
  Eigen::FFT<double> fft;
  std::vector<double> su(nfft), sy(nfft);
  std::vector<std::complex<double>> fu, fy;
  const double um = u.mean(), ym = y.mean();
  for (int j = 0; j < segs; ++j) {
    for (int k = 0; k < nfft; ++k) {
      su[k] = (u[j * hop + k] - um) * win[k];
      sy[k] = (y[j * hop + k] - ym) * win[k];
    }
    fft.fwd(fu, su);
    // The input's own spectrum (InputExcitedBand, CompareExcitation): one transform.
    if (&u == &y) {
      fy = fu;
    } else {
      fft.fwd(fy, sy);
    }
    for (int b = 0; b < bins; ++b) {
      puu[b] += std::norm(fu[b]);
      pyy[b] += std::norm(fy[b]);
      pyu[b] += fy[b] * std::conj(fu[b]);
    }
  }
  // Excited band from the cumulative input spectrum (bins 1.., DC removed).
  double total = 0;
  for (int b = 1; b < bins; ++b) total += puu[b];
  int lo_bin = 1, hi_bin = bins - 1;
  double cum = 0;
  bool lo_set = false;
  for (int b = 1; b < bins; ++b) {
    cum += puu[b];
    if (!lo_set && cum >= 0.005 * total) {
      lo_bin = b;
      lo_set = true;
    }
    if (cum >= 0.995 * total) {
      hi_bin = b;
      break;
    }
  }
  sp.lo_bin = lo_bin;
  sp.hi_bin = hi_bin;
  sp.puu = std::move(puu);
  sp.pyy = std::move(pyy);
  sp.pyu = std::move(pyu);
  return sp;
}

}  // namespace

void InputExcitedBand(const Eigen::VectorXd& u, double ts, double* low_hz, double* high_hz) {
  const Spectra sp = Welch(u, u);
  const double df = 1.0 / (sp.nfft * ts);
  *low_hz = sp.lo_bin * df;
  *high_hz = sp.hi_bin * df;
}

FrequencyComparison CompareFrequencyResponse(const Eigen::VectorXd& u, const Eigen::VectorXd& y,
                                             double ts, const StateSpaceModel& model,
                                             int num_points) {
  FrequencyComparison fc;
  const Spectra sp = Welch(u, y);
  fc.segment_samples = sp.nfft;
  fc.segments = sp.segs;
  const int bins = sp.nfft / 2 + 1;
  const double df = 1.0 / (sp.nfft * ts);
  const auto& puu = sp.puu;
  const auto& pyy = sp.pyy;
  const auto& pyu = sp.pyu;
  fc.excited_low_hz = sp.lo_bin * df;
  fc.excited_high_hz = sp.hi_bin * df;
  // The delay-augmented discrete model carries the input delay's phase exactly.
  const StateSpaceModel md = DelayAugmentedDiscrete(model, ts);
  const Eigen::Index n = md.A.rows();
  std::vector<double> rel_errors;
  int last_bin = -1;
  num_points = std::max(num_points, 2);
  for (int i = 0; i < num_points; ++i) {
    const double f = fc.excited_low_hz *
                     std::pow(fc.excited_high_hz / fc.excited_low_hz, double(i) / (num_points - 1));
    const int b = std::clamp(static_cast<int>(std::lround(f / df)), 1, bins - 1);
    if (b == last_bin) continue;
    last_bin = b;
    FrequencyPoint pt;
    pt.frequency_hz = b * df;
    const std::complex<double> g = puu[b] > 0 ? pyu[b] / puu[b] : 0.0;
    pt.empirical_magnitude = std::abs(g);
    pt.empirical_phase_deg = std::arg(g) * 180 / M_PI;
    pt.coherence = (puu[b] > 0 && pyy[b] > 0) ? std::norm(pyu[b]) / (puu[b] * pyy[b]) : 0.0;
    const std::complex<double> z = std::polar(1.0, 2 * M_PI * pt.frequency_hz * ts);
    const Eigen::MatrixXcd M =
        z * Eigen::MatrixXcd::Identity(n, n) - md.A.cast<std::complex<double>>();
    const std::complex<double> gm = (md.C.cast<std::complex<double>>() *
                                     M.fullPivLu().solve(md.B.cast<std::complex<double>>()))(0, 0) +
                                    md.D(0, 0);
    pt.model_magnitude = std::abs(gm);
    pt.model_phase_deg = std::arg(gm) * 180 / M_PI;
    // Coherence 0.9: the H1 estimate's relative standard error is then below ~10 % with 8+
    // segments, so a model error larger than that is visible.
    constexpr double kMinCoherence = 0.9;
    if (pt.coherence >= kMinCoherence && std::abs(gm) > 0)
      rel_errors.push_back(std::abs(g - gm) / std::abs(gm));
    fc.points.push_back(pt);
  }
  if (rel_errors.empty()) {
    fc.median_relative_error = std::numeric_limits<double>::quiet_NaN();
  } else {
    std::nth_element(rel_errors.begin(), rel_errors.begin() + rel_errors.size() / 2,
                     rel_errors.end());
    fc.median_relative_error = rel_errors[rel_errors.size() / 2];
  }
  return fc;
}

ExcitationCoverage CompareExcitation(const std::vector<Eigen::MatrixXd>& estimation_inputs,
                                     const Eigen::MatrixXd& validation_input, double ts) {
  ExcitationCoverage worst;
  VSDS_CHECK(!estimation_inputs.empty(), "CompareExcitation: no estimation records");
  const Eigen::Index m = validation_input.cols();
  constexpr int kMinSegments = 4;
  int nfft = WelchSegment(validation_input.rows(), kMinSegments);
  for (const auto& e : estimation_inputs) {
    VSDS_CHECK(e.cols() == m, "CompareExcitation: input counts differ");
    nfft = std::min(nfft, WelchSegment(e.rows(), kMinSegments));
  }
  worst.segment_samples = nfft;
  const int bins = nfft / 2 + 1;
  const double df = 1.0 / (nfft * ts);
  for (Eigen::Index k = 0; k < m; ++k) {
    std::vector<double> est(bins, 0.0);
    for (const auto& e : estimation_inputs) {
      const Eigen::VectorXd u = e.col(k);
      const Spectra sp = Welch(u, u, nfft);
      for (int b = 0; b < bins; ++b) est[b] += static_cast<double>(u.size()) * sp.puu[b] / sp.segs;
    }
    const Eigen::VectorXd v = validation_input.col(k);
    const Spectra vs = Welch(v, v, nfft);
    double est_peak = 0, val_peak = 0, val_total = 0;
    for (int b = 1; b < bins; ++b) {
      est_peak = std::max(est_peak, est[b]);
      val_peak = std::max(val_peak, vs.puu[b]);
      val_total += vs.puu[b];
    }
    if (!(val_total > 0) || !(est_peak > 0)) continue;  // a constant input: nothing to compare
    ExcitationCoverage c;
    c.input = static_cast<int>(k);
    c.segment_samples = nfft;
    double uncovered = 0;
    bool any = false;
    for (int b = 1; b < bins; ++b) {
      if (est[b] >= kPoorExcitationRelativePower * est_peak) continue;
      uncovered += vs.puu[b];
      if (vs.puu[b] >= 1e-2 * val_peak) {
        if (!any) c.uncovered_low_hz = b * df;
        c.uncovered_high_hz = b * df;
        any = true;
      }
    }
    c.uncovered_fraction = uncovered / val_total;
    if (c.uncovered_fraction > worst.uncovered_fraction) worst = c;
  }
  return worst;
}

std::string ExcitationCoverageWarning(const std::string& source, const ExcitationCoverage& c,
                                      const std::vector<std::string>& input_names) {
  if (c.uncovered_fraction < kUncoveredPowerWarning) return "";
  std::ostringstream os;
  os << source << ": " << std::lround(100 * c.uncovered_fraction) << " % of the power of its input";
  if (input_names.size() > 1 && c.input < static_cast<int>(input_names.size())) {
    os << " " << input_names[c.input];
  }
  os << " lies at frequencies the estimation input excites below "
     << std::lround(100 * kPoorExcitationRelativePower) << " % of its peak power";
  if (c.uncovered_high_hz > 0) {
    char band[96];
    std::snprintf(band, sizeof band, " (mainly %.3g-%.3g Hz)", c.uncovered_low_hz,
                  c.uncovered_high_hz);
    os << band;
  }
  os << ": its fit measures extrapolation beyond the estimation data, not how well the excited "
        "dynamics were identified";
  return os.str();
}

bool LooksClipped(const Eigen::VectorXd& y, double* fraction) {
  const double hi = y.maxCoeff(), lo = y.minCoeff();
  const double range = hi - lo;
  *fraction = 0;
  if (!(range > 0)) return false;
  // Samples within 1e-9 of the range from an extreme count as "at the extreme"; saturation shows
  // as runs of such samples (three or more in a row), a peak of a smooth signal does not.
  const double eps = 1e-9 * range;
  Eigen::Index at = 0, in_runs = 0, run = 0;
  for (Eigen::Index k = 0; k < y.size(); ++k) {
    const bool extreme = y[k] >= hi - eps || y[k] <= lo + eps;
    if (extreme) {
      ++at;
      ++run;
    } else {
      if (run >= 3) in_runs += run;
      run = 0;
    }
  }
  if (run >= 3) in_runs += run;
  *fraction = static_cast<double>(at) / static_cast<double>(y.size());
  // 0.5 % of the record in saturated runs is enough to bias a linear fit noticeably.
  constexpr double kClippedFraction = 0.005;
  if (static_cast<double>(in_runs) < kClippedFraction * static_cast<double>(y.size())) return false;
  // A quantized sensor dwells at its top and bottom levels for several samples at every peak
  // without any saturation. Clipping piles samples up at the extreme; quantization of a smooth
  // signal does not: at its peak it spends about as long in the extreme level as in the level
  // next to it (a sine whose peak lies anywhere in the top quantum spends at most 1/(√2 − 1) ≈
  // 2.4 times as long in it as in the next one). So for quantized data the extreme level must
  // hold more than kClippedLevelRatio times the samples of its neighbouring level to count.
  constexpr double kClippedLevelRatio = 4.0;
  const auto extreme_piles_up = [&](double level, double sign) {
    // The quantum next to the extreme: the smallest step from the extreme to another sample.
    double next = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < y.size(); ++k) {
      const double d = sign * (level - y[k]);
      if (d > eps) next = std::min(next, d);
    }
    if (!std::isfinite(next)) return true;
    Eigen::Index at_level = 0, at_next = 0;
    for (Eigen::Index k = 0; k < y.size(); ++k) {
      const double d = sign * (level - y[k]);
      if (d <= eps) ++at_level;
      if (std::abs(d - next) <= eps) ++at_next;
    }
    // Continuous-valued (unquantized) data have about one sample per value: the ratio test does not
    // apply, and the runs above decided.
    if (at_next < 3) return true;
    return static_cast<double>(at_level) > kClippedLevelRatio * static_cast<double>(at_next);
  };
  return extreme_piles_up(hi, 1.0) || extreme_piles_up(lo, -1.0);
}

}  // namespace vsds::identify
