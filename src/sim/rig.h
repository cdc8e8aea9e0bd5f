#pragma once
// The simulated VSDS rig: the airfoil of scenario.h mounted on two drive chains (plunge, pitch),
// stepped in lock-step with a controller. data/rig/README.md documents the model and the
// calibration of the default parameters (data/rig/default.json, vsds.rig/1).
//
// Per DOF the chain is a plant the controller cannot see inside:
//   drive:  x_d' = A_d x_d + B_d v(t − τ_d),  v = sat(u[k - delay]) + w,  F_d = C_d x_d + D_d (...)
//           the identified drive model (voltage -> force with the airfoil restrained) with its
//           own input_delay_s τ_d (exact: the held v switches inside the period), w an
//           input-referred band-limited drive noise (amplifier, current loop, torque ripple)
//   rig:    the moving rig parts (inertia m_r) between the motor and the transducer, with friction
//           F_f(v) = (F_C + (F_S - F_C) exp(-(v/v_S)^2)) σ(v/v_eps) + b v   (smooth Stribeck,
//           σ(s) = s/√(1+s²) a smooth sign)
//   transducer: measures the internal force between rig and airfoil,
//           F_s = F_d + m_r q̈ + F_f(q̇)      (Newton on the rig parts moving with q)
//           so the airfoil obeys M(α) q̈ + F_c + F_s = F_aero, i.e. it carries the rig's inertia and
//           friction unless the controller drives F_s (not F_d) to the virtual law.
//   sensors: transducer reading = quantize(F_s + bias + noise); encoder counts = floor(q / res)
//           (zero at the equilibrium the rig was homed to); the voltage commanded at one Step acts
//           `io_delay_samples` periods later (DAC / computation latency).
//   end stops: beyond its travel a DOF meets a stiff spring-damper bumper (end_stops.h) acting
//           on the rig's moving parts, so the transducer reads the impact too.
// With the airfoil restrained (chirp), q ≡ 0 and the transducer reads F_d: the drive model is what
// identification sees.
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/encoder_quantization.h"
#include "common/friction_model.h"
#include "common/sensor_frame.h"
#include "common/state_space.h"
#include "sim/end_stops.h"
#include "sim/scenario.h"

namespace vsds::sim {

// Smooth viscous + Coulomb + Stribeck friction along one chain (common/friction_model.h).
using FrictionParameters = FrictionModel;

// One drive chain (plunge: linear, SI in N, m; pitch: rotary, N·m, rad).
struct DriveChainParameters {
  StateSpaceModel drive;        // voltage -> force, continuous, order <= kMaxDriveOrder
  double moving_inertia = 0.0;  // m_r: kg (plunge) or kg·m² (pitch)
  FrictionParameters friction;
  double voltage_limit_v = 10.0;          // drive input saturation ±
  double input_noise_v = 0.0;             // RMS of the input-referred drive noise w
  double input_noise_bandwidth_hz = 100;  // first-order bandwidth of w
  double transducer_noise = 0.0;          // RMS of the transducer's white noise (N or N·m)
  double transducer_resolution = 0.0;     // quantization step of the reading (0: none)
  double transducer_bias = 0.0;           // residual offset after taring
  double encoder_counts_per_rev = 10000;  // motor encoder counts per motor revolution
  double travel_per_motor_rev = 1.0;      // m (plunge) or rad (pitch) of q per motor revolution
  // count = floor or round of q / q_per_count (common/encoder_quantization.h)
  EncoderQuantization encoder_quantization = EncoderQuantization::kFloor;
  double chirp_amplitude_v = 1.0;  // default chirp amplitude for identification
  EndStopParameters end_stops;     // hard travel limits and bumpers (end_stops.h)

  double q_per_count() const { return travel_per_motor_rev / encoder_counts_per_rev; }
};

constexpr int kMaxDriveOrder = 4;

// The wind tunnel as the rig sees it: the airspeed holds at the scenario's until the runtime's
// tunnel interlock asks for the wind off, then falls at a constant rate (the fan spinning down).
struct TunnelParameters {
  double wind_down_mps_per_s = 2.0;  // deceleration after the interlock (rig file: tunnel.*)
};

// vsds.rig/1.
struct RigParameters {
  std::string name = "rig";
  DriveChainParameters plunge, pitch;
  TunnelParameters tunnel;
  int io_delay_samples = 1;  // periods between a commanded voltage and its action
  double max_step_s = 1e-4;  // largest integration step; the rig divides its period by
                             // ceil(period / max_step_s)
  std::string source_path;   // file it came from

