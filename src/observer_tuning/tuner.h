#pragma once
// Automatic tuning of the MESO gains with NLopt (`vsds meso tune`).
//
// Problem: minimize the mean relative RMS velocity error (%) over the tuning motions and both DOFs
// (EvaluationSet::TuningObjective) over x = log10([p1, p2, p3]) in a box, subject to
//   g_stab:  slowest linearized pole decays at ≥ min_decay_rate_rad_s (the exact discretization
//   maps
//            it to |z| = exp(−σ T) < 1, so this is the discrete stability margin as well);
//   g_lag:   phase lag of the discrete linearized observer ≤ max_phase_lag_deg at 2, 2.5 and 3 Hz;
//   g_gain:  |gain − 1| of the same response ≤ max_gain_error_percent at 2, 2.5 and 3 Hz (the
//            reference c q̂̇ carries the velocity's gain error into the realized damping 1:1);
//   g_noise: RMS velocity at standstill (count toggling) ≤ max_standstill_noise_counts_per_s on
//   both DOFs; g_ref:   (optional, off by default) on every tuning motion and DOF, the relative RMS
//   error is no
//            larger than that of a reference observer (the source's hand-tuned gains): the tuned
//            gains must not trade one regime (e.g. low speed) for another.
// The velocity scored (objective, g_lag, g_gain, g_noise, g_ref) is the set's: with
// EvaluationOptions::velocity_gain_correction_hz > 0 the MESO's velocity through the runtime
// loop's gain correction (common/velocity_gain_correction.h), the one the virtual law uses when
// the design sets velocity_gain_correction_hz; g_lag and g_gain then come from
// CorrectedMesoVelocityResponse. The correction removes most of the in-band gain error p1 ω²/p3
// that g_gain otherwise forces small (the raw-tuned gains sit on that bound and on g_noise).
// Search in log-space because the p's span decades and the objective is smooth in log p (the
// coordinates are log10 p1 and the log10 ratios p2/p1, p3/p1: MesoTuneOptions::search_lower).
// Stage 1 (global): CRS2 with local mutation (seeded) or DIRECT-L, neither of which takes
// nonlinear constraints, on the objective plus an exact-penalty term on the normalized violations.
// Stage 2 (local polish): COBYLA from the global best with the constraints as real inequality
// constraints. The result is the best feasible point seen in either stage; with none feasible the
// tuner throws ComputationError saying which constraint could not be met.
#include <Eigen/Dense>
#include <cstdint>
#include <string>

#include "common/json_io.h"
#include "observer/meso.h"
#include "observer/meso_file.h"
#include "observer_tuning/evaluation.h"

namespace vsds::observer_tuning {

// The global stage's NLopt algorithm: "crs2" (CRS2-LM, the default) or "direct" (DIRECT-L), the
// names of `vsds meso tune --global-algorithm`.
enum class GlobalAlgorithm { kCrs2, kDirect };
constexpr GlobalAlgorithm kGlobalAlgorithms[] = {GlobalAlgorithm::kCrs2, GlobalAlgorithm::kDirect};
const char* ToString(GlobalAlgorithm a);
bool StringToGlobalAlgorithm(const std::string& name, GlobalAlgorithm* a);

struct MesoTuneOptions {
  // Rate, encoder, noise: the conditions the gains are tuned for.
  EvaluationOptions evaluation;
  // Upper bound on the phase lag of the velocity estimate at 2-3 Hz (the flutter band). The
  // source's hand-tuned gains lag 2.9° at 2 Hz and 4.6° at 3 Hz; 1° keeps the observer's share of
  // the 4° budget of system.md section 6 small.
  double max_phase_lag_deg = 1.0;
  // Upper bound on the velocity estimate's gain error at 2-3 Hz, in %. The linearized MESO's
  // velocity response is (p2 s + p3) / (s³ + p1 s² + p2 s + p3) ≈ 1 + p1 ω² / p3 at low ω, so a
  // wide-p1, lightly damped tuning overshoots in the flutter band: without this bound the tuner
  // chose gains 1.3 % high at 2 Hz and 3 % at 3 Hz, which the virtual law's c q̂̇ turns into as
  // much extra damping on both DOFs (measured 1.2 % at 1.9 Hz on the ideal rig, the reference
  // against the true state), and the VSDS's onset moved up. 0.5 % is the tightest bound the
  // standstill-noise bound leaves feasible with the default encoder (0.25 % has no feasible point
  // in the search box); the damping error then stays at or below 0.2 % at 2 Hz.
  double max_gain_error_percent = 0.5;
  // Upper bound on the RMS velocity estimate of an encoder toggling between two counts at rest, in
  // counts/s (plunge: × 41.5 µm, pitch: × 0.63 mrad with the default encoder). 50 counts/s is
  // 2 mm/s on the plunge (0.03 N of c_h ḣ with c_h = 14 kg/s) and 31 mrad/s on the pitch
  // (1.3 mN·m with c_α = 0.042): force-reference chatter at rest well below the transducer's noise.
  double max_standstill_noise_counts_per_s = 50.0;
  // Minimum decay rate of the slowest linearized pole (rad/s): a margin against the slow,
  // nearly-uncontrollable pole the hand-tuned gains have (−4 rad/s), which makes the estimate
  // drift after any disturbance.
  double min_decay_rate_rad_s = 10.0;
  // Minimum damping ratio −Re λ / |λ| of every linearized pole; 0: off (the default, the old
  // tuning bit for bit). With the velocity gain correction the band bounds no longer limit how
  // narrow the observer gets, and the default optimum is a lightly damped pair on the decay bound
  // whose resonance the corrected velocity keeps (README). A decay bound of a few hundred rad/s
  // damps it too, but its feasible set closes to a cusp at the triple pole (the bandwidth
  // observer at −σ), which the search does not reach; a damping bound is a wedge in the pole
  // plane with an interior.
  double min_damping_ratio = 0.0;
  // Require no tuning motion (and DOF) to be scored worse than with `reference` gains. Without it
  // the mean objective trades the low-speed motions (where a narrow, laggy observer wins) for the
  // fast ones. With the default encoder this constraint is infeasible together with a phase-lag
  // bound below ~4° (measured: lag ≤ 2.5° and no-worse-than-hand-tuned have no common point), so
  // it is off by default and documented as the conservative alternative (README).
  bool no_worse_than_reference = false;
  observer::MesoParams reference = HandTunedMesoGains();
  // Search box in x = [log10 p1, log10(p2/p1), log10(p3/p1)]. The linearized observer is p1's
  // fast pole times the pair s² + (p2/p1) s + p3/p1 (for large p1), and the band bounds depend on
  // the ratios (gain error ≈ p1 ω²/p3), so in these coordinates the feasible set is a slab along
  // p1 that a global search finds with a few hundred evaluations; in log10 [p1, p2, p3] it was a
  // thin tube (p2 ≈ 130 p1, p3 ≈ 7e4 p1) that CRS2 missed for some seeds even with 400. The
  // discretization is exact at any p, so the box only bounds the bandwidth: p1 ≤ 10^4.4 =
  // 2.5e4 rad/s, 0.8 × the 10 kHz loop's Nyquist rate. The ratios span the old box's range.
  Eigen::Vector3d search_lower{0.0, -2.0, -2.0};
  Eigen::Vector3d search_upper{4.4, 6.0, 8.0};
  GlobalAlgorithm global_algorithm = GlobalAlgorithm::kCrs2;
  // Each evaluation simulates the tuning motions and the standstill record (~4 ms); CRS2 has
  // converged to within 0.1 % of its final objective by ~600 evaluations on the default set.
  int global_evaluations = 800;
  int local_evaluations = 200;
  uint64_t seed = 1;  // CRS2's random population (DIRECT is deterministic)

