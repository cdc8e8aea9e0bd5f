#pragma once
// The restrain law (runtime/safety.h): the stiff, well-damped virtual spring to the rest position
// q = 0 that holds the airfoil from the first period of a run and after every stop while the wind
// may be on. `vsds synthesize` designs it per DOF and checks it on the airfoil:
//
//   restrain law of DOF i:  F = c_r q̇ + k_r q,  k_r = m_i ω_r²,  c_r = 2 ζ_r m_i ω_r
//   (m_i the airfoil's mass m_w or inertia I_α about the elastic axis)
//
// Candidates: ω_r/2π over RestrainDesign::frequencies_hz per DOF (both DOFs), ζ_r fixed. A
// candidate passes when (0) its frequency sqrt(k_r/m_i) is below the drive's slowest pole /
// bandwidth_ratio, (1) the airfoil on the two restrain laws as ideal springs (the linear
// flutter analysis of analysis/flutter.h) has no flutter and no divergence below margin *
// airspeed_max_mps, and (2) holding the airfoil at the edge of the DOF's position envelope takes
// no more than the drive can give at its voltage limit (|k_r| q_max <= |DC gain| V_max) and no
// more than the force envelope, and (3) the restrain laws as the VSDS realizes them (vsds_loop.h:
// the linearized sampled loop of the design's drive models with the one-sample computation delay,
// the rig file's parasitic inertia and viscous friction, the MESO and the DOFs' UIE-LQG gains) are
// stable at every airspeed of a grid from 0 to margin * airspeed_max_mps (at most
// kRealizedGridStepMps apart), every aeroelastic mode damped at least min_damping_ratio. Of the
// passing candidates the softest is chosen (lowest
// restrain frequencies, lexicographically pitch then plunge): the least demand on the force loop
// and on the structure. Explicit laws in the design are checked the same way, never changed.
#include <optional>
#include <string>
#include <vector>

#include "common/json_io.h"
#include "common/limits.h"
#include "common/meso_gains.h"
#include "common/state_space.h"
#include "common/virtual_law.h"
#include "config/controller_config.h"

namespace vsds::synthesis {

// The design file's "restrain" block.
struct RestrainDesign {
  // A vsds.scenario/1 file whose "airfoil" block the check uses ("" = no airfoil: only runs at
  // zero airspeed are then allowed).
  std::string airfoil_path;
  double airspeed_max_mps = 0;  // the campaign's highest airspeed
  double margin = 1.25;         // checked up to margin * airspeed_max_mps
  double wind_off_mps = 0.5;    // the stop sequence releases the airfoil at or below this
  // The candidates' ζ_r of each DOF on its own ("damping_ratio": a number or an array), tried in
  // this order, each over the whole frequency grid. Moderate on purpose: the realized law lags the
  // commanded one (force loop, observer, one-sample delay), and on the default rig a pitch
  // restrain law of 8 Hz went unstable in the loop whatever its damping, 6 Hz at ζ 0.25 held
  // (tests/bundle). A second, higher value is a fallback for a rig whose realized loop leaves the
  // first too little damping margin (data/designs/README.md, fidelity.json).
  std::vector<double> damping_ratios = {0.25};
  // The restrain frequency stays below the drive model's slowest pole / bandwidth_ratio: a force
  // loop renders a spring faithfully a decade below its plant's dynamics (default rig: plunge
  // 50.6 Hz -> 5.1 Hz, pitch 68.6 Hz -> 6.9 Hz).
  double bandwidth_ratio = 10;
  std::vector<double> frequencies_hz = {2.5, 3, 3.5, 4, 4.5, 5, 5.5, 6, 6.5, 7, 8};  // ω_r / 2π
  std::optional<VirtualLaw> law[2];  // explicit [plunge, pitch] laws
  // Check (3): the rig file whose moving inertia, viscous friction and I/O delay the realized loop
  // uses ("rig"; default data/rig/default.json: the simulated rig the demo runs on), and the least
  // damping ratio every aeroelastic mode of the realized loop keeps ("min_damping_ratio").
  // Default 0.02: a stability margin, not a settling requirement (the least damped restrained
  // mode is the aeroelastic one near the top of the checked range, where even ideal springs are
  // close to their flutter speed: the demo designs' chosen laws keep 0.040 there, ideal and
  // realized alike). 0.02 is over ten times the realized-vs-ideal damping difference the linear
  // loop shows for the demo's fidelity design below flutter (0.0015, reports/bench/vsds_linear.md).
  std::string rig_path;
  double min_damping_ratio = 0.02;
};

// Grid spacing of check (3): the realized loop's poles move smoothly with U (quadratic in U);
// 0.25 m/s is 1/50 of the lowest campaign flutter speed, fine enough to see any crossing.
inline constexpr double kRealizedGridStepMps = 0.25;

// Reads the block (paths relative to the design file). InputError naming the key.
RestrainDesign ReadRestrainDesign(const JsonReader& block, const std::string& design_path);

// What one DOF brings to the check.
struct RestrainDof {
  std::string name;  // "plunge" | "pitch"
  Limits limits;
  StateSpaceModel model;  // voltage -> force: its DC gain bounds the holding force
  // The model the gains were designed on (with the input delay the design counts besides its
  // one-sample computation delay) and the DOF's discrete UIE-LQG gains: check (3)'s force loop.
  StateSpaceModel design_plant;
  config::GainSet gains;
};

// The loop-wide parts of check (3).
struct RestrainLoop {
  MesoGains meso;
  double rate_hz = 0.0;
  double velocity_gain_correction_hz = 0.0;  // the config's (0: off)
};

struct RestrainResult {
  VirtualLaw law[2];  // [plunge, pitch]
  config::RestrainCheck check;
  int candidates_tried = 0;
  std::string BriefReport() const;
};

// Designs (or checks the explicit laws) for `dofs` (plunge and pitch, in any order). Throws
// InputError when no candidate passes, saying which condition failed for the best one.
RestrainResult DesignRestrain(const RestrainDesign& design, const std::vector<RestrainDof>& dofs,
                              const RestrainLoop& loop);

}  // namespace vsds::synthesis
