#pragma once
// `vsds sweep`: a flutter-test campaign on one rig. For a scenario and a list of airspeeds, one
// seeded run per airspeed on the rig under test and, when that rig is simulated, on the ideal
// springs beside it (the reference a physical spring would give), measured the same way on both:
//   * below flutter: the free-decay modal fit after the tap (modal_fit.h), the residual motion;
//   * above flutter: the LCO amplitudes of h and α and the LCO frequency (analysis/lco.h);
//   * the onset speed: bisection on the LCO criterion between the grid's last airspeed without an
//     LCO and its first with one, cross-checked by extrapolating the subcritical damping ratio of
//     the flutter mode to zero (flutter-test practice);
//   * beside each: the linear prediction of the ideal springs (analysis/flutter.h, the
//     eigenvalues of sim::LinearizeAboutEquilibrium at that airspeed).
// Below flutter, each grid airspeed gets a tap ensemble: `taps` free decays, tap k with the seed
// TapSeed(seed, k) (tap 0 is the grid run itself), and the flutter mode's mean and standard error
// over them (EnsembleFigures). Runs go over a thread pool (parallel.h); every run's seed is fixed
// by its airspeed and tap, so the result does not depend on --jobs. The format of the JSON and CSV
// is in src/campaign/README.md (vsds.sweep/1).
#include <algorithm>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "campaign/modal_fit.h"
#include "common/json_io.h"
#include "control/controller_kind.h"
#include "sim/scenario.h"

