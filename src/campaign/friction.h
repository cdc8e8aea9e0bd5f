#pragma once
// `vsds friction`: the rig's own friction per DOF, estimated from run logs (issue 15), for the
// force loop's friction feedforward (config/friction_compensation.h, synthesis/friction.h).
//
// Method. The transducer reads F_s = F_d + m_r q̈ + F_f(q̇) + bias (sim/rig.h): the drive force
// plus the rig's moving parts. The drive force is what the chirp identification measured with the
// airfoil restrained (the identified drive model, voltage -> force, with its input delay), so on
// any log where the rig moves,
//   r = F_meas − G_id[u]  ≈  m_r q̈ + b q̇ + (F_C + (F_S − F_C) e^{−(q̇/v_S)²}) σ(q̇/v_eps) + bias
// with u the logged command, q̇ and q̈ from the encoder by a zero-phase Savitzky-Golay
// differentiator (offline: no lag, unlike the loop's observer) applied once and twice. For each
// (v_S, v_eps) of a grid the model is linear in (m_r, b, F_C, F_S − F_C, bias): least squares, and
// the grid point with the smallest residual wins. Every sample where the loop drives the rig
// (states running, stopping, restrained, releasing) is used; a log whose motion reverses often at
// flutter speeds (a run above the onset, or the free decays of a sweep) covers the whole curve
// from breakaway to sliding. Nothing here knows the simulator: the sim's data/rig/default.json
// friction is the independent check (tests/campaign/friction_test.cc).
#include <string>
#include <vector>

#include "synthesis/friction.h"

namespace vsds::campaign {

struct FrictionOptions {
  std::vector<std::string> log_paths;  // `vsds run` logs (CSV or MAT) of one rig and loop rate
  // The identified drive models (vsds.model/1, as `vsds identify` wrote them from the chirp logs
  // of this loop: u logged when commanded, so their input delay includes the one-period I/O
  // delay, exactly like the run logs' u columns). Empty: the DOF is skipped.
  std::string plunge_model_path, pitch_model_path;
  // Half window of the differentiator. 5 ms as `vsds fidelity`: at the 2-3 Hz of the flutter
  // motion the gain error of the quadratic window is below 0.1 %, and 100 samples at 10 kHz
  // average the encoder quantization down; the acceleration (applied twice) is within 0.3 %.
  double differentiator_half_window_s = 0.005;
  // Samples skipped after each log's start: the drive model's initial transient.
  double settle_s = 0.1;
  // Grids (log-spaced, in units of the DOF's velocity RMS in the samples used): the Stribeck
  // velocity from 0.1 % to 50 % of it, the fit's smoothing velocity from 0.01 % to 1 %.
  int stribeck_grid_points = 21;
  int smoothing_grid_points = 6;
  bool IsValid(std::string* error) const;
};

// InputError for bad options, logs or models (naming them); ComputationError when a DOF's
// regressors are rank deficient (the rig did not move).
synthesis::FrictionEstimate EstimateFriction(const FrictionOptions& options);

}  // namespace vsds::campaign
