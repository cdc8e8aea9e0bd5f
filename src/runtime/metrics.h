#pragma once
// Post-run figures of merit (system.md section 7), computed from the loop's trace after the run:
// force/torque tracking against what the virtual springs would give on the true state, and the
// phase lag of the generated force behind the ideal spring force at the motion's dominant
// frequency.
#include <cstddef>
#include <vector>

namespace vsds::runtime {

// Dominant frequency of x (mean removed, Hann window) between f_min and f_max: the largest bin of
// one zero-padded FFT (bins at most rate/(4N) apart) followed by a golden-section refinement of the
// DFT magnitude. 0 when x is empty or constant.
double DominantFrequencyHz(const std::vector<double>& x, size_t begin, size_t end, double rate_hz,
                           double f_min_hz, double f_max_hz);

// Phase [rad] of x at frequency f (mean removed, Hann-windowed single-bin DFT), as in
// x(t) ~ A cos(2 pi f t + phase), t measured from sample `begin`.
double PhaseAtFrequency(const std::vector<double>& x, size_t begin, size_t end, double rate_hz,
                        double f_hz);

struct DofMetrics {
  bool valid = false;                 // false: not enough samples ("not run")
  double tracking_rms = 0;            // RMS of measured - target [N or N m]
  double tracking_nrmse_percent = 0;  // 100 ||e|| / ||target - mean(target)||
  double dominant_frequency_hz = 0;   // of the true displacement over the analysis window
  // Lag of the measured force behind the ideal spring force c q' + k(q) q on the true motion at the
  // dominant frequency [deg]; positive = the VSDS force lags what a physical spring would give.
  double phase_lag_deg = 0;
  // Phase of the displacement minus that of the measured force [deg] (raw, includes the damping
  // lead).
  double displacement_to_force_phase_deg = 0;
  double displacement_amplitude = 0;  // RMS * sqrt(2) over the analysis window
};

struct MetricsOptions {
  double skip_s = 0.5;              // tracking ignores the soft-start ramp (set to the ramp time)
  double analysis_fraction = 0.25;  // phase over the last quarter, the same window as the LCO
  double f_min_hz = 0.2;            // dominant-frequency search band: flutter is 2-3 Hz
  double f_max_hz = 50;
  // The phase window is the last quarter but at most this long: 30 s hold 60-90 flutter cycles,
  // plenty for the phase, and the window's samples are what a streamed run must keep.
  double max_analysis_s = 30;
};

// x: true displacement, measured: force, target: ideal spring force on the true state.
DofMetrics ComputeDofMetrics(const std::vector<double>& t_s, const std::vector<double>& x,
                             const std::vector<double>& measured, const std::vector<double>& target,
                             double rate_hz, const MetricsOptions& options);

}  // namespace vsds::runtime
