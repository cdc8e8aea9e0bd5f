#pragma once
// Limit-cycle metrics of an airfoil record, measured the same way everywhere (runtime summaries,
// the README, the demo): over the last quarter of the record.
#include <string>
#include <vector>

namespace vsds::analysis {

struct LcoOptions {
  double window_fraction = 0.25;  // the last quarter of the record
  // A steady oscillation smaller than this is not a flutter LCO (the encoder resolves 6e-4 rad,
  // so 1e-3 rad is just above what a rig could see).
  double min_alpha_amplitude_rad = 1e-3;
  // Amplitudes in the two halves of the window may differ by at most this ratio for the motion
  // to count as settled (10 %: a growing or decaying oscillation fails it).
  double max_amplitude_change = 0.10;
  int min_cycles = 3;  // at least this many full cycles inside the window

  bool IsValid(std::string* error) const;
};

struct LcoMetrics {
  bool lco = false;
  double h_amplitude_m = 0.0;  // half of peak-to-peak over the window
  double alpha_amplitude_rad = 0.0;
  double frequency_hz = 0.0;     // from upward mean crossings of α
  double amplitude_ratio = 0.0;  // α amplitude second half / first half of the window
  int cycles = 0;
  std::string BriefReport() const;
};

LcoMetrics MeasureLco(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha);
LcoMetrics MeasureLco(const std::vector<double>& t, const std::vector<double>& h,
                      const std::vector<double>& alpha, const LcoOptions& options);

}  // namespace vsds::analysis
