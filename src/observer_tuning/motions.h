#pragma once
// Test motions for the velocity observers: true positions and velocities of both DOFs sampled at
// the loop rate. Velocities are the analytic derivatives of the positions (no differencing), so
// the reference is exact.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace vsds::observer_tuning {

struct TestMotion {
  std::string name;         // e.g. "multisine-a"
  std::string description;  // one line for tables and reports
  bool tuning = false;      // used by the tuner's objective (the others validate)
  double rate_hz = 0;
  double warmup_s = 0;  // errors before this time are not scored (initial transient)
  Eigen::Matrix2Xd q;   // [h_m; alpha_rad] per sample
  Eigen::Matrix2Xd v;   // [h_dot_m_s; alpha_dot_rad_s]
  int samples() const { return static_cast<int>(q.cols()); }
};

// Built-in motions at rate_hz. Amplitudes are those of the source's rig in flutter tests (plunge a
// few to 20 mm, pitch a few degrees; flutter at 2-3 Hz).
//  tuning:     multisine-a (0.5-7.9 Hz, 6 tones), lco-a (2.4 Hz growing limit cycle), slow-a
//              (0.35 Hz, 3 mm / 0.03 rad: low speed, ≤ 300 counts/s, where quantization dominates)
//  validation: multisine-b (0.7-8 Hz, other tones and phases), lco-b (2.8 Hz, larger, with a 3rd
//              harmonic from the hardening springs), chirp (0.5→8 Hz log sweep), slow-b (0.6 Hz,
//              1.5 mm / 0.015 rad)
std::vector<TestMotion> BuiltinMotions(double rate_hz);
std::vector<std::string> BuiltinMotionNames();

// A sine q = amplitude · sin(2π f t) on both DOFs (for phase lag and gain at one frequency).
TestMotion SineMotion(double frequency_hz, const Eigen::Vector2d& amplitude, double duration_s,
                      double warmup_s, double rate_hz);

// Positions and true velocities from a CSV log: `#` lines are comments, a header row names the
// columns, and columns t, h_m, alpha_rad, h_dot_m_s, alpha_dot_rad_s are required (others are
// ignored). Sampling must be uniform at 1/rate_hz (relative tolerance 1e-6 of the period).
// InputError naming the file and line for anything else.
TestMotion LoadMotionLog(const std::string& path, double rate_hz);

}  // namespace vsds::observer_tuning
