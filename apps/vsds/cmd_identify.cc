// vsds identify: chirp logs → vsds.model/1 (interfaces.md "vsds identify").
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "apps/vsds/commands.h"
#include "common/error.h"
#include "common/state_space.h"
#include "identify/identify.h"
#include "ingest/log.h"

namespace vsds::cli {
namespace {

struct IdentifyArgs {
  std::vector<std::string> logs, validate;
  // One entry per channel; one input and one output = the SISO path.
  std::vector<std::string> inputs{"u"}, outputs{"y"};
  std::string time = "t";
  double sample_time_s = 0.0;
  std::string order = "2";
  std::string time_domain = "continuous";
  std::string name = "model";
  std::string out;
  bool verbose = false;
  std::string detrend = "mean";
  int decimate = 1;
  double start_s = std::numeric_limits<double>::quiet_NaN();
  double end_s = std::numeric_limits<double>::quiet_NaN();
  double validate_start_s = std::numeric_limits<double>::quiet_NaN();
  double validate_end_s = std::numeric_limits<double>::quiet_NaN();
  double sampling_tolerance = ingest::LogSelection().sampling_tolerance;
  bool fit_d = false;
  bool allow_unstable = false;
  std::string shooting = "auto";
  int block_rows = 0;
  int segment_samples = identify::RefineOptions().segment_samples;
  // One unit for every channel, or one per channel.
  std::vector<std::string> input_units{"V"}, output_units{""};
  bool no_refine = false;
  bool single_start = false;
  bool multi_start = false;
  std::string input_delay = "0";
  double max_input_delay_s = identify::IdentifyOptions().max_input_delay_s;
};

void Run(const IdentifyArgs& a) {
  ingest::LogSelection sel;
  sel.input = a.inputs.front();
  sel.output = a.outputs.front();
  sel.time = a.time;
  sel.sample_time_s = a.sample_time_s;
  sel.sampling_tolerance = a.sampling_tolerance;
  sel.decimation = a.decimate;
  sel.window_start_s = a.start_s;
  sel.window_end_s = a.end_s;
  if (a.detrend == "none") {
    sel.detrend = ingest::Detrend::kNone;
  } else if (a.detrend == "mean") {
    sel.detrend = ingest::Detrend::kMean;
  } else if (a.detrend == "linear") {
    sel.detrend = ingest::Detrend::kLinear;
  } else {
    throw InputError("--detrend: expected none, mean or linear, got '" + a.detrend + "'");
  }
  std::string err;
  if (!sel.IsValid(&err)) throw InputError("vsds identify: " + err);

  identify::IdentifyOptions o;
  if (a.order == "auto") {
    o.auto_order = true;
  } else {
    size_t pos = 0;
    int n = 0;
    try {
      n = std::stoi(a.order, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    if (pos != a.order.size() || n < 1 || n > identify::kMaxOrder) {
      throw InputError("--order: expected an integer 1.." + std::to_string(identify::kMaxOrder) +
                       " or 'auto', got '" + a.order + "'");
    }
    o.order = n;
  }
  if (a.time_domain == "continuous") {
    o.time_domain = TimeDomain::kContinuous;
  } else if (a.time_domain == "discrete") {
    o.time_domain = TimeDomain::kDiscrete;
  } else {
    throw InputError("--time-domain: expected continuous or discrete, got '" + a.time_domain + "'");
  }
  if (a.shooting == "auto") {
    o.refinement.shooting = identify::Shooting::kAuto;
  } else if (a.shooting == "single") {
    o.refinement.shooting = identify::Shooting::kSingle;
  } else if (a.shooting == "multiple") {
    o.refinement.shooting = identify::Shooting::kMultiple;
  } else {
    throw InputError("--shooting: expected auto, single or multiple, got '" + a.shooting + "'");
  }
  o.refinement.segment_samples = a.segment_samples;
  o.subspace.block_rows = a.block_rows;
  o.fit_d = a.fit_d;
  o.allow_unstable = a.allow_unstable;
  o.refine = !a.no_refine;
  if (a.input_delay == "auto") {
    o.estimate_input_delay = true;
  } else {
    size_t pos = 0;
    double tau = -1.0;
    try {
      tau = std::stod(a.input_delay, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    if (pos != a.input_delay.size() || !(tau >= 0.0) || !std::isfinite(tau)) {
      throw InputError("--input-delay: expected a delay in seconds >= 0 or 'auto', got '" +
                       a.input_delay + "'");
    }
    o.input_delay_s = tau;
  }
  if (!(a.max_input_delay_s >= 0.0) || !std::isfinite(a.max_input_delay_s)) {
    throw InputError("--max-input-delay: expected a delay in seconds >= 0");
  }
  o.max_input_delay_s = a.max_input_delay_s;
  o.name = a.name;
  const auto units = [](const char* flag, const std::vector<std::string>& u, size_t channels,
                        const char* what) {
    if (u.size() != 1 && u.size() != channels) {
      throw InputError(std::string(flag) + ": given " + std::to_string(u.size()) + " times for " +
                       std::to_string(channels) + " " + what +
                       " (give it once for all, or once "
                       "per channel in the order of the channels)");
    }
    return [u](size_t i) { return u.size() == 1 ? u[0] : u[i]; };
  };
  const auto input_unit = units("--input-unit", a.input_units, a.inputs.size(), "inputs");
  const auto output_unit = units("--output-unit", a.output_units, a.outputs.size(), "outputs");
  o.input = {a.inputs.front(), input_unit(0)};
  o.output = {a.outputs.front(), output_unit(0)};
  const bool mimo = a.inputs.size() > 1 || a.outputs.size() > 1;
  if (mimo) {
    for (size_t i = 0; i < a.inputs.size(); ++i) o.inputs.push_back({a.inputs[i], input_unit(i)});
    for (size_t i = 0; i < a.outputs.size(); ++i)
      o.outputs.push_back({a.outputs[i], output_unit(i)});
    if (a.shooting == "multiple") {
      throw InputError("--shooting multiple: MIMO identification uses single shooting only");
    }
    if (a.allow_unstable) {
      throw InputError("--allow-unstable: MIMO identification fits stable models only");
    }
  }
  if (!o.IsValid(&err)) throw InputError("vsds identify: " + err);
  if (a.single_start && a.multi_start) {
    throw InputError("--single-start and --multi-start exclude each other");
  }
  o.multi_start = !a.single_start;
  o.force_multi_start = a.multi_start;

  ingest::LogSelection vsel = sel;  // the estimation window does not apply to validation logs
  vsel.window_start_s = a.validate_start_s;
  vsel.window_end_s = a.validate_end_s;
  if (!vsel.IsValid(&err)) throw InputError("vsds identify: validation window: " + err);
  identify::IdentifyResult r;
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
    r = identify::Identify(logs, o, validation);
  }
  SaveModel(a.out, r.model);
  std::cout << (a.verbose ? r.summary.FullReport() : r.summary.BriefReport());
  std::cout << "wrote " << a.out << "\n";
}

void AddIdentify(CLI::App& app, const char* name, const char* purpose) {
  auto args = std::make_shared<IdentifyArgs>();
  CLI::App* sub = app.add_subcommand(name, purpose);
  sub->footer(
      "Fit percent: 100*(1 - |y - yhat| / |y - mean(y)|) of the simulated output, initial state "
      "estimated by least squares on each log.\nExamples:\n"
      "  vsds identify --log chirp.csv --out plunge.json\n"
      "  vsds identify --log dryer.dat --input 1 --output 2 --sample-time 1 --time-domain "
      "discrete --order 3 --out dryer.json\n"
      "  vsds identify --log cd.dat --input 1 --input 2 --output 3 --output 4 --sample-time 1 "
      "--time-domain discrete --order 4 --out cd.json   (MIMO: fit per output)");
  sub->add_option("--log", args->logs,
                  "Estimation log (CSV, headerless .dat, .mat); repeat for "
                  "several experiments of one plant")
      ->required();
  sub->add_option("--input", args->inputs,
                  "Input column: name, or 1-based index for headerless files; repeat for several "
                  "inputs (MIMO)")
      ->capture_default_str();
  sub->add_option("--output", args->outputs,
                  "Output column: name or 1-based index; repeat for several outputs (MIMO)")
      ->capture_default_str();
  sub->add_option("--time", args->time, "Time column (seconds)")->capture_default_str();
  sub->add_option("--sample-time", args->sample_time_s,
                  "Sample time in seconds (required without a time column)");
  sub->add_option("--order", args->order, "Model order 1..8, or 'auto' (tries 1..4)")
      ->capture_default_str();
  sub->add_option("--time-domain", args->time_domain, "continuous or discrete")
      ->capture_default_str();
  sub->add_option("--validate", args->validate, "Validation log; repeatable");
  sub->add_option("--name", args->name, "Model name written into the model file")
      ->capture_default_str();
  sub->add_option("--out", args->out, "Model file to write (vsds.model/1)")->required();
  sub->add_flag("--verbose", args->verbose,
                "Full report (per-log tests, frequency response, Ceres)");
  sub->add_option("--detrend", args->detrend, "none, mean or linear (applied to each log)")
      ->capture_default_str();
  sub->add_option("--decimate", args->decimate, "Anti-aliased decimation factor")
      ->capture_default_str();
  sub->add_option("--start", args->start_s, "Use samples from this time on (s)");
  sub->add_option("--end", args->end_s, "Use samples up to this time (s)");
  sub->add_option("--validate-start", args->validate_start_s,
                  "Validation logs: use samples from this time on (s); with --end on the same "
                  "file this splits one record into estimation and validation parts");
  sub->add_option("--validate-end", args->validate_end_s,
                  "Validation logs: use samples up to this time (s)");
  sub->add_option("--sampling-tolerance", args->sampling_tolerance,
                  "Largest accepted time-stamp deviation from the uniform grid, in samples")
      ->capture_default_str();
  sub->add_flag("--fit-d", args->fit_d, "Estimate a feedthrough D (default D = 0)");
  sub->add_flag(
      "--allow-unstable", args->allow_unstable,
      "Discrete SISO models: admit unstable poles (open-loop unstable or integrating plants "
      "measured in closed loop; default: stable models only)");
  sub->add_option("--shooting", args->shooting, "auto, single or multiple")->capture_default_str();
  sub->add_option("--segment-samples", args->segment_samples, "Multiple-shooting segment length")
      ->capture_default_str();
  sub->add_option("--block-rows", args->block_rows, "Subspace block rows (0 = automatic)")
      ->capture_default_str();
  sub->add_option("--input-unit", args->input_units,
                  "Unit of the input (once for all inputs, or once per input)")
      ->capture_default_str();
  sub->add_option("--output-unit", args->output_units,
                  "Unit of the output (N, N*m; once for all outputs, or once per output)");
  sub->add_flag("--single-start", args->single_start,
                "Refine only the default subspace start (no multi-start initialization)");
  sub->add_flag("--multi-start", args->multi_start,
                "Multi-start initialization even on records over 20 000 samples (slower)");
  sub->add_flag("--no-refine", args->no_refine, "Stop after the subspace step (for comparison)");
  sub->add_option("--input-delay", args->input_delay,
                  "Input dead time in seconds (honoured in the fit and every simulation), or "
                  "'auto' to estimate it (continuous models)")
      ->capture_default_str();
  sub->add_option("--max-input-delay", args->max_input_delay_s,
                  "Largest delay --input-delay auto considers, seconds")
      ->capture_default_str();
  sub->callback([args]() { Run(*args); });
}

const CommandRegistration kRegistration{"identify", &AddIdentify};

}  // namespace
}  // namespace vsds::cli
