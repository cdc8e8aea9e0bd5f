#pragma once
// The friction estimate file vsds.friction/1 (what `vsds friction` writes from run logs,
// campaign/friction.h) and the friction feedforward `vsds synthesize` designs from it
// (config/friction_compensation.h). A design names the file once:
//   "friction_compensation": {"file": "friction.json"}            (top level of vsds.design/1)
// and every DOF the file covers gets its feedforward; absent: no feedforward (configs as before).
#include <map>
#include <string>
#include <vector>

#include "common/friction_model.h"
#include "common/json_io.h"
#include "common/limits.h"
#include "common/state_space.h"
#include "config/friction_compensation.h"

namespace vsds::synthesis {

// One DOF's estimate: the friction the rig's drive chain showed in the logs,
//   F_meas − F̂_drive(u) = m_r q̈ + F_f(q̇) + bias       (sim/rig.h's transducer equation)
// with F̂_drive the identified drive model driven by the logged command.
struct DofFrictionEstimate {
  std::string dof;
  // The fitted friction; smoothing_velocity is the width the regression used (fit_smoothing).
  FrictionModel friction;
  // Standard errors (white residuals assumed: a lower bound with the loop's coloured residual).
  double viscous_std = 0, coulomb_std = 0, breakaway_std = 0;
  double inertia = 0, inertia_std = 0;  // m_r: kg or kg·m² (the rig's moving parts)
  double bias = 0;                      // N or N·m (transducer offset, drive model DC error)
  // True when the Stribeck peak was resolved; false: the fit put F_S at or below F_C and the
  // estimate holds F_S = F_C (no Stribeck term; the velocity grid's best is still reported).
  bool stribeck_resolved = false;
  // RMS of the observer's (MESO) velocity against the zero-phase offline velocity of the encoder:
  // what the feedforward's smooth sign must be wide against so it does not chatter.
  double observer_velocity_error_rms = 0;
  // The feedforward's smoothing velocity: max(kSmoothingPerNoise · that RMS, the fit's v_eps).
  double feedforward_smoothing_velocity = 0;
  double residual_rms = 0;  // of the regression, N or N·m
  double velocity_rms = 0;  // of the motion in the samples used
  size_t samples = 0;
};

struct FrictionEstimate {
  std::vector<std::string> logs;
  std::map<std::string, std::string> model_paths, model_hashes;  // by DOF
  std::string method;                                            // one line, for the file
  std::vector<DofFrictionEstimate> dofs;
  std::string source_path, content_hash;  // when read from a file
  std::string BriefReport() const;
};

// The feedforward's smooth sign is this many observer-velocity-error RMS wide. Measured with
// `vsds sweep` on the default simulated rig (tests/bench/friction_compensation.py): 1 RMS
// (plunge 1.5 mm/s, pitch 0.024 rad/s) puts the onset of case 1 within 0.2 % of the ideal
// springs'; 3 RMS leaves -0.37 %, and the whole-run RMS (restrain phases included, 3x wider)
// -0.56 %. Narrower than the noise would let the noise alone flip the command.
constexpr double kSmoothingPerNoise = 1.0;

Json FrictionEstimateToJson(const FrictionEstimate& e);  // with "content_hash"
void SaveFrictionEstimate(const std::string& path, const FrictionEstimate& e);
// InputError naming the file and key (format, hash, missing or ill-typed keys).
FrictionEstimate LoadFrictionEstimate(const std::string& path);

// The feedforward of one DOF: the estimate's dry friction (F_C, F_S, v_S) with its feedforward
// smoothing velocity, through 1 / the DC gain of the DOF's drive model. InputError (naming
// `where`) when the DC gain is not finite and non-zero, or when the largest feedforward
// F_S / |G| exceeds kMaxFeedforwardShare of the voltage limit (a friction that takes more of the
// command range is a wrong estimate or a rig to repair, not a feedforward to trust).
constexpr double kMaxFeedforwardShare = 0.2;
config::FrictionCompensation DesignFrictionCompensation(
    const DofFrictionEstimate& estimate, const StateSpaceModel& drive_model, const Limits& limits,
    const std::string& source, const std::string& source_hash, const std::string& where);

}  // namespace vsds::synthesis
