#pragma once
// The typed sections of the demo's results.json that are not stage reports already: the drive
// identification against the rig's truth, the synthesized loops' figures and the campaign's
// per-point figures. Each struct has its one JSON writer and its one reader here (same key names,
// one place): RunDemo writes results.json through the writers, WriteReport reads it through the
// readers, so a renamed or missing key is an InputError naming the key and the file, never "nan".
// The runs are bundle::RunSummary (bundle/run_summary.h, its own writer and reader).
// A number the writer stores as null (a non-finite value: an infinite gain margin) reads back as
// NaN, which the report prints as "n/a"; a missing key is an error.
#include <optional>
#include <string>
#include <vector>

#include "common/json_io.h"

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

// The flutter mode fitted at one campaign point (campaign::ModeEstimate).
struct CampaignMode {
  double frequency_hz = 0.0, frequency_std_hz = 0.0;
  double damping_ratio = 0.0, damping_std = 0.0;
  bool operator==(const CampaignMode& o) const;
};
// The linear model's flutter mode at that airspeed.
struct CampaignLinearMode {
  double frequency_hz = 0.0, damping_ratio = 0.0;
  bool operator==(const CampaignLinearMode& o) const;
};

// One rig's run at one campaign airspeed.
struct CampaignPointFigures {
  bool sustained = false, lco = false;
  double h_amplitude_m = 0.0, alpha_amplitude_rad = 0.0, lco_frequency_hz = 0.0;
  double residual_alpha_rms_rad = 0.0;
  std::optional<CampaignMode> flutter_mode;               // null: the fit found none
  std::optional<CampaignLinearMode> linear_flutter_mode;  // absent: the linear model has none
  bool operator==(const CampaignPointFigures& o) const;
};

// The onset of one rig's sweep.
struct CampaignOnset {
  std::optional<double> bisection;  // null: not found
  double bracket_low_mps = 0.0, bracket_high_mps = 0.0;
  std::string bisection_note;
  std::optional<double> extrapolation;  // null: not found
  std::string extrapolation_note;
  bool operator==(const CampaignOnset& o) const;
};

// One airspeed of the campaign: a point per rig, null where that rig's sweep has none.
struct CampaignPointRow {
  double factor = 0.0, airspeed_mps = 0.0;
  std::optional<CampaignPointFigures> ideal, uie_lqg, lqg;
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

}  // namespace vsds::demo
