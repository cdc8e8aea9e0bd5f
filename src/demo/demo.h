#pragma once
// `vsds demo`: the whole workflow on the simulated rig, each step the same library call the CLI
// subcommand makes, every artifact written into one folder so a user can re-run any step by hand:
//   1 chirp     sim::RunChirp                both drives, airfoil restrained, + a validation chirp
//   2 identify  identify::Identify           order 2, validated on the second chirp
//   3 meso      observer_tuning::TuneMeso    for the rig's encoders at the loop rate
//   4 synthesize synthesis::Synthesize       data/designs/tuned.json weights on the new models
//   5 run       runtime::ExecuteRun          both scenarios: UIE-LQG, standard LQG, ideal springs;
//                                            plus one short real-time run for the timing figures
//   6 flutter   analysis::FindFlutterBoundary
//   7 campaign  campaign::RunSweep            both scenarios around the onset: ideal springs,
//                                            UIE-LQG (with the onset bisection) and standard LQG
//   8 report    REPORT.md + results.json + figures (src/report/plot_demo.py, python3-matplotlib)
#include <functional>
#include <string>
#include <vector>

#include "campaign/sweep.h"
#include "common/json_io.h"

namespace vsds::demo {

struct DemoOptions {
  // Output folder (created). Artifacts keep stable names, so a committed copy diffs cleanly.
  std::string out_dir = "reports/demo";
  // Source tree with data/ and src/report/plot_demo.py; "" = the tree this binary was built from.
  std::string source_dir;
  // Chirp duration per experiment: 20 s spans the 1-100 Hz log sweep with ~20 cycles in its
  // lowest octave (the rig's default); shorter runs make the slow end of the fit less certain.
  double chirp_duration_s = 20.0;
  // Closed-loop run time per scenario and controller. The LCO of case 1/2 needs ~20-30 s to grow
  // from α0 = 0.01 rad and the metrics use the last quarter, so 60 s leaves a settled window.
  double run_duration_s = 60.0;
  // One more case-1 UIE-LQG run with the real-time loop timer (`vsds run --realtime`) for the
  // report's step-time and overrun figures; 0 skips it. 5 s is 50 000 periods, enough for a
  // p99 and a worst case, and short enough to stay inside the 1000-overrun budget on a loaded VM
  // (~1 % of periods overrun here). Its motion is not used for the flutter figures.
  double realtime_run_s = 5.0;
  // The campaign step (`vsds sweep`): per scenario, runs at these multiples of the linear flutter
  // speed (the 0.8x / 0.9x damping points, 1.03-1.3x LCO points, and 0.97x so that the
  // bisection starts from a 6 % bracket), the onset bisected to `campaign_bisection_tolerance` on
  // the ideal springs and UIE-LQG; standard LQG at the factors above 1 (it suppresses flutter:
  // below the onset it has nothing to show). 60 s runs: at 1.03x the limit cycle needs ~30 s to
  // grow from the tap, and the LCO window is the last quarter.
  bool campaign = true;
  std::vector<double> campaign_factors = {0.8, 0.9, 0.97, 1.03, 1.1, 1.2, 1.3};
  double campaign_run_s = 60.0;
  // 0.2 %: the bracket's midpoint is within 0.1 % of the criterion's switch, a third of the
  // issue's 0.3 % onset agreement; 5 runs from the 0.97-1.03 bracket.
  double campaign_bisection_tolerance = 2e-3;
  // Free-decay taps per airspeed below flutter (campaign::SweepOptions::taps, its default and its
  // reasoning): the 0.8x / 0.9x damping ratios are judged on the ensemble's mean and standard
  // error.
  int campaign_taps = campaign::SweepOptions().taps;
  // Onset bisections per scenario on the simulated rig, each with its own seed
  // (campaign::SweepOptions::onset_seeds): one bisection's onset scatters by 0.1-0.3 % from seed
  // to seed (reports/bench/meso_bandwidth_onset.md), up to the 0.3 % band; 8 put the
  // standard error of the mean under 0.1 %. Cost: about 7 runs per extra seed and scenario.
  int campaign_onset_seeds = 8;
  double rate_hz = 10000.0;  // loop rate of chirp, observer, controller and runs
  uint64_t seed = 1;         // rig noise seed of the estimation chirp and the runs (+1: validation)
  // NLopt budget of the MESO tuning (global, local evaluations); the defaults of vsds meso tune.
  int meso_global_evaluations = 800;
  int meso_local_evaluations = 200;
  bool make_figures = true;  // run the plotting script (needs /usr/bin/python3 + matplotlib)
  std::string python = "/usr/bin/python3";

  bool IsValid(std::string* error) const;
};

struct DemoStep {
  std::string name;
  double seconds = 0.0;
  std::string brief;  // one line of what came out
};

struct DemoSummary {
  bool run = false;  // false: RunDemo was not called or failed before the end
  std::vector<DemoStep> steps;
  Json results = Json::object();  // what results.json holds (the report's numbers)
  std::string report_path;
  std::vector<std::string> warnings;
  double total_seconds = 0.0;
  std::string BriefReport() const;
};

// Progress lines ("[3/7] meso ... 7.4 s") go to `progress` as the steps finish (the app prints
// them). Throws InputError for bad options or data files, ComputationError when a step fails.
DemoSummary RunDemo(const DemoOptions& options,
                    const std::function<void(const std::string&)>& progress);

// Writes REPORT.md for `results` (results.json content) into out_dir. Used by RunDemo; public so
// the report can be regenerated from an existing results.json.
void WriteReport(const std::string& out_dir, const Json& results);

}  // namespace vsds::demo
