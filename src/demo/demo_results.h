#pragma once
// The typed sections of the demo's results.json, and the one reader of the whole file the report
// goes through (DemoResultsFromJson). Each section has its one JSON writer and its one reader on
// the same key names: here for what only the demo writes (its options, steps, chirps, the drive
// identification against the rig's truth, the synthesized loops' figures, the MESO section, the
// scenarios' runs, the campaign's table), and next to their writers in the stages that own the
// rest: the runs (bundle::RunSummary, bundle/run_summary.h), the observers' comparison
// (observer_tuning/evaluation.h), the flutter boundary (analysis/flutter_json.h), the realized
// springs (campaign/fidelity.h) and a campaign point's figures (campaign/sweep.h). RunDemo writes
// results.json through the writers, WriteReport reads it through the readers, so a renamed or
// missing key is an InputError naming the key path and the file, never "nan".
// A number the writer stores as null (a non-finite value: an infinite gain margin) reads back as
// NaN, which the report prints as "n/a"; a missing key is an error.
#include <optional>
#include <string>
#include <vector>

#include "analysis/flutter.h"
#include "bundle/run_summary.h"
#include "campaign/fidelity.h"
#include "campaign/sweep.h"
#include "common/json_io.h"
#include "common/meso_gains.h"
#include "demo/demo.h"
#include "observer_tuning/evaluation.h"