  // Empty when consistent, otherwise what is wrong.
  std::string Validate() const;
};

// Loads vsds.rig/1; every numeric parameter is a number or {"value": x, "unit": ..., "basis": ...,
// "reason": ...}. InputError naming file and key.
RigParameters LoadRigParameters(const std::string& path);
// The committed default: $VSDS_DATA_DIR/rig/default.json when that variable is set, else
// data/rig/default.json of the source tree (path compiled in).
RigParameters DefaultRigParameters();
std::string DefaultRigParametersPath();

struct RigTruth {  // noiseless
  double time_s = 0.0, h_m = 0.0, alpha_rad = 0.0, h_dot_m_s = 0.0, alpha_dot_rad_s = 0.0;
  double force_n = 0.0, torque_nm = 0.0;              // true internal force F_s felt by the airfoil
  double drive_force_n = 0.0, drive_torque_nm = 0.0;  // F_d produced by the drives
  double applied_voltage_v[2] = {0.0, 0.0};           // after delay and saturation, before noise
};

struct RigOptions {
  double rate_hz = 10000;   // loop rate: one Step() = 1/rate_hz
  uint64_t seed = 1;        // noise seed; the same seed gives the same run bit for bit
  bool restrained = false;  // airfoil clamped at q = 0 (chirp identification)
};

class SimulatedRig {
 public:
  // Throws InputError for invalid parameters or options (rate <= 0, drive order > 4, ...).
  SimulatedRig(const RigParameters& rig, const Scenario& scenario, const RigOptions& options);

  // Back to t = 0 with the scenario's initial state (or q = 0 when restrained), drives at rest,
  // noise generators re-seeded. Real-time safe.
  void Reset() noexcept;
  // Commands the drive voltages for one loop period and advances one period. Real-time safe:
  // no allocation, no exception, no output. Non-finite voltages are treated as 0 V (a real DAC
  // cannot output NaN) and counted in nonfinite_inputs().
  void Step(double u_plunge_v, double u_pitch_v) noexcept;
  // The tunnel interlock: once asserted the airspeed falls at tunnel.wind_down_mps_per_s to zero
  // (a tunnel does not restart on its own: releasing the request does not bring the wind back).
  void RequestWindOff() noexcept { wind_off_requested_ = true; }
  double airspeed_mps() const noexcept { return airspeed_mps_; }

  // What the hardware gives the controller each period (common/sensor_frame.h, the type the
  // runtime's backends return), with the noiseless truth filled in (has_truth).
  const SensorFrame& measurement() const { return measurement_; }
  const RigTruth& truth() const { return truth_; }
  double plunge_m_per_count() const { return plunge_.q_per_count; }
  // [plunge, pitch]: how the encoders quantize (the cell a count stands for).
  EncoderQuantization encoder_quantization(int dof) const {
    return dof == 0 ? plunge_.encoder_quantization : pitch_.encoder_quantization;
  }
  double pitch_rad_per_count() const { return pitch_.q_per_count; }
  double period_s() const { return period_s_; }
  int substeps() const { return substeps_; }
  uint64_t nonfinite_inputs() const { return nonfinite_inputs_; }
  // End-stop impacts and peak contact forces since Reset() (end_stops.h).
  const EndStopStats& end_stop_stats() const { return end_stops_.stats(); }
  const EndStops& end_stops() const { return end_stops_; }
  const Scenario& scenario() const { return scenario_; }
  const RigParameters& parameters() const { return rig_; }

