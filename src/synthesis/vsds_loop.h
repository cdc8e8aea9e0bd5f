#pragma once
// The linearized, sampled-data model of the whole VSDS closed loop: the airfoil with its
// quasi-steady aerodynamics at airspeed U (sim::LinearizeAboutEquilibrium, the model `vsds
// flutter` uses), each DOF's drive and force path with the rig's parasitic inertia and viscous
// friction, and the discrete controller exactly as the runtime executes it, at the loop rate.
//
// Continuous plant (per DOF i: drive x_d,i' = A_d x_d,i + B_d v_i(t − τ_i), F_d,i = C_d x_d,i):
//   (M(0) + M_r) q̈ + (C(U) + B_r) q̇ + K(U) q = −F_d           (airfoil + rig parts, sim/rig.h)
//   y = F_s = F_d + M_r q̈ + B_r q̇                              (the transducer's reading)
// with M_r = diag(m_r), B_r = diag(b) and C(U), K(U) the aerodynamic terms alone (no springs).
// τ_i = the drive model's input_delay_s + io_delay_samples · T: the exact delayed ZOH of
// common/linear_systems.h (DiscretizeZohDelayed) per input, delay states w_j[k] = u[k − j].
//
// Discrete controller at sample k (runtime/loop.cc): the linear MESO (observer/meso.h at n = 1,
// its exact first-order-hold step Φ, γ) advances with the encoder position q[k] (no
// quantization), the law linearized at rest gives r[k] = k_0 ẑ1 + c v[k] with v = ẑ2 or, with the
// velocity gain correction, its corrected value (two filter states per DOF), and each DOF's UIE-LQG
// (ControllerStateSpace, what control::DofController runs) gives u[k] from r[k] and y[k].
//
// The ideal force loop (the limit of perfect tracking): F_s[k] = k_0 q[k] + c q̇[k] on the true
// state, held over the period, no drive and no parasitics. As T → 0 it tends to the ideal
// springs of `vsds flutter`; the hold adds a lag of half a period.
//
// Eigenvalues z of the closed-loop transition matrix map to s = ln z / T; the aeroelastic modes
// are the closed-loop poles nearest the ideal-spring airfoil's poles at the same airspeed.
#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "common/meso_gains.h"
#include "common/state_space.h"
#include "common/virtual_law.h"
#include "config/controller_config.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::synthesis {

// One DOF's force path and controller as the loop model knows them.
struct VsdsLoopDof {
  StateSpaceModel drive;          // voltage -> force (continuous, D = 0), with its input_delay_s
  int io_delay_samples = 1;       // periods between a commanded voltage and its action
  double moving_inertia = 0.0;    // m_r: kg (plunge) or kg m^2 (pitch)
  double viscous_friction = 0.0;  // b: N s/m or N m s/rad (the friction's linear part)
  config::GainSet gains;          // the discrete UIE-LQG gain set
  VirtualLaw law;                 // the law the loop renders (linearized at rest: k_0, c)
};

enum class ForceLoop { kRealized, kIdeal };

struct VsdsLoop {
  sim::Scenario airfoil;  // its "airfoil" block (its laws are not used: dof[i].law is)
  VsdsLoopDof dof[2];     // [plunge, pitch]
  MesoGains meso;
  // The runtime's correction of the MESO's in-band velocity gain
  // (common/velocity_gain_correction.h) applied to ẑ2 before the law; 0: off.
  double velocity_gain_correction_hz = 0.0;
  double rate_hz = 0.0;
  bool use_uie = true;  // false: the standard LQG (d̂_e ≡ 0)
  ForceLoop force_loop = ForceLoop::kRealized;
};

// The loop of a controller config with the rig it runs on: the rig file's true drive models,
// moving inertias, viscous friction and I/O delay, the config's gains and MESO, the laws given.
VsdsLoop VsdsLoopOnRig(const config::ControllerConfig& config, const sim::RigParameters& rig,
                       const sim::Scenario& airfoil, const VirtualLaw laws[2], bool use_uie);

// One aeroelastic mode of the closed loop.
struct VsdsMode {
  std::complex<double> eigenvalue;  // s = ln z / T, 1/s
  std::complex<double> ideal;       // the ideal-spring airfoil's pole it was matched to
  double frequency_hz = 0.0;        // |Im s| / 2π
  double damping_ratio = 1.0;       // −Re s / |s|
  bool oscillatory = false;
};

struct VsdsLoopPoint {
  double airspeed_mps = 0.0;
  double spectral_radius = 0.0;      // of the whole closed loop (< 1: stable)
  double max_real_per_s = 0.0;       // max Re ln z / T over all closed-loop poles
  double growth_frequency_hz = 0.0;  // |Im s| / 2π of that pole
  int states = 0;
  std::vector<VsdsMode> modes;  // one per ideal pole with Im >= 0, in the ideal poles' order
  int flutter_mode = -1;        // the least damped oscillatory mode (-1: none)
};

// The closed-loop transition matrix at airspeed U (ComputationError for a singular mass matrix).
Eigen::MatrixXd VsdsLoopTransition(const VsdsLoop& loop, double airspeed_mps);

VsdsLoopPoint AnalyzeVsdsLoop(const VsdsLoop& loop, double airspeed_mps);

struct VsdsOnset {
  bool found = false;  // false: stable over the whole range
  double speed_mps = 0.0;
  double frequency_hz = 0.0;     // of the pole that crosses
  bool aeroelastic = false;      // the crossing pole is one of the aeroelastic modes
  bool unstable_at_min = false;  // already unstable at speed_min_mps
  double speed_min_mps = 0.0, speed_max_mps = 0.0;
};

// The lowest airspeed in [speed_min, speed_max] where a closed-loop pole leaves the unit disc:
// a grid of `points` speeds brackets the crossing, bisection refines it to a relative width of
// `relative_tolerance`.
VsdsOnset FindVsdsOnset(const VsdsLoop& loop, double speed_min_mps, double speed_max_mps,
                        int points = 200, double relative_tolerance = 1e-7);

}  // namespace vsds::synthesis
