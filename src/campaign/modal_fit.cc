#include "campaign/modal_fit.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "common/error.h"
#include "identify/identify.h"

namespace vsds::campaign {

bool ModalFitOptions::IsValid(std::string* error) const {
  if (!(fit_rate_hz > 0) || !std::isfinite(fit_rate_hz)) {
    *error = "modal fit rate must be > 0 Hz";
    return false;
  }
  if (!(window_s > 0) || !std::isfinite(window_s)) {
    *error = "modal fit window must be > 0 s";
    return false;
  }
  if (!(floor_factor >= 0) || !(relative_floor >= 0 && relative_floor < 1) ||
      !(envelope_block_s > 0) || !(min_window_s > 0)) {
    *error = "modal fit floors must be >= 0 (relative floor < 1), blocks and windows > 0 s";
    return false;
  }
  if (rest_samples < 2) {
    *error = "modal fit needs at least 2 samples at rest";
    return false;
  }
  return true;
}

ModeEstimate ModeFromEigenvalue(double real_per_s, double imag_rad_s) {
  ModeEstimate m;
  m.real_per_s = real_per_s;
  m.imag_rad_s = std::abs(imag_rad_s);
  m.oscillatory = m.imag_rad_s > 0;
  const double r = std::hypot(real_per_s, imag_rad_s);
  m.frequency_hz = m.imag_rad_s / (2 * M_PI);
  m.damping_ratio = r > 0 ? -real_per_s / r : 1.0;
  return m;
}

void SortModes(std::vector<ModeEstimate>* modes) {
  std::stable_sort(modes->begin(), modes->end(), [](const ModeEstimate& a, const ModeEstimate& b) {
    if (a.oscillatory != b.oscillatory) return a.oscillatory;
    return a.oscillatory ? a.imag_rad_s < b.imag_rad_s
                         : std::abs(a.real_per_s) < std::abs(b.real_per_s);
  });
}

int NearestOscillatoryMode(const std::vector<ModeEstimate>& modes, double frequency_hz) {
  int best = -1;
  for (size_t i = 0; i < modes.size(); ++i) {
    if (!modes[i].oscillatory) continue;
    if (best < 0 || std::abs(modes[i].frequency_hz - frequency_hz) <
                        std::abs(modes[best].frequency_hz - frequency_hz)) {
      best = static_cast<int>(i);
    }
  }
  return best;
}

namespace {

// First-order propagation of the pole's standard deviations (real σ and imaginary ω parts, taken
// as uncorrelated: identify::PoleEstimate carries only the two marginal deviations of the
// refinement's covariance) to f = ω/2π and ζ = −σ/|λ|.
ModeEstimate ModeOf(const identify::PoleEstimate& p) {
  ModeEstimate m = ModeFromEigenvalue(p.real, p.imag);
  if (std::isfinite(p.std_real) && std::isfinite(p.std_imag)) {
    const double s = p.real, w = p.imag, r = std::hypot(s, w);
    const double dzs = -w * w / (r * r * r), dzw = s * w / (r * r * r);
    m.frequency_std_hz = p.std_imag / (2 * M_PI);
    m.damping_std = std::hypot(dzs * p.std_real, dzw * p.std_imag);
  }
  return m;
}

}  // namespace

ModalFit FitFreeDecay(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha, double rate_hz, double release_s,
                      const ModalFitOptions& o) {
  ModalFit fit;
  fit.failure = "not run";
  std::string why;
  if (!o.IsValid(&why)) throw InputError("modal fit: " + why);
  VSDS_CHECK(t.size() == h.size() && t.size() == alpha.size(), "FitFreeDecay: lengths differ");
  const int factor = std::max(1, static_cast<int>(std::lround(rate_hz / o.fit_rate_hz)));
  const double ts = factor / rate_hz;
  const auto first = std::lower_bound(t.begin(), t.end(), release_s - 0.5 / rate_hz);
  const size_t begin = static_cast<size_t>(first - t.begin());
  const size_t available = t.size() - begin;
  double window_s = o.window_s;
  {
    const size_t late = t.size() - t.size() / 4;
    double mean = 0, ss = 0;
    for (size_t i = late; i < t.size(); ++i) mean += alpha[i];
    mean /= double(std::max<size_t>(1, t.size() - late));
    for (size_t i = late; i < t.size(); ++i) ss += (alpha[i] - mean) * (alpha[i] - mean);
    const double floor =
        o.floor_factor * std::sqrt(2.0 * ss / double(std::max<size_t>(1, t.size() - late)));
    const size_t block = std::max<size_t>(1, static_cast<size_t>(o.envelope_block_s * rate_hz));
    bool above = false;
    double first_envelope = -1;
    for (size_t b0 = begin; b0 + block <= t.size(); b0 += block) {
      const auto [lo, hi] = std::minmax_element(alpha.begin() + b0, alpha.begin() + b0 + block);
      const double envelope = 0.5 * (*hi - *lo);
      if (first_envelope < 0) first_envelope = envelope;
      if (envelope < o.relative_floor * first_envelope) {
        window_s = std::clamp(t[b0 + block - 1] - t[begin], o.min_window_s, o.window_s);
        break;
      }
      if (envelope >= floor) {
        above = true;
      } else if (above) {
        window_s = std::clamp(t[b0 + block - 1] - t[begin], o.min_window_s, o.window_s);
        break;
      }
      if (t[b0] - t[begin] > o.window_s) break;
    }
  }
  fit.floor_limited = window_s < o.window_s;
  const size_t blocks =
      std::min(available / factor, static_cast<size_t>(std::floor(window_s / ts)));
  // Identification needs ~10 samples per state and block row; 100 samples is one second at the
  // default rate, two periods of the slower mode.
  if (blocks < 100) {
    fit.failure = "the decay after the release has " + std::to_string(blocks) +
                  " samples at the fit rate (at least 100 needed)";
    return fit;
  }
  const int n = static_cast<int>(blocks) + o.rest_samples;
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(n, 1), y = Eigen::MatrixXd::Zero(n, 2);
  u(o.rest_samples - 1, 0) = 1.0;  // the impulse: x(rest_samples) = B, the tap
  for (size_t b = 0; b < blocks; ++b) {
    double sh = 0, sa = 0;
    for (int k = 0; k < factor; ++k) {
      sh += h[begin + b * factor + k];
      sa += alpha[begin + b * factor + k];
    }
    // mm and mrad: both outputs of order 1-10 for the source's taps.
    y(o.rest_samples + static_cast<int>(b), 0) = 1e3 * sh / factor;
    y(o.rest_samples + static_cast<int>(b), 1) = 1e3 * sa / factor;
  }
  fit.samples = static_cast<int>(blocks);
  fit.window_start_s = t[begin];
  fit.window_end_s = t[begin] + blocks * ts;

  identify::IdentifyOptions io;
  io.order = 4;
  io.time_domain = TimeDomain::kContinuous;
  io.fit_d = false;
  io.test_feedthrough = false;
  io.name = "free_decay";
  io.inputs = {{"tap", ""}};
  io.outputs = {{"h", "mm"}, {"alpha", "mrad"}};
  identify::IdentifyResult r;
  try {
    // As recorded: the decay is about the equilibrium the model's zero is, and a removed mean
    // (of a decay, not the equilibrium) would bias the fitted modes.
    ingest::LogSelection as_recorded;
    as_recorded.detrend = ingest::Detrend::kNone;
    r = identify::IdentifyMimo({identify::MakeMimoLog("free decay", u, y, ts, as_recorded)}, io);
  } catch (const Error& e) {
    fit.failure = std::string("identification failed: ") + e.what();
    return fit;
  }
  fit.covariance_ok = true;
  for (const identify::PoleEstimate& p : r.summary.poles) {
    if (p.imag < 0) continue;
    fit.modes.push_back(ModeOf(p));
    fit.covariance_ok = fit.covariance_ok && std::isfinite(p.std_real);
  }
  SortModes(&fit.modes);
  const auto& pct = r.summary.estimation_output_percent;
  if (pct.size() == 2) {
    fit.fit_percent_h = pct[0];
    fit.fit_percent_alpha = pct[1];
  }
  fit.ok = true;
  fit.failure.clear();
  return fit;
}

}  // namespace vsds::campaign
