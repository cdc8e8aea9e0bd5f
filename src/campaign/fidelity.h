#pragma once
// `vsds fidelity`: the springs a rig really realized, identified from a run log. Per DOF, least
// squares of the measured force/torque against the regressors of the commanded law,
//   F ≈ Σ_i k_i q^(i+1) + c q̇ + b          (i over the law's non-zero stiffness terms; b a bias)
// A higher term (i >= 1) whose commanded contribution max|k_i q^(i+1)| over the window is below
// `min_term_share` of the linear term's is not identifiable from that motion (q³ of a small
// sinusoid is nearly collinear with q and adds nothing measurable): it is held at its commanded
// value (its force subtracted) and reported as held.
// over the samples where the virtual law is fully on (law_scale = 1, restrain_scale = 0), with the
// true state when the log has it (simulated rigs), else the encoder positions and a smoothing
// differentiator (Savitzky-Golay, quadratic, zero phase) for the velocity. Reported: the identified
// coefficients with their standard errors, their error against the commanded law, and the
// displacement-to-force phase at the motion's dominant frequency beside the commanded law's on
// the same motion.
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/virtual_law.h"

namespace vsds::campaign {

enum class StateSource { kAuto, kTrue, kEncoder };

struct FidelityOptions {
  std::string log_path;                    // a `vsds run` CSV log
  std::string config_path;                 // "" = the log's `config` metadata
  std::string scenario_path;               // "" = the log's `scenario_file` metadata
  StateSource state = StateSource::kAuto;  // auto: the true state when the log has it
  // Half window of the Savitzky-Golay differentiator (encoder state). 5 ms: at the 2-3 Hz of the
  // flutter motion the quadratic window's gain error is below 0.1 % (ω·T ≈ 0.09 rad) and its phase
  // is zero; 100 samples at 10 kHz average the encoder quantization down.
  double differentiator_half_window_s = 0.005;
  // Dominant-frequency search band for the phase: the aeroelastic modes are at 1-3 Hz.
  double f_min_hz = 0.2, f_max_hz = 20.0;
  // The phase uses at most the last this-many seconds of the law-on samples (the DFT search costs
  // O(samples²)); 30 s hold 60-90 periods of the motion.
  double max_phase_window_s = 30.0;
  // 5 %: a term that carries less than that of the force cannot be separated from the linear term
  // and the noise (measured: the plunge cubic of case 1 at a 12 mm LCO carries 0.06 % and its
  // free fit came out at -55000 instead of 300, dragging k0 by 4 N/m).
  double min_term_share = 0.05;
  // The tracking NRMSE's in-band part is the error's spectrum at or below this (DC included). 20 Hz
  // is over 6x the aeroelastic modes' 1-3 Hz: a mass-dominated airfoil moves under a force above
  // it by less than (3/20)^2 ≈ 2 % of what the same force does at 3 Hz, so the part above is
  // ripple the springs' motion barely feels.
  double tracking_band_hz = 20.0;
  bool IsValid(std::string* error) const;
};

// Where the force tracking error comes from: NRMSE parts, each in % of the RMS of (target − its
// mean) over the law-on samples, the figure the run summary's tracking_nrmse_percent uses. The
// target is the commanded law on the state used here; the reference is what the loop was asked
// for (the law on its own estimated state: encoder and MESO). total = observer + loop as vectors,
// so the parts are not additive in RMS unless uncorrelated.
struct TrackingBudget {
  double total = 0.0;     // measured − target
  double observer = 0.0;  // reference − target: the law on the estimated state vs on this state
  double loop = 0.0;      // measured − reference: the force loop's tracking
  double sensor = NAN;    // measured − true force: the transducer (NaN: the log has no truth)
  // The part of `total` at or below band_hz (FidelityOptions::tracking_band_hz), from the error's
  // spectrum: total² = in_band² + (the part above)². NaN when not computed (an older file).
  double total_in_band = NAN;
  double band_hz = NAN;
};

// The mean square of e split at band_hz by its discrete Fourier transform (Parseval): the part at
// or below band_hz, DC included, and the part above. Over the last `samples` values of e, the
// largest 2^a 3^b 5^c not above e.size() (a fast transform length; at most a few % of e dropped).
struct SpectralSplit {
  double in_band_mean_square = 0.0, above_mean_square = 0.0;
  size_t samples = 0;
};
SpectralSplit SplitAtFrequency(const std::vector<double>& e, double rate_hz, double band_hz);

struct DofFidelity {
  std::string dof;
  VirtualLaw commanded;
  std::vector<int> terms;  // indices i of the stiffness terms fitted (the law's non-zero ones)
  std::vector<double> stiffness, stiffness_std;  // identified k_i for `terms`
  double damping = 0.0, damping_std = 0.0, bias = 0.0;
  std::vector<double> stiffness_error_percent;  // 100 (k_i,id − k_i) / k_i
  std::vector<int> held_terms;  // higher terms held at their commanded value (min_term_share)
  double damping_error_percent = 0.0;            // 100 (c_id − c) / c (0 when c = 0)
  double residual_rms = 0.0, fit_percent = 0.0;  // of the force, N or N·m
  double dominant_frequency_hz = 0.0;
  double displacement_to_force_phase_deg = 0.0;  // phase of F minus phase of q
  double law_phase_deg = 0.0;                    // the same for the commanded law on that motion
  double phase_error_deg() const { return displacement_to_force_phase_deg - law_phase_deg; }
  TrackingBudget tracking;
};

// Savitzky-Golay first derivative (quadratic or linear fit over ±m samples, the same weights):
// ẋ_k = Σ_j j x_{k+j} / (Ts Σ_j j²), zero phase. The ends use the nearest full window's estimate.
std::vector<double> SmoothDerivative(const std::vector<double>& x, int m, double ts);

struct FidelityReport {
  std::string log_path, state_source, law_source;
  size_t samples = 0;
  double rate_hz = 0.0, window_start_s = 0.0, window_end_s = 0.0;
  DofFidelity dofs[2];
  std::string BriefReport() const;
};

// InputError for a log or law that cannot be used (naming the file and column or key),
// ComputationError when the regression is singular (no motion).
FidelityReport IdentifyRealizedSprings(const FidelityOptions& options);
// `vsds fidelity --out` and the demo's results.json "realized_springs" (vsds.fidelity/1): one
// writer and one reader, the same key names. Values the writer derives from others (each term's
// and the damping's commanded value, phase_error_deg) are not read back; a non-finite figure is
// null. The reader throws InputError naming the key path.
Json FidelityToJson(const FidelityReport& report);
FidelityReport FidelityFromJson(const JsonReader& r);

}  // namespace vsds::campaign