  bool IsValid(std::string* error) const;
};

// What one candidate scores (used by the tuner and reported).
struct MesoCandidateScore {
  bool stable = false;
  double objective_percent = NAN;
  double phase_lag_deg = NAN;                  // max over 2, 2.5, 3 Hz
  double gain_error_percent = NAN;             // max |gain − 1| (%) over 2, 2.5, 3 Hz
  double standstill_noise_counts_per_s = NAN;  // max over DOFs
  double decay_rate_rad_s = NAN;               // −max Re(pole)
  double damping_ratio = NAN;                  // min over poles of −Re λ / |λ|
  double discrete_spectral_radius = NAN;
  // max over tuning motions and DOFs of error / reference error (≤ 1: no worse than the reference).
  double reference_ratio_max = NAN;
  bool feasible = false;
};
// `reference_errors`: EvaluationSet::TuningErrors of the reference observer (nullptr: no g_ref).
MesoCandidateScore ScoreMesoCandidate(const observer::MesoParams& p, const MesoTuneOptions& options,
                                      const EvaluationSet& set,
                                      const std::vector<double>* reference_errors = nullptr);

struct MesoTuneSummary {
  bool run = false;  // false: TuneMeso has not been called
  observer::MesoParams params;
  MesoCandidateScore score;
  std::string global_algorithm = "not run";
  std::string local_algorithm = "not run";
  std::string global_result = "not run";  // NLopt's termination reason
  std::string local_result = "not run";
  int global_evaluations = 0;
  int local_evaluations = 0;
  double global_best_objective_percent = NAN;
  uint64_t seed = 0;
  // The velocity scored: the set's EvaluationOptions::velocity_gain_correction_hz (0: raw).
  double velocity_gain_correction_hz = 0;
  double time_s = 0;

  std::string BriefReport() const;
  std::string FullReport() const;
  Json MetricsJson(const MesoTuneOptions& options) const;  // the "metrics" of vsds.meso/1
};

// Which velocity a tuning scored, for reports and the metrics' "scored_velocity": the raw MESO
// velocity (cutoff 0) or the one through the loop's gain correction at that cutoff.
std::string ScoredVelocity(double velocity_gain_correction_hz);

// Throws InputError for invalid options (or options.evaluation's correction cutoff differing
// from the set's), ComputationError when no feasible gains were found.
MesoTuneSummary TuneMeso(const MesoTuneOptions& options, const EvaluationSet& set);

// The vsds.meso/1 file of a tuning: its gains, the rate they were tuned at and the metrics, with
// `comparison` (CompareWithBaselines on the same set) under "comparison": what `vsds meso tune
// --out` writes and the Python module's meso_tune returns.
observer::MesoFile TunedMesoFile(const MesoTuneSummary& summary, const MesoTuneOptions& options,
                                 const Comparison& comparison);

}  // namespace vsds::observer_tuning
