#pragma once
// Free-decay modal fit: the frequency and damping ratio of each aeroelastic mode, with their
// standard deviations, from the airfoil's motion after a tap (the run holds the airfoil at the
// scenario's initial state, then releases it).
//
// Method. Free motion of a linear system is y_k = C A^k x0, the impulse response of (A, x0, C)
// one sample late. The record (h, alpha, block-averaged to `fit_rate_hz`) is handed to the
// identification stage's MIMO fit (identify::IdentifyMimo: PO-MOESP starts, output-error
// refinement, tangent covariance) as that impulse response: `rest_samples` samples at rest, a unit
// impulse into the order-4 model, then the decay. The samples at rest pin the fit's own initial
// state to zero (with two outputs, two samples determine the four states), so the model's B is
// the tap and its poles are the decay's. Block averaging is a linear shift-invariant filter: each
// mode e^{λt} stays e^{λt} (amplitude and phase change), so it moves no pole.
#include <string>
#include <vector>

namespace vsds::campaign {

struct ModalFitOptions {
  // Fit sample rate. 100 Hz: 30-50 samples per period of the 2-3 Hz modes, and 2000 samples in
  // a 20 s window, which the refinement solves in a fraction of a second.
  double fit_rate_hz = 100.0;
  // Length of the decay fitted, from the release on. 20 s: a mode with ζ = 0.01 at 2 Hz decays to
  // 8 % of its tap in it; longer windows add mostly noise floor.
  double window_s = 20.0;
  // The window ends earlier where the decay reaches the rig's residual motion: the first time the
  // α envelope (half peak-to-peak over `envelope_block_s` blocks) falls below
  // `floor_factor` times the residual amplitude (√2 × the RMS of α about its mean over the last
  // quarter of the record). Beyond it the residual motion, not the decay, dominates the record
  // and would be fitted as a lightly damped mode. When the envelope starts below that level (the
  // tap decays slowly against the record, so the last quarter still holds it, or the residual is
  // as large as the tap), the whole window is fitted. 1.5: the decay still dominates at the end.
  double floor_factor = 1.5;
  // ... and at the latest where the envelope has fallen to this fraction of its first block's:
  // 60 dB down, the decay adds nothing its start does not carry, and on a noise-free record (the
  // ideal springs) the rest is rounding that only slows the fit's noise weighting down.
  double relative_floor = 1e-3;
  double envelope_block_s = 0.5;  // about one period of the 1.2-3 Hz modes
  double min_window_s = 2.0;      // at least 3 periods of the slowest mode
  // Samples at rest before the impulse (see above: 2 suffice, 4 for margin).
  int rest_samples = 4;
  bool IsValid(std::string* error) const;
};

// One eigenvalue λ (Im λ >= 0) as a mode, in the convention of `vsds flutter --vg`
// (analysis::WriteVgCsv): frequency Im λ / 2π (0 for a real pole), damping ratio −Re λ / |λ|
// (1 for a stable real pole).
struct ModeEstimate {
  bool oscillatory = false;  // a complex pair (Im λ > 0)
  double real_per_s = 0.0, imag_rad_s = 0.0;
  double frequency_hz = 0.0;
  double frequency_std_hz = 0.0;
  double damping_ratio = 0.0;
  double damping_std = 0.0;
};
ModeEstimate ModeFromEigenvalue(double real_per_s, double imag_rad_s);

// Modes in report order: complex pairs by ascending frequency, then real poles by ascending |λ|.
void SortModes(std::vector<ModeEstimate>* modes);

struct ModalFit {
  bool ok = false;      // false: `failure` says why (too short, identification failed, ...)
  std::string failure;  // "not run" until fitted
  // The poles of the order-4 fit as modes (SortModes order). The airfoil on its virtual springs
  // has one or two complex pairs depending on airspeed and damping (the source's cases: one, the
  // pitch-plunge flutter mode, beside two overdamped real poles).
  std::vector<ModeEstimate> modes;
  double fit_percent_h = 0.0, fit_percent_alpha = 0.0;  // simulation fit of the decay
  bool covariance_ok = false;                           // false: the std fields are 0
  int samples = 0;                                      // decimated samples fitted
  double window_start_s = 0.0, window_end_s = 0.0;
  bool floor_limited = false;  // the window ended at the residual motion (floor_factor)
};

// The oscillatory mode nearest in frequency to `frequency_hz` (-1: none).
int NearestOscillatoryMode(const std::vector<ModeEstimate>& modes, double frequency_hz);

// `t`, `h`, `alpha`: the run's trace (uniform rate `rate_hz`); the fit starts at `release_s` (the
// first sample where the virtual law is fully on). Never throws for data that do not fit: the
// result says why (`ok` false).
ModalFit FitFreeDecay(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha, double rate_hz, double release_s,
                      const ModalFitOptions& options);

}  // namespace vsds::campaign
