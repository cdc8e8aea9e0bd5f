#include "synthesis/synthesis_report.h"

#include <cmath>
#include <sstream>

#include "riccati/riccati_io.h"

namespace vsds::synthesis {

namespace {}  // namespace

Json LoopReportToJson(const LoopReport& l) {
  return Json{{"gain_margin_db", FiniteOrNull(l.gain_margin_db)},
              {"gain_margin_frequency_hz", FiniteOrNull(l.gain_margin_frequency_hz)},
              {"phase_margin_deg", FiniteOrNull(l.phase_margin_deg)},
              {"crossover_frequency_hz", FiniteOrNull(l.crossover_frequency_hz)},
              {"bandwidth_hz", FiniteOrNull(l.bandwidth_hz)},
              {"phase_lag_2hz_deg", FiniteOrNull(l.phase_lag_2hz_deg)},
              {"phase_lag_3hz_deg", FiniteOrNull(l.phase_lag_3hz_deg)},
              {"magnitude_2hz", FiniteOrNull(l.magnitude_2hz)},
              {"magnitude_3hz", FiniteOrNull(l.magnitude_3hz)},
              {"dc_gain", FiniteOrNull(l.dc_gain)},
              {"sensitivity_2hz", FiniteOrNull(l.sensitivity_2hz)},
              {"sensitivity_3hz", FiniteOrNull(l.sensitivity_3hz)},
              {"sensitivity_band_max", FiniteOrNull(l.sensitivity_band_max)},
              {"sensitivity_peak", FiniteOrNull(l.sensitivity_peak)},
              {"sensitivity_peak_frequency_hz", FiniteOrNull(l.sensitivity_peak_frequency_hz)}};
}

Json DofReportToJson(const DofSynthesisSummary& s) {
  return Json{{"continuous", LoopReportToJson(s.continuous_loop)},
              {"sampled", LoopReportToJson(s.sampled_loop)},
              {"sampled_lqg", LoopReportToJson(s.sampled_lqg_loop)},
              {"decay_rate_per_s", s.decay_rate_per_s},
              {"integral_weight_scale", s.integral_weight_scale},
              {"uie_weight_scale", s.uie_weight_scale},
              {"sensitivity_ripple_max", FiniteOrNull(s.sensitivity_ripple_max)},
              {"riccati", s.riccati_reports}};
}

Json ClosedLoopPolesToJson(const DofSynthesisSummary& s) {
  return Json{{"continuous", riccati::ComplexVectorToJson(s.continuous_loop.closed_loop_poles)},
              {"sampled", riccati::ComplexVectorToJson(s.sampled_loop.closed_loop_poles)},
              {"sampled_lqg", riccati::ComplexVectorToJson(s.sampled_lqg_loop.closed_loop_poles)}};
}

Json SynthesisReportToJson(const SynthesisResult& r) {
  Json j = Json::object();
  j["generator"] = r.generator;
  j["design"] = Json{{"path", r.design_path}, {"content", r.design_content}};
  j["dofs"] = Json::object();
  for (const DofSynthesisSummary& s : r.dofs) j["dofs"][s.name]["report"] = DofReportToJson(s);
  j["meso"] = Json{{"source", r.meso_source}, {"metrics", r.meso_metrics}};
  return j;
}

std::string SynthesisResult::FullReport() const {
  std::ostringstream s;
  s.precision(6);
  s << "vsds synthesize: " << dofs.size() << " DOF(s) at " << config.rate_hz << " Hz ("
    << (dofs.empty() ? std::string("?") : std::string(config::ToString(dofs.front().method)))
    << ")\n";
  for (const DofSynthesisSummary& d : dofs) s << d.FullReport();
  s << "  MESO: p1=" << config.meso.p1 << " p2=" << config.meso.p2 << " p3=" << config.meso.p3
    << " at " << config.rate_hz << " Hz\n";
  if (!restrain_report.empty()) s << "  " << restrain_report << "\n";
  s << "  total " << time_s * 1e3 << " ms\n";
  return s.str();
}

}  // namespace vsds::synthesis
