#pragma once
// Limit-cycle metrics of an airfoil record, measured the same way everywhere (runtime summaries,
// the README, the demo): over the last quarter of the record.
#include <string>
#include <vector>

namespace vsds::analysis {

struct LcoOptions {
  double window_fraction = 0.25;  // the last quarter of the record
  // A steady oscillation smaller than this is not a flutter LCO. On the default rig with flutter
  // suppressed (no compensation), drive noise alone keeps α moving by 1-2e-3 rad (2-3 encoder
  // counts); 5e-3 rad (0.29°, 8 counts) separates that from the 0.08 rad LCOs of the test cases.
  double min_alpha_amplitude_rad = 5e-3;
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
// The same over samples [begin, t.size()) as the window (options.window_fraction unused): for a
// record whose window was chosen elsewhere (a run's bounded tail, bundle/run.cc).
LcoMetrics MeasureLcoWindow(const std::vector<double>& t, const std::vector<double>& h,
                            const std::vector<double>& alpha, size_t begin,
                            const LcoOptions& options);

}  // namespace vsds::analysis