 private:
  using DriveState = Eigen::Matrix<double, kMaxDriveOrder, 1>;
  using DriveMatrix = Eigen::Matrix<double, kMaxDriveOrder, kMaxDriveOrder>;
  // Ring of past drive inputs for the drive model's delay: up to 62 loop periods (6.2 ms at
  // 10 kHz, an order of magnitude beyond servo-drive latencies).
  static constexpr int kDriveRing = 64;
  static constexpr int kMaxModelDelayPeriods = kDriveRing - 2;
  struct Chain {
    DriveMatrix ad_full, ad_half;  // ZOH over one integration step / half a step
    DriveState bd_full, bd_half;
    DriveState c;
    double d = 0.0;
    double moving_inertia = 0.0;
    FrictionParameters friction;
    double voltage_limit_v = 0.0;
    double noise_phi = 0.0, noise_gain = 0.0;  // AR(1) input noise at the loop rate
    double transducer_noise = 0.0, transducer_resolution = 0.0, transducer_bias = 0.0;
    double q_per_count = 1.0;
    EncoderQuantization encoder_quantization = EncoderQuantization::kFloor;
    // state
    DriveState x;
    double noise_v = 0.0;
    double pending_v[8] = {0};  // ring of commanded voltages for the I/O delay
    // The drive model's own input_delay_s (on top of the I/O delay): d whole periods plus a
    // switch at switch_s into substep switch_substep (InitChain).
    bool has_model_delay = false;
    int model_delay_periods = 0;
    int switch_substep = 0;
    double switch_s = 0.0;
    DriveState bsw_half_old, bsw_half_new, bsw_full_old, bsw_full_new;
    double drive_input_v[kDriveRing] = {0};  // ring of drive inputs v = sat(u) + w
  };

  void InitChain(const DriveChainParameters& p, Chain* c);
  // Damping from the restitution and the DOF's apparent inertia; checks contact resolution and
  // that the initial state lies within the travel (InputError otherwise).
  void ConfigureEndStops();
  // Mechanical derivative with the given drive forces; also returns q̈ through dx.
  // `friction` (optional) receives F_f(q̇) at x.
  AirfoilState Derivative(const AirfoilState& x, const Eigen::Vector2d& drive_force,
                          Eigen::Vector2d* friction) const noexcept;
  Eigen::Vector2d FrictionForce(const AirfoilState& x) const noexcept;
  void UpdateOutputs(const AirfoilState& dx) noexcept;
  double NextGaussian() noexcept;

  RigParameters rig_;
  Scenario scenario_;
  RigOptions options_;
  double period_s_ = 0.0, step_s_ = 0.0;
  int substeps_ = 1;
  Eigen::Vector2d added_mass_;
  Chain plunge_, pitch_;
  EndStops end_stops_;
  AirfoilState x_;
  double cos_alpha_ = 1.0, sin_alpha_ = 0.0;            // of x_(1), exact
  AirfoilState dx_ = AirfoilState::Zero();              // ẋ at x_ with the current drive force
  Eigen::Vector2d friction_ = Eigen::Vector2d::Zero();  // F_f at x_
  bool fsal_valid_ = false;  // no drive feedthrough: dx_ is the next step's first RK4 stage
  double time_s_ = 0.0;
  uint64_t sequence_ = 0;
  uint64_t rng_state_ = 0;
  bool has_spare_gaussian_ = false;
  double spare_gaussian_ = 0.0;
  uint64_t nonfinite_inputs_ = 0;
  double airspeed_mps_ = 0.0;  // the tunnel's, now
  bool wind_off_requested_ = false;
  int delay_ = 1;
  double last_drive_input_v_[2] = {0.0, 0.0};  // saturated voltage + drive noise, last period
  int ring_pos_ = 0;
  int drive_ring_pos_ = 0;
  SensorFrame measurement_;
  RigTruth truth_;
};

// Ideal springs: the airfoil held by the scenario's perfect virtual springs (the reference a
// physical spring would give). Fixed-step RK4 at rate_hz; samples at every step, t[0] = 0.
struct Trajectory {
  std::vector<double> t, h, alpha, h_dot, alpha_dot;
};
Trajectory SimulateIdealSprings(const Scenario& scenario, double duration_s, double rate_hz);

// CSV t,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s (written atomically) with `# key: value` lines.
void WriteTrajectoryCsv(const std::string& path, const Trajectory& trajectory,
                        const std::string& description);

// The airfoil on the rig with drives that produce exactly the virtual law, F_d = c q̇ + k(q) q,
// but no compensation of the rig's own inertia and friction: what the airfoil feels when the
// controller regulates the drive force instead of the transducer force. Noise-free, RK4.
// `force_n`/`torque_nm` (optional outputs) receive the force felt, F_s = F_d + m_r q̈ + F_f.
Trajectory SimulateUncompensatedRig(const Scenario& scenario, const RigParameters& rig,
                                    double duration_s, double rate_hz,
                                    std::vector<double>* force_n = nullptr,
                                    std::vector<double>* torque_nm = nullptr);

}  // namespace vsds::sim
