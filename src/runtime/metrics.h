#pragma once
// Post-run figures of merit (system.md section 7): force/torque tracking against what the virtual
// springs would give on the true state, and the phase lag of the generated force behind the ideal
// spring force at the motion's dominant frequency. The loop gathers them in memory that does not
// grow with the run (StreamingFigures): online sums for the tracking figures, and a bounded tail
// of the last samples for the frequency, the phases and the LCO window.
#include <cstddef>
#include <cstdint>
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

// One RUNNING period as the figures see it.
struct TraceSample {
  double t_s = 0;
  double q[2] = {0, 0};         // true position when the rig knows it, else the encoders
  double measured[2] = {0, 0};  // force_n / torque_nm
  double target[2] = {0, 0};    // the blended laws on the true state (what a spring would give)
  double law_scale = 0;         // the virtual law's blend weight
};

// Samples as columns: the opt-in full trace of a run (loop.h) and the tail of StreamingFigures.
struct RunTrace {
  std::vector<double> t_s;
  std::vector<double> q[2];
  std::vector<double> measured[2];
  std::vector<double> target[2];
  std::vector<double> law_scale;
  bool has_truth = false;  // q is the true state (else the encoders)
  size_t size() const { return t_s.size(); }
  void Reserve(size_t n);
  // Real-time safe while size() < capacity (no reallocation).
  void Append(const TraceSample& s) noexcept;
};

// The inputs of the figures, one sample per RUNNING period, in memory fixed at Reset(): the
// tracking sums over every sample after `skip_s` (Welford's mean and squared deviations of the
// target, the sum of squared errors), and a ring buffer of the last tail_capacity() samples.
class StreamingFigures {
 public:
  // Tail samples the figures of a run of `planned_samples` RUNNING periods need: the analysis
  // window (the last `analysis_fraction`, at most `max_analysis_s`) and two samples of margin for
  // the LCO window's time rounding; never more than the run.
  static size_t TailCapacity(size_t planned_samples, double rate_hz, const MetricsOptions& o);
  // NOT real-time: allocates the tail and clears everything.
  void Reset(size_t tail_capacity, double skip_s);
  // Real-time safe: O(1), no allocation.
  void Add(const TraceSample& s) noexcept;
  uint64_t samples() const noexcept { return count_; }
  size_t tail_size() const noexcept {
    return count_ < tail_.size() ? size_t(count_) : tail_.size();
  }
  size_t tail_capacity() const noexcept { return tail_.size(); }
  double first_t_s() const noexcept { return t0_; }  // of the first sample (0 when none)
  // The last n <= tail_size() samples, oldest first (NOT real-time: allocates).
  RunTrace Tail(size_t n) const;
  // The figures of DOF i (0 plunge, 1 pitch): tracking over every sample after skip_s, the rest
  // over the last `analysis_fraction` of the samples, at most `max_analysis_s` (in the tail).
  DofMetrics Dof(int i, double rate_hz, const MetricsOptions& options) const;

 private:
  std::vector<TraceSample> tail_;
  size_t next_ = 0;  // where the next sample goes in tail_
  uint64_t count_ = 0;
  double skip_s_ = 0, t0_ = 0;
  struct Tracking {
    uint64_t n = 0;
    double sum_e2 = 0;                      // sum of (measured - target)^2
    double mean_target = 0, m2_target = 0;  // Welford: mean and sum of squared deviations
  } tracking_[2];
};

// The same figures from whole columns (tests, offline traces).
// x: true displacement, measured: force, target: ideal spring force on the true state.
DofMetrics ComputeDofMetrics(const std::vector<double>& t_s, const std::vector<double>& x,
                             const std::vector<double>& measured, const std::vector<double>& target,
                             double rate_hz, const MetricsOptions& options);

}  // namespace vsds::runtime
