// The flags of `vsds identify` and the run behind them (identify_flags.h).
#include "apps/vsds/identify_flags.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "apps/vsds/enum_choice.h"
#include "common/error.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "identify/identify.h"
#include "identify/types.h"
#include "ingest/log.h"

namespace vsds::cli {
namespace {

// Largest --decimate factor: beyond 1000 a 10 kHz log keeps less than 10 Hz of bandwidth, below
// the drives' dynamics, and the anti-aliasing filter's length grows with the factor.
constexpr int kMaxLogDecimation = 1000;

// --order: an integer 1..kMaxOrder or "auto".
CLI::Validator OrderChoice() {
  return CLI::Validator(
      [](std::string& input) -> std::string {
        if (input == "auto") return std::string();
        size_t pos = 0;
        int n = 0;
        try {
          n = std::stoi(input, &pos);
        } catch (const std::exception&) {
          pos = 0;
        }
        if (pos == input.size() && n >= 1 && n <= identify::kMaxOrder) return std::string();
        return "expected an integer 1.." + std::to_string(identify::kMaxOrder) +
               " or 'auto', got '" + input + "'";
      },
      "1.." + std::to_string(identify::kMaxOrder) + "|auto");
}

// A finite number of seconds >= 0, or "auto" when allowed.
CLI::Validator Seconds(bool allow_auto) {
  return CLI::Validator(
      [allow_auto](std::string& input) -> std::string {
        if (allow_auto && input == "auto") return std::string();
        size_t pos = 0;
        double v = -1.0;
        try {
          v = std::stod(input, &pos);
        } catch (const std::exception&) {
          pos = 0;
        }
        if (pos == input.size() && v >= 0.0 && std::isfinite(v)) return std::string();
        return std::string("expected a delay in seconds >= 0") + (allow_auto ? " or 'auto'" : "") +
               ", got '" + input + "'";
      },
      allow_auto ? "SECONDS|auto" : "SECONDS");
}

// --input-unit / --output-unit: once for all channels or once per channel.
std::vector<SignalInfo> Channels(const char* flag, const std::vector<std::string>& names,
                                 const std::vector<std::string>& units, const char* what) {
  if (units.size() != 1 && units.size() != names.size()) {
    throw InputError(std::string(flag) + ": given " + std::to_string(units.size()) + " times for " +
                     std::to_string(names.size()) + " " + what +
                     " (give it once for all, or once per channel in the order of the channels)");
  }
  std::vector<SignalInfo> r;
  for (size_t i = 0; i < names.size(); ++i)
    r.push_back({names[i], units.size() == 1 ? units[0] : units[i]});
  return r;
}

// The options from the flags that are not bound directly, checked.
identify::IdentifyOptions Options(const IdentifyArgs& a, bool mimo) {
  identify::IdentifyOptions o = a.options;
  o.auto_order = a.order == "auto";
  if (!o.auto_order) o.order = std::stoi(a.order);  // checked by OrderChoice
  o.estimate_input_delay = a.input_delay == "auto";
  if (!o.estimate_input_delay) o.input_delay_s = std::stod(a.input_delay);  // checked by Seconds
  o.refine = !a.no_refine;
  const std::vector<SignalInfo> inputs =
      Channels("--input-unit", a.inputs, a.input_units, "inputs");
  const std::vector<SignalInfo> outputs =
      Channels("--output-unit", a.outputs, a.output_units, "outputs");
  o.input = inputs.front();
  o.output = outputs.front();
  if (mimo) {
    o.inputs = inputs;
    o.outputs = outputs;
    if (o.refinement.shooting == identify::Shooting::kMultiple) {
      throw InputError("--shooting multiple: MIMO identification uses single shooting only");
    }
    if (o.allow_unstable) {
      throw InputError("--allow-unstable: MIMO identification fits stable models only");
    }
  }
  std::string err;
  if (!o.IsValid(&err)) throw InputError("vsds identify: " + err);
  if (a.single_start && a.multi_start) {
    throw InputError("--single-start and --multi-start exclude each other");
  }
  o.multi_start = !a.single_start;
  o.force_multi_start = a.multi_start;
  return o;
}

}  // namespace

identify::IdentifyResult RunIdentify(const IdentifyArgs& a, const std::vector<ArrayLog>& arrays,
                                     const std::vector<ArrayLog>& array_validation) {
  ingest::LogSelection sel = a.selection;
  sel.input = a.inputs.front();
  sel.output = a.outputs.front();
  std::string err;
  if (!sel.IsValid(&err)) throw InputError("vsds identify: " + err);
  const bool mimo = a.inputs.size() > 1 || a.outputs.size() > 1;
  const identify::IdentifyOptions o = Options(a, mimo);
  ingest::LogSelection vsel = sel;  // the estimation window does not apply to validation logs
  vsel.window_start_s = a.validate_start_s;
  vsel.window_end_s = a.validate_end_s;
  if (!vsel.IsValid(&err)) throw InputError("vsds identify: validation window: " + err);
  if (a.logs.empty() && arrays.empty()) throw InputError("vsds identify: --log is required");
  identify::IdentifyResult r;
  if (mimo && (!arrays.empty() || !array_validation.empty())) {
    throw InputError("vsds identify: logs given as arrays are SISO (one input, one output)");
  }
  if (mimo) {
    std::vector<identify::MimoLog> logs, validation;
    for (const auto& path : a.logs)
      logs.push_back(identify::LoadMimoLog(path, sel, a.inputs, a.outputs));
    for (const auto& path : a.validate) {
      validation.push_back(identify::LoadMimoLog(path, vsel, a.inputs, a.outputs));
    }
    r = identify::IdentifyMimo(logs, o, validation);
  } else {
    std::vector<ingest::Log> logs, validation;
    for (const auto& path : a.logs) logs.push_back(ingest::LoadLog(path, sel));
    for (const auto& path : a.validate) validation.push_back(ingest::LoadLog(path, vsel));
    for (const ArrayLog& l : arrays) {
      logs.push_back(ingest::MakeLog(l.label, l.u, l.y, l.sample_time_s, sel));
    }
    for (const ArrayLog& l : array_validation) {
      validation.push_back(ingest::MakeLog(l.label, l.u, l.y, l.sample_time_s, vsel));
    }
    r = identify::Identify(logs, o, validation);
  }
  if (!a.out.empty()) SaveModel(a.out, r.model);
  return r;
}

namespace {

// The estimation logs and their columns.
void AddLogFlags(CLI::App* sub, IdentifyArgs* args, bool out_required) {
  sub->add_option("--log", args->logs,
                  "Estimation log (CSV, headerless .dat, .mat); repeat for "
                  "several experiments of one plant")
      ->required(out_required);
  sub->add_option("--input", args->inputs,
                  "Input column: name, or 1-based index for headerless files; repeat for several "
                  "inputs (MIMO)")
      ->capture_default_str();
  sub->add_option("--output", args->outputs,
                  "Output column: name or 1-based index; repeat for several outputs (MIMO)")
      ->capture_default_str();
  sub->add_option("--time", args->selection.time, "Time column (seconds)")->capture_default_str();
  sub->add_option("--sample-time", args->selection.sample_time_s,
                  "Sample time in seconds (required without a time column)");
}

// The model structure: order and time domain.
void AddModelFlags(CLI::App* sub, IdentifyArgs* args) {
  sub->add_option("--order", args->order, "Model order 1..8, or 'auto' (tries 1..4)")
      ->check(OrderChoice())
      ->capture_default_str();
  sub->add_option("--time-domain", args->options.time_domain,
                  "continuous or discrete (default continuous)")
      ->transform(EnumChoice(identify::kTimeDomains, TimeDomainName));
}

// The validation logs, the model file written and the report's detail.
void AddValidationAndOutputFlags(CLI::App* sub, IdentifyArgs* args, bool out_required) {
  sub->add_option("--validate", args->validate, "Validation log; repeatable");
  sub->add_option("--name", args->options.name, "Model name written into the model file")
      ->capture_default_str();
  sub->add_option("--out", args->out, "Model file to write (vsds.model/1)")->required(out_required);
  sub->add_flag("--verbose", args->verbose,
                "Full report (per-log tests, frequency response, Ceres)");
}

// What each log goes through before the fit: detrending, decimation, time windows, the
// sampling-grid check.
void AddPreprocessingFlags(CLI::App* sub, IdentifyArgs* args) {
  sub->add_option("--detrend", args->selection.detrend,
                  "none, mean or linear (applied to each log; default mean)")
      ->transform(EnumChoice(identify::kDetrends, ingest::DetrendName));
  sub->add_option("--decimate", args->selection.decimation, "Anti-aliased decimation factor")
      ->check(CLI::Range(1, kMaxLogDecimation))
      ->capture_default_str();
  sub->add_option("--start", args->selection.window_start_s, "Use samples from this time on (s)");
  sub->add_option("--end", args->selection.window_end_s, "Use samples up to this time (s)");
  sub->add_option("--validate-start", args->validate_start_s,
                  "Validation logs: use samples from this time on (s); with --end on the same "
                  "file this splits one record into estimation and validation parts");
  sub->add_option("--validate-end", args->validate_end_s,
                  "Validation logs: use samples up to this time (s)");
  sub->add_option("--sampling-tolerance", args->selection.sampling_tolerance,
                  "Largest accepted time-stamp deviation from the uniform grid, in samples")
      ->capture_default_str();
}

// The fit itself: feedthrough, stability, shooting, subspace rows, loss and noise model.
void AddFitFlags(CLI::App* sub, IdentifyArgs* args) {
  CLI::Option* fit_d = sub->add_flag(
      "--fit-d", args->options.fit_d,
      "Estimate a feedthrough D (default: D = 0 unless the score test at the D = 0 fit "
      "finds it significant)");
  sub->add_flag_callback(
         "--no-fit-d", [args] { args->options.test_feedthrough = false; },
         "D = 0 without the feedthrough test")
      ->excludes(fit_d);
  sub->add_flag(
      "--allow-unstable", args->options.allow_unstable,
      "Discrete SISO models: admit unstable poles (open-loop unstable or integrating plants "
      "measured in closed loop; default: stable models only)");
  sub->add_option("--shooting", args->options.refinement.shooting,
                  "auto, single or multiple (default auto)")
      ->transform(EnumChoice(identify::kShootings, identify::ShootingToString));
  sub->add_option("--segment-samples", args->options.refinement.segment_samples,
                  "Multiple-shooting segment length")
      ->capture_default_str();
  sub->add_option("--block-rows", args->options.subspace.block_rows,
                  "Subspace block rows (0 = automatic)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--robust-loss", args->options.refinement.robust_loss,
                  "Loss on each output residual of the refinement: none, huber or cauchy "
                  "(default none); its scale comes from the MAD of the residuals, so a few "
                  "glitches cannot decide the model (SISO)")
      ->transform(EnumChoice(identify::kRobustLosses, identify::RobustLossToString));
  sub->add_option("--noise-model", args->options.noise_model,
                  "output-error (default: the simulation error) or innovations (prediction "
                  "error with a jointly estimated Kalman gain, for closed-loop or coloured-noise "
                  "data; SISO)")
      ->transform(EnumChoice(identify::kNoiseModels, identify::NoiseModelToString));
}

// The units written into the model.
void AddUnitFlags(CLI::App* sub, IdentifyArgs* args) {
  sub->add_option("--input-unit", args->input_units,
                  "Unit of the input (once for all inputs, or once per input)")
      ->capture_default_str();
  sub->add_option("--output-unit", args->output_units,
                  "Unit of the output (N, N*m; once for all outputs, or once per output)");
}

// Which starting points are refined (or none).
void AddStartFlags(CLI::App* sub, IdentifyArgs* args) {
  sub->add_flag("--single-start", args->single_start,
                "Refine only the default subspace start (no multi-start initialization)");
  sub->add_flag("--multi-start", args->multi_start,
                "Multi-start initialization even on records over 20 000 samples (slower)");
  sub->add_flag("--no-refine", args->no_refine, "Stop after the subspace step (for comparison)");
}

// The input dead time: given, or estimated up to a bound.
void AddDelayFlags(CLI::App* sub, IdentifyArgs* args) {
  sub->add_option("--input-delay", args->input_delay,
                  "Input dead time in seconds (honoured in the fit and every simulation), or "
                  "'auto' to estimate it (continuous models)")
      ->check(Seconds(true))
      ->capture_default_str();
  sub->add_option("--max-input-delay", args->options.max_input_delay_s,
                  "Largest delay --input-delay auto considers, seconds")
      ->check(Seconds(false))
      ->capture_default_str();
}

}  // namespace

void AddIdentifyFlags(CLI::App* sub, IdentifyArgs* args, bool out_required) {
  sub->footer(
      "Fit percent: 100*(1 - |y - yhat| / |y - mean(y)|) of the simulated output, initial state "
      "estimated by least squares on each log.\nExamples:\n"
      "  vsds identify --log chirp.csv --out plunge.json\n"
      "  vsds identify --log dryer.dat --input 1 --output 2 --sample-time 1 --time-domain "
      "discrete --order 3 --out dryer.json\n"
      "  vsds identify --log cd.dat --input 1 --input 2 --output 3 --output 4 --sample-time 1 "
      "--time-domain discrete --order 4 --out cd.json   (MIMO: fit per output)");
  AddLogFlags(sub, args, out_required);
  AddModelFlags(sub, args);
  AddValidationAndOutputFlags(sub, args, out_required);
  AddPreprocessingFlags(sub, args);
  AddFitFlags(sub, args);
  AddUnitFlags(sub, args);
  AddStartFlags(sub, args);
  AddDelayFlags(sub, args);
}

identify::IdentifyResult IdentifyWithFlags(const std::vector<std::string>& flags, std::string* out,
                                           const std::vector<ArrayLog>& logs,
                                           const std::vector<ArrayLog>& validation) {
  IdentifyArgs args;
  CLI::App app("vsds identify", "identify");
  AddIdentifyFlags(&app, &args, false);
  std::vector<std::string> reversed(flags.rbegin(), flags.rend());  // CLI11's order for parse()
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw InputError(std::string("vsds identify: ") + e.what());
  }
  if (out != nullptr) *out = args.out;
  return RunIdentify(args, logs, validation);
}

}  // namespace vsds::cli