namespace vsds::campaign {

// "12:0.5:16" (start:step:stop, inclusive within step/1000) or "13,14.5,15" -> airspeeds in m/s,
// ascending. InputError naming `what` for anything else (empty, non-numeric, step <= 0,
// non-positive speeds, more than kMaxAirspeeds, duplicates).
constexpr int kMaxAirspeeds = 1000;
constexpr int kMaxTaps = 100;  // SweepOptions::taps
std::vector<double> ParseAirspeeds(const std::string& text, const std::string& what);

struct SweepOptions {
  std::string config_path;        // vsds.controller/1
  std::string scenario_path;      // vsds.scenario/1: airfoil, laws, tap; its airspeed is replaced
  std::vector<double> airspeeds;  // m/s, ascending
  std::string rig = "sim";        // sim, ideal or udp://... (a bundle backend)
  std::string rig_params_path;    // vsds.rig/1 for the simulated rig ("" = default)
  control::ControllerKind controller = control::ControllerKind::kUieLqg;
  double duration_s = 60.0;  // RUNNING time per run (the LCO metrics use its last quarter)
  uint64_t seed = 1;         // every run's rig noise seed
  int jobs = 0;              // workers; 0 = one per core
  // Compare with the ideal springs (default: when the rig is the simulated one).
  std::optional<bool> with_ideal;
  std::string out_dir;  // sweep.json, sweep.csv and the per-airspeed scenario files
  // Bisection on the LCO criterion inside the grid's bracket, until the bracket is below this
  // relative width. 1e-3: a third of the 0.3 % onset agreement the issue asks for, so the
  // bisection's resolution is not what decides it; about 7 runs from a 0.5 m/s grid at 14 m/s.
  bool bisect = true;
  double bisection_relative_tolerance = 1e-3;
  int max_bisection_runs = 12;
  // Bisection chains per seed-dependent rig (the ideal springs' runs do not depend on the seed:
  // one chain). Chain j runs with the seed TapSeed(seed, j); chain 0 is the grid's own seed and
  // its bisection is RigSweep::bisection, as with 1. A chain j > 0 first re-runs the grid
  // bracket's two ends with its seed, and bisects only when they still bracket. Why: near the
  // onset the simulated rig's dry friction and quantization keep a small oscillation whose
  // amplitude depends on the noise, and the bisected onset scatters by 0.1-0.3 % (one standard
  // deviation) from seed to seed on the default rig (reports/bench/meso_bandwidth_onset.md),
  // up to the 0.3 % band; one chain cannot judge that band, the mean of 8 (standard
  // error under 0.1 %) can.
  int onset_seeds = 1;
  // The onset criterion's decay bound (SustainedOscillation). 0.02: a decaying tap passes it only
  // when ζ < ln(1/0.98) / (ω T/2), 2.4e-4 for the 1.8 Hz flutter mode over the 7.5 s half
  // window of a 60 s run; LcoOptions' 10 % would pass ζ up to 1.2e-3 and put the onset 0.3 %
  // low on the ideal springs (measured on case 1).
  double max_decay = 0.02;
  // Subcritical points (highest airspeeds with a valid modal fit and no LCO) in the straight-line
  // extrapolation of the flutter mode's damping ratio to zero. 3: the fewest that show whether
  // the curve is straight, near enough to the onset that it is.
  int extrapolation_points = 3;
  // Taps per grid airspeed below flutter (the first is the grid run). One tap's damping ratio
  // scatters by 1.6-6 % (relative, one standard deviation) across seeds on the default rig, its
  // frequency by 0.1-0.3 % (reports/bench/subcritical_fid.md): 8 taps put the standard error of
  // the mean damping at 0.6-2.1 %, a fifth of the 10 % damping band at worst, and of the
  // frequency at about 0.1 %, a tenth of its 1 % band. 1 = no ensemble runs (the grid run alone).
  int taps = 8;
  // RUNNING time of taps 2..N, and the record every tap's fit is made over (tap 0's, the grid
  // run's, cut to it), at most duration_s. 30 s: a free decay needs the fit window
  // (ModalFitOptions::window_s, 20 s from the release) and a last quarter of residual motion after
  // it (22.5-30 s) for the window's floor, not the 60 s an LCO needs to settle; half the cost.
  double tap_duration_s = 30.0;
  double TapDuration() const { return std::min(tap_duration_s, duration_s); }
  // The tap sized to the encoders: the scenario's initial state scaled (positions and rates by
  // one factor) so that its largest displacement, in encoder counts of the rig of
  // rig_params_path (the default rig when empty; the same counts for the ideal springs and a
  // remote rig, so every rig gets the same tap), is tap_counts counts. 0 = the scenario's state
  // as written. Why: a VSDS realizes its law on the encoder's counts, so a decay is a measure of
  // the law only while it spans counts. The scenarios' 0.01 rad is 16 pitch counts; at 0.8 x the
  // onset the flutter mode (zeta ~0.19) falls below one count in ~1.3 s, where the realized
  // spring is the staircase, and taps of the same controller then fit zeta 0.20 or 0.40 by seed
  // (reports/bench/tap_resolution.md). 32 counts: the tap spans 2 x 32 = 2^6 levels, a
  // quantization SNR of 6.02 * 6 + 1.76 = 37.9 dB (a lab sizes a flutter test's excitation well
  // above the sensor's resolution), and ln 32 = 3.5 e-folds of decay before one count, about 3
  // periods at zeta 0.19 and 1.7 Hz. Its cost: 32 pitch counts are 0.020 rad, where case 1's
  // cubic pitch spring adds 3/4 k2 A^2 / k0 = 3 % stiffness at the release and less as the tap
  // decays; the ideal springs' fitted mode at 0.8 x moves by < 0.1 % against the 16-count tap's,
  // and at 0.965 x it lies 0.2 % (frequency) and 1.4 % (damping) off the linearization.
  double tap_counts = 32.0;
  ModalFitOptions modal;
  bool IsValid(std::string* error) const;
};

// The linear prediction of the ideal springs at one airspeed: the eigenvalues of the linearized
// airfoil as modes (SortModes order; the std fields are 0), and which one flutters.
struct LinearModes {
  std::vector<ModeEstimate> modes;
  int flutter_mode = -1;  // the least damped complex pair (-1: none)
};
LinearModes LinearModesAt(const sim::Scenario& scenario, double airspeed_mps);
LinearModes LinearModesAt(const std::string& scenario_path, double airspeed_mps);

// The onset criterion: over the last quarter of the run (analysis/lco.h's window), the α amplitude
// is at least LcoOptions::min_alpha_amplitude_rad (5e-3 rad: drive noise alone keeps α moving by
// 1-2e-3 rad on the simulated rig), it spans at least LcoOptions::min_cycles cycles, and it does
// not decay: second half / first half >= 1 − max_decay (growing oscillations count: flutter that
// has not yet saturated). Near a Hopf point the transient is slow on both sides (a tap decays
// slowly below the onset, approaches its small limit cycle slowly above it); this bound makes
// the ambiguous band narrow and about symmetric around the onset.
struct LcoMetricsView {
  double alpha_amplitude_rad, amplitude_ratio;
  int cycles;
};
bool SustainedOscillation(const LcoMetricsView& m, double max_decay);

// The flutter mode of one run as a campaign reports it: fitted to the free decay, with the
// fit's standard deviations (ModeEstimate, the fit's own mode, holds the eigenvalue as well).
struct FlutterModeFigures {
  double frequency_hz = 0.0, frequency_std_hz = 0.0;
  double damping_ratio = 0.0, damping_std = 0.0;
  bool operator==(const FlutterModeFigures& o) const;
};
// The linear model's flutter mode at that airspeed.
struct LinearModeFigures {
  double frequency_hz = 0.0, damping_ratio = 0.0;
  bool operator==(const LinearModeFigures& o) const;
};

// The flutter mode over the tap ensemble of one airspeed: the mean of the taps' fitted flutter
// modes, their sample standard deviation (the tap-to-tap scatter) and the standard error of the
// mean (scatter / sqrt(fitted)). `deterministic`: the rig ignores the seed (the ideal springs),
// so every tap would repeat the grid run; it is run once and its scatter and standard error are
// 0 by construction. With fewer than 2 fitted taps on a seeded rig scatter and standard error
// are NaN (null in JSON).
struct EnsembleFigures {
  int taps = 0;    // taps run (or represented, when deterministic)
  int fitted = 0;  // taps with a fitted flutter mode: the statistics are over these
  bool deterministic = false;
  double frequency_hz = 0.0, frequency_scatter_hz = 0.0, frequency_standard_error_hz = 0.0;
  double damping_ratio = 0.0, damping_scatter = 0.0, damping_standard_error = 0.0;
  bool operator==(const EnsembleFigures& o) const;
};

// The rig's ensemble over the ideal springs' at one airspeed, with standard errors propagated to
// first order from the two means' (independent): u(a/b) = (a/b) sqrt((u_a/a)^2 + (u_b/b)^2).
struct EnsembleRatio {
  double frequency = 0.0, frequency_standard_error = 0.0;
  double damping = 0.0, damping_standard_error = 0.0;
};
EnsembleRatio RatioOfEnsembles(const EnsembleFigures& rig, const EnsembleFigures& ideal);

// Tap k's rig noise seed: tap 0 is the sweep's seed (the grid run), later taps a SplitMix64 hash
// of (seed, k): reproducible, distinct for distinct k, and independent of the order runs finish.
uint64_t TapSeed(uint64_t seed, int tap);

// What one run of a sweep measured, the figures a campaign is read by: the oscillation over the
// last quarter (analysis/lco.h's window), the onset criterion on it, what is left of the α motion,
// and the flutter mode fitted beside the linear model's. The sweep decides its onsets and writes
// its CSV from them; the demo's results.json holds them per airspeed through the one writer and
// reader below (the same key names).
struct PointFigures {
  // The onset criterion: a sustained oscillation (SustainedOscillation).
  bool sustained = false;
  bool lco = false;  // LcoMetrics::lco (analysis/lco.h): a settled limit cycle
  double h_amplitude_m = 0.0, alpha_amplitude_rad = 0.0, lco_frequency_hz = 0.0;
  // RMS of α about its mean over the last quarter: what is left of the motion.
  double residual_alpha_rms_rad = 0.0;
  // The fitted flutter mode: the fit's oscillatory mode nearest the linear flutter mode (none:
  // no fit, above flutter, or no oscillatory mode in it).
  std::optional<FlutterModeFigures> flutter_mode;
  std::optional<LinearModeFigures> linear_flutter_mode;  // none: the linear model has none
  // The tap ensemble (grid points below flutter with at least one fitted tap; none otherwise).
  std::optional<EnsembleFigures> ensemble;
  bool operator==(const PointFigures& o) const;
};
// {"sustained", "lco", "h_amplitude_m", "alpha_amplitude_rad", "lco_frequency_hz",
//  "residual_alpha_rms_rad", "flutter_mode": {"frequency_hz", "frequency_std_hz",
//  "damping_ratio", "damping_std"} or null, and "linear_flutter_mode": {"frequency_hz",
//  "damping_ratio"} only when there is one, "ensemble": {"taps", "fitted", "deterministic",
//  "frequency_hz", "frequency_scatter_hz", "frequency_standard_error_hz", "damping_ratio",
//  "damping_scatter", "damping_standard_error"} only when there is one}. The reader throws
//  InputError naming the key path.
Json PointFiguresToJson(const PointFigures& figures);
PointFigures PointFiguresFromJson(const JsonReader& r);

// One tap of an ensemble: its seed and what its free decay gave (tap 0 is the grid run).
struct TapFit {
  uint64_t seed = 0;
  std::string final_state;
  bool sustained = false;
  std::optional<FlutterModeFigures> flutter_mode;  // none: `failure` says why
  std::string failure;
  // The tap's decay fit per output (h, alpha; ModalFit::fit_percent_*): a channel that fits
  // poorly is one the tap barely moves against the rig's residual motion.
  double fit_percent_h = 0.0, fit_percent_alpha = 0.0;
};

struct SweepPoint {
  std::string rig;
  int tap = 0;    // the tap this run is (ensemble runs; grid and bisection runs are tap 0)
  int chain = 0;  // the onset chain of a bisection run (SweepOptions::onset_seeds)
  double airspeed_mps = 0.0;
  bool bisection = false;  // a bisection run (not a grid point)
  std::string final_state;
  PointFigures figures;
  double amplitude_ratio = 0.0;   // LcoMetrics::amplitude_ratio
  double residual_h_rms_m = 0.0;  // RMS of h about its mean over the last quarter
  double tracking_nrmse_percent[2] = {0.0, 0.0};
  ModalFit fit;  // fitted when no sustained oscillation (below flutter); else "above flutter"
  // The fit's oscillatory mode nearest the linear flutter mode (-1: none); figures.flutter_mode
  // is that mode's figures.
  int fit_flutter_mode = -1;
  LinearModes linear;
  // The ensemble's taps, tap 0 first (grid points below flutter, when SweepOptions::taps > 1);
  // tap 0 is this run fitted over the taps' record (SweepOptions::tap_duration_s).
  std::vector<TapFit> taps;
};

struct OnsetEstimate {
  bool found = false;
  std::string method;  // "bisection" or "damping extrapolation"
  std::string note;    // why not found, or the bracket / points used
  double speed_mps = 0.0;
  double bracket_low_mps = 0.0, bracket_high_mps = 0.0;  // bisection: last no-LCO, first LCO
  int runs = 0;                                          // bisection runs
  std::vector<double> points_mps;                        // extrapolation: airspeeds used
};

// The bisection over SweepOptions::onset_seeds chains: each chain's estimate (chain 0 is
// RigSweep::bisection) and the mean, sample standard deviation and standard error of the found
// ones. deterministic: a rig whose runs ignore the seed (one chain, scatter 0).
struct OnsetEnsemble {
  struct Chain {
    uint64_t seed = 0;
    OnsetEstimate bisection;
  };
  std::vector<Chain> chains;
  bool deterministic = false;
  int found = 0;
  double mean_mps = 0.0, scatter_mps = 0.0, standard_error_mps = 0.0;  // NaN spread: < 2 found
};

struct RigSweep {
  std::string rig;
  OnsetEstimate bisection, extrapolation;
  // Every chain (one when onset_seeds is 1 or the rig ignores the seed): chains[0] is `bisection`.
  OnsetEnsemble onset_ensemble;
};

struct SweepResult {
  std::string scenario_name;
  double linear_flutter_speed_mps = 0.0, linear_flutter_frequency_hz = 0.0;
  bool linear_flutter_found = false;
  std::vector<RigSweep> rigs;
  std::vector<SweepPoint> points;  // grid and bisection runs, by rig then airspeed
  double seconds = 0.0;
  std::string BriefReport() const;
};

// Runs the sweep and writes out_dir/sweep.json and out_dir/sweep.csv. Progress lines go to
// `progress` (may be called from worker threads, never concurrently). InputError for bad options
// or files (before any run), ComputationError when a run fails.
SweepResult RunSweep(const SweepOptions& options,
                     const std::function<void(const std::string&)>& progress);

Json SweepToJson(const SweepOptions& options, const SweepResult& result);
std::string SweepToCsv(const SweepResult& result);

}  // namespace vsds::campaign