namespace vsds::demo {

// One pole as "real, imag, natural frequency, damping ratio".
struct PoleFigures {
  double real = 0.0, imag = 0.0;
  double natural_frequency_hz = 0.0, damping_ratio = 0.0;
  bool operator==(const PoleFigures& o) const;
};

// A residual correlation test (identify/validation.h) as results.json holds it.
struct CorrelationFigures {
  bool pass = false;
  double worst = 0.0, band = 0.0;
  int lags_outside = 0, lags = 0;
  bool operator==(const CorrelationFigures& o) const;
};

// results.json "identification.<dof>": the identified drive model against the rig's own.
struct DriveIdentification {
  std::string model;  // model file in the demo folder
  double estimation_percent = 0.0, validation_percent = 0.0;
  std::vector<PoleFigures> poles, true_poles;
  double pole_relative_error = 0.0;
  double input_delay_s = 0.0, input_delay_std_s = 0.0, true_input_delay_s = 0.0;
  double dc_gain = 0.0, true_dc_gain = 0.0;
  std::vector<std::string> warnings;
  double seconds = 0.0;
  // From the validation figures (the model re-simulated on the validation log).
  double validation_fit_recomputed_percent = 0.0;
  CorrelationFigures residual_whiteness, input_residual;
  double frequency_median_relative_error = 0.0;
  bool operator==(const DriveIdentification& o) const;
};
Json DriveIdentificationToJson(const DriveIdentification& d);
// `source` names the file and `path` the key path of `j` in it ("identification.plunge"), for the
// messages of a missing or ill-typed key.
DriveIdentification DriveIdentificationFromJson(const Json& j, const std::string& source,
                                                const std::string& path);

// results.json "synthesis.<dof>" (and synthesis_fidelity...): one synthesized DOF's figures.
struct SynthesisFigures {
  double spectral_radius = 0.0, stability_margin = 0.0;
  double gain_margin_db = 0.0, phase_margin_deg = 0.0, bandwidth_hz = 0.0;
  double force_loop_phase_lag_2hz_deg = 0.0, force_loop_phase_lag_3hz_deg = 0.0;
  double sensitivity_2hz = 0.0, sensitivity_3hz = 0.0, sensitivity_peak = 0.0;
  double integral_weight_scale = 0.0;
  double lqg_gain_margin_db = 0.0, lqg_phase_margin_deg = 0.0;
  bool operator==(const SynthesisFigures& o) const;
};
Json SynthesisFiguresToJson(const SynthesisFigures& s);
SynthesisFigures SynthesisFiguresFromJson(const Json& j, const std::string& source,
                                          const std::string& path);

// The onset of one rig's sweep.
struct CampaignOnset {
  std::optional<double> bisection;  // null: not found
  double bracket_low_mps = 0.0, bracket_high_mps = 0.0;
  std::string bisection_note;
  std::optional<double> extrapolation;  // null: not found
  std::string extrapolation_note;
  // The bisection over seeds (campaign::OnsetEnsemble; seeds = 1: the bisection alone): chains,
  // chains found, their mean (null: none found), standard error and scatter (0 on the ideal
  // springs, which ignore the seed; NaN below two found).
  int seeds = 1, seeds_found = 0;
  std::optional<double> seeds_mean_mps;
  double seeds_standard_error_mps = 0.0, seeds_scatter_mps = 0.0;
  bool operator==(const CampaignOnset& o) const;
};

// One airspeed of the campaign: a point per rig (campaign::PointFigures, its reader and writer
// in campaign/sweep.h), null where that rig's sweep has none.
struct CampaignPointRow {
  double factor = 0.0, airspeed_mps = 0.0;
  std::optional<campaign::PointFigures> ideal, uie_lqg, lqg;
  bool operator==(const CampaignPointRow& o) const;
};

// results.json "campaign[i]": one scenario's campaign.
struct CampaignCase {
  std::string name;
  double linear_onset_mps = 0.0;
  std::string sweep_file, lqg_sweep_file;
  double run_duration_s = 0.0, bisection_tolerance = 0.0;
  std::optional<CampaignOnset> onset_ideal, onset_uie_lqg;  // null: that rig was not swept
  std::vector<CampaignPointRow> points;
  bool operator==(const CampaignCase& o) const;
};
Json CampaignCaseToJson(const CampaignCase& c);
CampaignCase CampaignCaseFromJson(const Json& j, const std::string& source,
                                  const std::string& path);

// results.json "options": the options the results depend on (chirp and run durations, the
// real-time run, the loop rate, the seed). The reader sets those and leaves the others at their
// defaults.
Json RecordedOptionsToJson(const DemoOptions& o);
DemoOptions RecordedOptionsFromJson(const JsonReader& r);

// results.json "steps": each step's name and wall time (the brief line is not recorded).
Json StepsToJson(const std::vector<DemoStep>& steps);
std::vector<DemoStep> StepsFromJson(const JsonReader& r, const std::string& key);

// results.json "chirp.<dof>.estimation|validation": one chirp experiment (sim::RunChirp).
struct ChirpRecord {
  std::string log;  // CSV in the demo folder
  uint64_t samples = 0;
  double u_rms_v = 0.0;
  double true_drive_model_fit_percent = 0.0;  // sim::ChirpSummary::true_model_fit_percent
  double saturated_fraction = 0.0;
  double f0_hz = 0.0, f1_hz = 0.0;
  bool operator==(const ChirpRecord& o) const;
};
Json ChirpRecordToJson(const ChirpRecord& c);
ChirpRecord ChirpRecordFromJson(const JsonReader& r);

// results.json "meso": the tuned gains, the tuner's metrics as it wrote them
// (observer_tuning::MesoTuneSummary::MetricsJson, carried and not read), the comparison with the
// baseline observers and the best filtered derivative's time constant.
struct MesoResults {
  MesoGains gains;
  std::string file;  // meso.json in the demo folder
  Json tuning = Json::object();
  observer_tuning::Comparison comparison;
  double best_filtered_derivative_tau_s = 0.0;
};
Json MesoResultsToJson(const MesoResults& m);
MesoResults MesoResultsFromJson(const JsonReader& r);

// results.json "scenarios[i].runs.<run>" and "realtime_run": one run's summary, the springs it
// realized (`vsds fidelity` on its log: the UIE-LQG runs on the simulated rig) and the summary's
// file in the demo folder.
struct DemoRun {
  bundle::RunSummary summary;
  std::optional<campaign::FidelityReport> realized_springs;
  std::string summary_file;
};
Json DemoRunToJson(const DemoRun& r);
// `path` is the run's key path ("scenarios[0].runs.lqg"), for the messages.
DemoRun DemoRunFromJson(const Json& j, const std::string& source, const std::string& path);

// The runs of each scenario, by the name results.json files them under.
inline constexpr const char* kScenarioRuns[4] = {"ideal", "uie-lqg", "lqg", "uie-lqg-fidelity"};

// results.json "scenarios[i]": one scenario's runs (kScenarioRuns order) and its linear flutter
// boundary.
struct ScenarioResults {
  std::string name;
  double airspeed_mps = 0.0;
  std::string file;  // the scenario, relative to the source tree
  DemoRun runs[4];
  analysis::FlutterResult flutter;  // step 6 (`vsds flutter`); not found until then
  const DemoRun& Run(const std::string& run) const;  // by its name in kScenarioRuns
};
Json ScenarioResultsToJson(const ScenarioResults& s);
ScenarioResults ScenarioResultsFromJson(const JsonReader& r);

// What REPORT.md is written from: the sections of results.json it reads, typed.
struct DemoResults {
  std::string vsds_version;
  double total_seconds = 0.0;
  DemoOptions options;  // RecordedOptionsFromJson
  std::vector<DemoStep> steps;
  std::vector<std::string> warnings;
  ChirpRecord chirp_validation[2];  // plunge, pitch
  DriveIdentification identification[2];
  MesoResults meso;
  SynthesisFigures synthesis[2], synthesis_fidelity[2];  // tuned.json's design, fidelity.json's
  // Content hash of controller_fidelity_friction.json (the fidelity design with the friction
  // feedforward): the report names the controller a run used by its summary's config_hash.
  std::string controller_fidelity_friction_hash;
  std::vector<ScenarioResults> scenarios;
  std::optional<DemoRun> realtime_run;                // absent: the demo skipped it
  std::optional<std::vector<CampaignCase>> campaign;  // absent: the demo skipped it
};
// `source` names the file in the messages ("results.json").
DemoResults DemoResultsFromJson(const Json& j, const std::string& source);

}  // namespace vsds::demo
