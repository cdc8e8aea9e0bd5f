#pragma once
// One period's sensor reading of the rig, the one type every stage uses: what the simulated rig
// produces, what a runtime backend returns from Read(), what the UDP rig protocol carries. Raw
// rig units, plus the noiseless truth when the rig knows it (simulated rigs; for tracking
// metrics). Plain data, real-time safe to copy.
#include <cstdint>
#include <limits>

namespace vsds {

struct SensorFrame {
  uint64_t sequence = 0;  // rig measurement sequence number; advances by 1 per new sample
  double time_s = 0;      // rig time stamp of the sample
  int64_t encoder_counts[2] = {0, 0};  // [plunge, pitch] motor encoder counts
  double force_n = 0;                  // plunge transducer; perfect VSDS => c_h h' + k_h(h) h
  double torque_nm = 0;                // pitch transducer; perfect VSDS => c_a a' + k_a(a) a
  bool has_truth = false;  // simulated rigs know the noiseless state (for tracking metrics)
  // Newer samples the backend received since the previous Read() and replaced by this one (a burst
  // of queued answers drained at once): part of the sequence jump that was not lost.
  uint32_t superseded = 0;
  double truth_h_m = 0, truth_alpha_rad = 0, truth_h_dot_m_s = 0, truth_alpha_dot_rad_s = 0;
  double truth_force_n = 0, truth_torque_nm = 0;
  // The tunnel's airspeed as the rig measures it (pitot / tunnel controller), m/s; NaN when the
  // backend has no airspeed signal. The stop sequence releases the airfoil only once this reads
  // "wind off" or the operator confirms it (runtime/safety.h).
  double airspeed_mps = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace vsds
