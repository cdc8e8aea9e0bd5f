#pragma once
// JSON blocks the SISO and MIMO identification reports share (identify.cc, identify_mimo.cc), so
// both write poles, correlation tests and the order table the same way.
#include <cmath>
#include <vector>

#include "common/json_io.h"
#include "identify/identify.h"
#include "identify/validation.h"

namespace vsds::identify {

// A finite number, or null (JSON has no NaN/Inf).
inline Json FiniteOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

// Poles with their standard deviations when the covariance gave them.
inline Json PolesToJson(const std::vector<PoleEstimate>& poles) {
  Json a = Json::array();
  for (const PoleEstimate& p : poles) {
    Json pj = {{"real", p.real},
               {"imag", p.imag},
               {"natural_frequency_hz", p.natural_frequency_hz},
               {"damping_ratio", p.damping_ratio}};
    if (!std::isnan(p.std_real)) {
      pj["std_real"] = p.std_real;
      pj["std_imag"] = p.std_imag;
      pj["relative_std"] = p.relative_std;
    }
    a.push_back(pj);
  }
  return a;
}

inline Json CorrelationTestToJson(const CorrelationTest& t) {
  return Json{{"pass", t.pass},
              {"band_99", t.band},
              {"worst", t.worst},
              {"worst_lag", t.worst_lag},
              {"lags_outside", t.lags_outside},
              {"lags_tested", t.lags_tested}};
}

// A validation record's excitation coverage (absent when not checked).
inline void AddCoverageJson(const ExperimentFit& f, Json* j) {
  if (!f.coverage_checked) return;
  const ExcitationCoverage& c = f.coverage;
  Json cj = {{"uncovered_power_fraction", c.uncovered_fraction},
             {"poor_excitation_relative_power", kPoorExcitationRelativePower},
             {"input", c.input},
             {"segment_samples", c.segment_samples}};
  if (c.uncovered_high_hz > 0) cj["uncovered_band_hz"] = {c.uncovered_low_hz, c.uncovered_high_hz};
  (*j)["input_coverage"] = cj;
}

// The --order auto table.
inline Json OrderSelectionToJson(const std::vector<OrderCandidate>& candidates) {
  Json t = Json::array();
  for (const OrderCandidate& c : candidates) {
    t.push_back({{"order", c.order},
                 {"estimation_percent", FiniteOrNull(c.estimation_percent)},
                 {"validation_percent", FiniteOrNull(c.validation_percent)},
                 {"aic", FiniteOrNull(c.aic)},
                 {"selected", c.selected}});
  }
  return t;
}

}  // namespace vsds::identify
