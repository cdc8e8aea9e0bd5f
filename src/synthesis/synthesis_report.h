#pragma once
// The synthesis report: what Synthesize returns (the controller config plus, per DOF, the design
// summary) and the keys it adds to the written vsds.controller/1 file beside the gains. This
// file's writers are the only place those keys are spelled.
#include <string>
#include <vector>

#include "common/json_io.h"
#include "config/controller_config.h"
#include "synthesis/uie_lqg.h"

namespace vsds::synthesis {

struct SynthesisResult {
  config::ControllerConfig config;        // config.raw = SynthesisReportToJson(*this)
  std::vector<DofSynthesisSummary> dofs;  // in the design's DOF order
  std::string generator;                  // "vsds <version> synthesize"
  std::string design_path;
  Json design_content = Json::object();  // the design file as read
  std::string meso_source = "design";    // "design" or the MESO file's path
  Json meso_metrics = Json::object();    // the MESO file's metrics (empty for literal p's)
  std::string restrain_report;           // RestrainResult::BriefReport() ("" for one DOF)
  double time_s = 0.0;

  std::string FullReport() const;
};

// The report keys of the controller config:
//   {"generator", "design": {"path", "content"}, "dofs": {<dof>: {"report": DofReportToJson}},
//    "meso": {"source", "metrics"}}
// (the config writer merges them with the gains, limits and MESO parameters).
Json SynthesisReportToJson(const SynthesisResult& result);

// {"continuous", "sampled", "sampled_lqg": LoopReportToJson, "decay_rate_per_s", "riccati":
//  [one line per Riccati solve]}
Json DofReportToJson(const DofSynthesisSummary& dof);

// {"gain_margin_db", "gain_margin_frequency_hz", "phase_margin_deg", "crossover_frequency_hz",
//  "bandwidth_hz", "phase_lag_2hz_deg", "phase_lag_3hz_deg", "magnitude_2hz", "magnitude_3hz",
//  "dc_gain"}; a figure that does not exist (no crossover: infinite margin, NaN frequency) is null.
Json LoopReportToJson(const LoopReport& loop);

// The config's per-DOF "closed_loop_poles": {"continuous", "sampled", "sampled_lqg"}, each
// [[re, im], ...].
Json ClosedLoopPolesToJson(const DofSynthesisSummary& dof);

}  // namespace vsds::synthesis
