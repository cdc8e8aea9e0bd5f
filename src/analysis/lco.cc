#include "analysis/lco.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/error.h"
#include "common/text.h"

namespace vsds::analysis {

bool LcoOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (!(window_fraction > 0.0 && window_fraction <= 1.0)) return fail("window_fraction in (0, 1]");
  if (!(min_alpha_amplitude_rad >= 0.0)) return fail("min_alpha_amplitude_rad must be >= 0");
  if (!(max_amplitude_change >= 0.0)) return fail("max_amplitude_change must be >= 0");
  if (min_cycles < 1) return fail("min_cycles must be >= 1");
  return true;
}

std::string LcoMetrics::BriefReport() const {
  char b[256];
  std::snprintf(b, sizeof(b),
                "%s: h amplitude %.4g m, alpha amplitude %.4g rad (%.3g deg), frequency %.4g Hz, "
                "%d cycles, amplitude ratio %s",
                lco ? "limit cycle" : "no limit cycle", h_amplitude_m, alpha_amplitude_rad,
                alpha_amplitude_rad * 180.0 / M_PI, frequency_hz, cycles,
                FormatNumber("%.4f", amplitude_ratio).c_str());
  return b;
}

namespace {
double HalfPeakToPeak(const std::vector<double>& v, size_t begin, size_t end) {
  const auto [lo, hi] = std::minmax_element(v.begin() + begin, v.begin() + end);
  return 0.5 * (*hi - *lo);
}
}  // namespace

LcoMetrics MeasureLco(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha) {
  return MeasureLco(t, h, alpha, LcoOptions{});
}

LcoMetrics MeasureLco(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha, const LcoOptions& o) {
  if (t.size() < 8) return MeasureLcoWindow(t, h, alpha, 0, o);  // checks, then "too short"
  const double t_start = t.back() - o.window_fraction * (t.back() - t.front());
  const size_t begin =
      static_cast<size_t>(std::lower_bound(t.begin(), t.end(), t_start) - t.begin());
  return MeasureLcoWindow(t, h, alpha, begin, o);
}

LcoMetrics MeasureLcoWindow(const std::vector<double>& t, const std::vector<double>& h,
                            const std::vector<double>& alpha, size_t begin, const LcoOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("LCO options: " + why);
  if (t.size() != h.size() || t.size() != alpha.size()) {
    throw InputError("LCO: t, h and alpha must have the same length");
  }
  LcoMetrics m;
  const size_t end = t.size();
  if (begin > end || end - begin < 8) return m;
  const size_t middle = begin + (end - begin) / 2;
  m.h_amplitude_m = HalfPeakToPeak(h, begin, end);
  m.alpha_amplitude_rad = HalfPeakToPeak(alpha, begin, end);
  const double first = HalfPeakToPeak(alpha, begin, middle);
  const double second = HalfPeakToPeak(alpha, middle, end);
  m.amplitude_ratio = first > 0.0 ? second / first : 0.0;
  // Upward crossings of the window mean, interpolated linearly between samples.
  double mean = 0.0;
  for (size_t i = begin; i < end; ++i) mean += alpha[i];
  mean /= static_cast<double>(end - begin);
  double first_cross = 0.0, last_cross = 0.0;
  int crossings = 0;
  for (size_t i = begin + 1; i < end; ++i) {
    const double a0 = alpha[i - 1] - mean, a1 = alpha[i] - mean;
    if (a0 < 0.0 && a1 >= 0.0) {
      const double tc = t[i - 1] + (t[i] - t[i - 1]) * (-a0 / (a1 - a0));
      if (crossings == 0) first_cross = tc;
      last_cross = tc;
      ++crossings;
    }
  }
  m.cycles = std::max(0, crossings - 1);
  if (m.cycles >= 1) m.frequency_hz = m.cycles / (last_cross - first_cross);
  m.lco = m.alpha_amplitude_rad >= o.min_alpha_amplitude_rad && m.cycles >= o.min_cycles &&
          std::abs(m.amplitude_ratio - 1.0) <= o.max_amplitude_change;
  return m;
}

}  // namespace vsds::analysis
