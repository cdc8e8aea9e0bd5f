#include "synthesis/rejection.h"

#include <cmath>
#include <optional>
#include <sstream>

#include "common/error.h"
#include "common/text.h"

namespace vsds::synthesis {

namespace {

void ReadBand(const JsonReader& r, const char* key, double* lo, double* hi) {
  const Eigen::VectorXd band = r.GetVector(key);
  if (band.size() != 2 || !(band(0) > 0.0) || !(band(1) >= band(0)) || !std::isfinite(band(1))) {
    r.Fail(key, "expected [lo, hi] in Hz with 0 < lo <= hi");
  }
  *lo = band(0);
  *hi = band(1);
}

}  // namespace

RejectionDesign ReadRejectionDesign(const JsonReader& r) {
  r.RequireKnownKeys({"band_hz", "max_sensitivity", "max_peak_sensitivity", "max_weight_scale",
                      "ripple_band_hz", "max_uie_weight_scale"});
  RejectionDesign d;
  d.enabled = true;
  ReadBand(r, "band_hz", &d.band_lo_hz, &d.band_hi_hz);
  if (r.Has("ripple_band_hz")) {
    d.ripple = true;
    ReadBand(r, "ripple_band_hz", &d.ripple_lo_hz, &d.ripple_hi_hz);
  }
  d.max_uie_weight_scale = r.GetDouble("max_uie_weight_scale", d.max_uie_weight_scale);
  if (!(d.max_uie_weight_scale >= 1.0) || !std::isfinite(d.max_uie_weight_scale)) {
    r.Fail("max_uie_weight_scale", "expected a finite number >= 1");
  }
  d.max_sensitivity = r.GetPositiveDouble("max_sensitivity");
  if (!(d.max_sensitivity < 1.0)) r.Fail("max_sensitivity", "expected a number in (0, 1)");
  d.max_peak_sensitivity = r.GetDouble("max_peak_sensitivity", d.max_peak_sensitivity);
  if (!(d.max_peak_sensitivity > 1.0) || !std::isfinite(d.max_peak_sensitivity)) {
    r.Fail("max_peak_sensitivity", "expected a finite number > 1 (|S| >= 1 somewhere always)");
  }
  d.max_weight_scale = r.GetDouble("max_weight_scale", d.max_weight_scale);
  if (!(d.max_weight_scale >= 1.0) || !std::isfinite(d.max_weight_scale)) {
    r.Fail("max_weight_scale", "expected a finite number >= 1");
  }
  return d;
}

namespace {

struct Trial {
  std::optional<DofSynthesisSummary> summary;  // empty: the design failed (unstable loop, ...)
  bool passes = false;
};

Trial TryScale(const std::string& name, const StateSpaceModel& model, const DofWeights& w,
               double scale, const RejectionDesign& rej, const SynthesisOptions& o) {
  DofWeights scaled = w;
  scaled.lqi_integral_weight *= scale;
  Trial t;
  try {
    t.summary = SynthesizeDof(name, model, scaled, o);
  } catch (const ComputationError&) {
    return t;
  }
  const LoopReport& l = t.summary->sampled_loop;
  t.passes = l.sensitivity_band_max <= rej.max_sensitivity &&
             l.sensitivity_peak <= rej.max_peak_sensitivity;
  return t;
}

// The integral-weight search of rejection.h on weights `w` (o carries the band).
RejectionResult IntegralSearch(const std::string& name, const StateSpaceModel& model,
                               const DofWeights& w, const RejectionDesign& rej,
                               const SynthesisOptions& o) {
  RejectionResult res;
  double best_band = std::numeric_limits<double>::infinity();
  double fail_scale = 0.0;  // largest factor known to fail below the first pass
  std::optional<Trial> pass;
  double pass_scale = 0.0;
  const double step = std::sqrt(10.0);
  for (double s = 1.0; s <= rej.max_weight_scale * (1.0 + 1e-12); s *= step) {
    Trial t = TryScale(name, model, w, s, rej, o);
    ++res.designs_tried;
    if (t.summary) best_band = std::min(best_band, t.summary->sampled_loop.sensitivity_band_max);
    if (t.passes) {
      pass = std::move(t);
      pass_scale = s;
      break;
    }
    fail_scale = s;
  }
  if (!pass) {
    std::ostringstream m;
    m << "synthesize: DOF '" << name
      << "': disturbance_rejection: no LQI integral weight factor up "
      << "to " << FormatSignificant(rej.max_weight_scale, 4)
      << " gives |S| <= " << FormatSignificant(rej.max_sensitivity, 4) << " over "
      << FormatSignificant(rej.band_lo_hz, 4) << "-" << FormatSignificant(rej.band_hi_hz, 4)
      << " Hz with a stable sampled loop and peak |S| <= "
      << FormatSignificant(rej.max_peak_sensitivity, 4) << " (best band |S| "
      << FormatSignificant(best_band, 4)
      << "); relax max_sensitivity, raise rate_hz or change the LQI/UIE weights";
    throw ComputationError(m.str());
  }
  // Bisection in log between the last failing and the first passing factor: 5 halvings of the
  // √10 step (2 % in the factor) are far finer than the weights' own precision.
  if (fail_scale > 0.0) {
    double lo = fail_scale, hi = pass_scale;
    for (int it = 0; it < 5; ++it) {
      const double mid = std::sqrt(lo * hi);
      Trial t = TryScale(name, model, w, mid, rej, o);
      ++res.designs_tried;
      if (t.passes) {
        hi = mid;
        pass = std::move(t);
      } else {
        lo = mid;
      }
    }
    pass_scale = hi;
  }
  res.summary = std::move(*pass->summary);
  res.summary.integral_weight_scale = pass_scale;
  return res;
}

// IntegralSearch with the UIE state weight x `scale`, its ripple-band figure set; empty when
// the requirement cannot be met at that factor.
std::optional<RejectionResult> TryUieScale(const std::string& name, const StateSpaceModel& model,
                                           const DofWeights& w, double scale,
                                           const RejectionDesign& rej, const SynthesisOptions& o,
                                           int* designs_tried) {
  DofWeights scaled = w;
  scaled.uie_state_weight *= scale;
  try {
    RejectionResult r = IntegralSearch(name, model, scaled, rej, o);
    *designs_tried += r.designs_tried;
    r.summary.uie_weight_scale = scale;
    r.summary.sensitivity_ripple_max =
        SampledSensitivityMax(model, r.summary.discrete, true, rej.ripple_lo_hz, rej.ripple_hi_hz);
    return r;
  } catch (const ComputationError&) {
    return std::nullopt;
  }
}

// The ripple-band search of rejection.h: the factor 1 must pass (its refusal is the integral
// search's); then x2 up to the first failing factor, and 3 bisections in log below it.
RejectionResult RippleSearch(const std::string& name, const StateSpaceModel& model,
                             const DofWeights& w, const RejectionDesign& rej,
                             const SynthesisOptions& o) {
  RejectionResult best = IntegralSearch(name, model, w, rej, o);
  int tried = best.designs_tried;
  best.summary.sensitivity_ripple_max =
      SampledSensitivityMax(model, best.summary.discrete, true, rej.ripple_lo_hz, rej.ripple_hi_hz);
  auto consider = [&](double s) {
    std::optional<RejectionResult> r = TryUieScale(name, model, w, s, rej, o, &tried);
    if (r && r->summary.sensitivity_ripple_max < best.summary.sensitivity_ripple_max) {
      best = std::move(*r);
      return true;
    }
    return r.has_value();
  };
  double pass = 1.0, fail = 0.0;
  for (double s = 2.0; s <= rej.max_uie_weight_scale * (1.0 + 1e-12); s *= 2.0) {
    if (!consider(s)) {
      fail = s;
      break;
    }
    pass = s;
  }
  for (int it = 0; fail > 0.0 && it < 3; ++it) {
    const double mid = std::sqrt(pass * fail);
    (consider(mid) ? pass : fail) = mid;
  }
  best.designs_tried = tried;
  return best;
}

}  // namespace

RejectionResult SynthesizeDofForRejection(const std::string& name, const StateSpaceModel& model,
                                          const DofWeights& w, const RejectionDesign& rej,
                                          SynthesisOptions o) {
  if (!rej.enabled) {
    RejectionResult res;
    res.summary = SynthesizeDof(name, model, w, o);
    res.designs_tried = 1;
    return res;
  }
  o.disturbance_band_hz[0] = rej.band_lo_hz;
  o.disturbance_band_hz[1] = rej.band_hi_hz;
  return rej.ripple ? RippleSearch(name, model, w, rej, o) : IntegralSearch(name, model, w, rej, o);
}

std::string RejectionResult::BriefReport() const {
  const LoopReport& l = summary.sampled_loop;
  std::ostringstream s;
  s.precision(4);
  s << summary.name << ": LQI integral weight x" << summary.integral_weight_scale << " ("
    << designs_tried << " designs): |S| " << l.sensitivity_2hz << " / " << l.sensitivity_3hz
    << " at 2 / 3 Hz, at most " << l.sensitivity_band_max << " over the band, peak "
    << l.sensitivity_peak << " at " << l.sensitivity_peak_frequency_hz << " Hz";
  if (std::isfinite(summary.sensitivity_ripple_max)) {
    s << "; UIE state weight x" << summary.uie_weight_scale << ", at most "
      << summary.sensitivity_ripple_max << " over the ripple band";
  }
  return s.str();
}

}  // namespace vsds::synthesis
