#include "runtime/metrics.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/FFT>
#include <vector>

namespace vsds::runtime {

namespace {
// Hann-windowed DFT of x[begin, end) (mean removed) at frequency f; the time origin is `begin`.
std::complex<double> Dft(const std::vector<double>& x, size_t begin, size_t end, double rate_hz,
                         double f_hz, size_t stride = 1) {
  const size_t n = end - begin;
  double mean = 0;
  for (size_t i = begin; i < end; ++i) mean += x[i];
  mean /= double(n);
  // The phasors e^{-iwi} and the Hann window's e^{2πi i/n} advance by one rotation per sample
  // (no sin/cos in the loop: the dominant-frequency search evaluates this thousands of times).
  // After the 20000 samples DominantFrequencyHz allows, the rotation's rounding is ~1e-12.
  const double w = 2 * M_PI * f_hz / rate_hz;
  const double step_re = std::cos(w * double(stride)), step_im = -std::sin(w * double(stride));
  const double hann_angle = 2 * M_PI * double(stride) / double(n);
  const double hstep_re = std::cos(hann_angle), hstep_im = std::sin(hann_angle);
  double z_re = 1, z_im = 0, h_re = 1, h_im = 0, acc_re = 0, acc_im = 0;
  for (size_t i = 0; i < n; i += stride) {
    const double v = (0.5 - 0.5 * h_re) * (x[begin + i] - mean);
    acc_re += v * z_re;
    acc_im += v * z_im;
    const double zr = z_re * step_re - z_im * step_im;
    z_im = z_re * step_im + z_im * step_re;
    z_re = zr;
    const double hr = h_re * hstep_re - h_im * hstep_im;
    h_im = h_re * hstep_im + h_im * hstep_re;
    h_re = hr;
  }
  return {acc_re, acc_im};
}
}  // namespace

double DominantFrequencyHz(const std::vector<double>& x, size_t begin, size_t end, double rate_hz,
                           double f_min_hz, double f_max_hz) {
  if (end <= begin + 8 || end > x.size()) return 0;
  const size_t n = end - begin;
  const double duration = double(n) / rate_hz;
  // Decimate the search (the band of interest is far below the loop rate): ~2 kHz effective rate,
  // and at most 20000 samples per DFT evaluation.
  const size_t stride = std::max<size_t>({1, size_t(rate_hz / 2000), n / 20000});
  const double df = 1.0 / (4 * duration);
  // The coarse search is one FFT (Eigen's) of the same mean-removed, Hann-windowed, decimated
  // sequence Dft() sums, zero-padded to a power of two of at least 4x its length, so the bins are
  // at most df apart: bin j is the DFT at f = j rate / (stride * n_fft).
  const size_t m = (n + stride - 1) / stride;
  size_t n_fft = 1;
  while (n_fft < 4 * m) n_fft *= 2;
  double mean = 0;
  for (size_t i = begin; i < end; ++i) mean += x[i];
  mean /= double(n);
  std::vector<double> v(n_fft, 0.0);
  for (size_t k = 0; k < m; ++k) {
    const double hann = 0.5 - 0.5 * std::cos(2 * M_PI * double(k * stride) / double(n));
    v[k] = hann * (x[begin + k * stride] - mean);
  }
  std::vector<std::complex<double>> spectrum;
  Eigen::FFT<double> fft;
  fft.fwd(spectrum, v);
  const double bin_hz = rate_hz / (double(stride) * double(n_fft));
  double best_f = 0, best_mag = 0;
  for (size_t j = size_t(std::ceil(f_min_hz / bin_hz));
       j < n_fft / 2 && double(j) * bin_hz <= f_max_hz; ++j) {
    const double mag = std::abs(spectrum[j]);
    if (mag > best_mag) {
      best_mag = mag;
      best_f = double(j) * bin_hz;
    }
  }
  if (best_mag == 0) return 0;
  double a = std::max(f_min_hz, best_f - df), b = std::min(f_max_hz, best_f + df);
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 40; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (std::abs(Dft(x, begin, end, rate_hz, c, stride)) >
        std::abs(Dft(x, begin, end, rate_hz, d, stride))) {
      b = d;
    } else {
      a = c;
    }
  }
  return 0.5 * (a + b);
}

double PhaseAtFrequency(const std::vector<double>& x, size_t begin, size_t end, double rate_hz,
                        double f_hz) {
  if (end <= begin + 1 || end > x.size()) return 0;
  return std::arg(Dft(x, begin, end, rate_hz, f_hz));
}

namespace {
double WrapDeg(double d) {
  while (d > 180) d -= 360;
  while (d <= -180) d += 360;
  return d;
}
}  // namespace

DofMetrics ComputeDofMetrics(const std::vector<double>& t_s, const std::vector<double>& x,
                             const std::vector<double>& measured, const std::vector<double>& target,
                             double rate_hz, const MetricsOptions& options) {
  DofMetrics m;
  const size_t n = t_s.size();
  if (n < 16 || x.size() != n || measured.size() != n || target.size() != n) return m;
  size_t first = 0;
  while (first < n && t_s[first] < t_s[0] + options.skip_s) ++first;
  if (n - first >= 16) {
    double se = 0, mean_t = 0;
    for (size_t i = first; i < n; ++i) mean_t += target[i];
    mean_t /= double(n - first);
    double st = 0;
    for (size_t i = first; i < n; ++i) {
      const double e = measured[i] - target[i];
      se += e * e;
      st += (target[i] - mean_t) * (target[i] - mean_t);
    }
    m.tracking_rms = std::sqrt(se / double(n - first));
    m.tracking_nrmse_percent = st > 0 ? 100 * std::sqrt(se / st) : 0;
  }
  size_t window = size_t(double(n) * options.analysis_fraction);
  window = std::min(window, size_t(options.max_analysis_s * rate_hz));
  const size_t begin = n - window;
  m.dominant_frequency_hz =
      DominantFrequencyHz(x, begin, n, rate_hz, options.f_min_hz, options.f_max_hz);
  double mean_x = 0, var_x = 0;
  for (size_t i = begin; i < n; ++i) mean_x += x[i];
  mean_x /= double(n - begin);
  for (size_t i = begin; i < n; ++i) var_x += (x[i] - mean_x) * (x[i] - mean_x);
  m.displacement_amplitude = std::sqrt(2 * var_x / double(n - begin));
  if (m.dominant_frequency_hz > 0) {
    const double f = m.dominant_frequency_hz;
    const double p_meas = PhaseAtFrequency(measured, begin, n, rate_hz, f);
    const double p_target = PhaseAtFrequency(target, begin, n, rate_hz, f);
    const double p_x = PhaseAtFrequency(x, begin, n, rate_hz, f);
    m.phase_lag_deg = WrapDeg((p_target - p_meas) * 180 / M_PI);
    m.displacement_to_force_phase_deg = WrapDeg((p_x - p_meas) * 180 / M_PI);
  }
  m.valid = true;
  return m;
}

}  // namespace vsds::runtime
