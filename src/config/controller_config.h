#pragma once
// The controller config vsds.controller/1: what `vsds synthesize` emits and the runtime executes.
//
// One file holds, per DOF, the continuous and the discrete UIE-LQG gain sets with the plant they
// were designed on, the discretization method, the source model (path and SHA-256), limits, the
// virtual stiffness/damping law, the sampled-data closed-loop poles and stability margin; plus the
// loop rate, the MESO parameters (continuous and as discretized) and a content hash. The hash is
// SHA-256 of the compact JSON with "content_hash" removed (common/hash.h); the loader refuses a
// file whose hash does not match, so a hand-edited gain cannot reach the rig unnoticed.
//
// Discrete gain set conventions (what control::DofController executes at sample time Ts):
//   plant (design model)  z[k+1] = A z[k] + B u_c[k],  y[k] = C z[k]
//     For the "dare" method z = [x; u_prev]: the ZOH plant augmented with the one-sample
//     computation delay (u computed from y[k] acts during sample k+1). For "zoh"/"tustin"
//     (continuous controller discretized) z = x.
//   innovation e = y − C ẑ;  d̂_e = C_f x_f + K_d e;  u_c = −K_x ẑ − K_w x_w + K_r r;  u = u_c − d̂_e
//   ẑ ← A ẑ + B u_c + L e;   x_w ← x_w + Ts (r − y);   x_f ← A_f x_f + B_f d̂_e
#include <Eigen/Dense>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/encoder_quantization.h"
#include "common/json_io.h"
#include "common/limits.h"
#include "common/live_bounds.h"
#include "common/meso_gains.h"
#include "common/virtual_law.h"
#include "config/discretization.h"
#include "config/friction_compensation.h"
#include "config/gain_set.h"

namespace vsds::config {

struct DofConfig {
  std::string name;
  GainSet continuous, discrete;
  Discretization discretization_method = Discretization::kDare;
  std::string model_path, model_hash;
  Limits limits;                  // what the runtime enforces (common/limits.h)
  std::optional<VirtualLaw> law;  // none: the scenario supplies the law at run time
  // The restrain law to the rest position q = 0 (runtime/safety.h): what holds the airfoil from the
  // first period of a run and after every stop, designed and checked by `vsds synthesize`.
  VirtualLaw restrain;
  // What a live change of the virtual law may set (common/live_bounds.h; `live_bounds`, required).
  LiveBounds live_bounds;
  // The dry-friction feedforward (config/friction_compensation.h; key "friction_compensation",
  // optional: absent = off, and a config without it hashes as it did before the key existed).
  std::optional<FrictionCompensation> friction_compensation;
  // {"continuous": [[re, im]...], "sampled": [[re, im]...]}: continuous closed loop (plant +
  // continuous controller) and sampled-data loop (ZOH plant + delay + discrete controller).
  Json closed_loop_poles = Json::object();
  double spectral_radius = 0.0;   // of the sampled-data closed loop
  double stability_margin = 0.0;  // 1 − spectral_radius
};

// What `vsds synthesize` checked the restrain laws against: the airfoil on the restrain laws as
// ideal springs is free of flutter and divergence at every airspeed up to
// margin * airspeed_max_mps. A run refuses a scenario faster than airspeed_max_mps or with another
// airfoil (bundle/run.cc).
struct RestrainCheck {
  double airspeed_max_mps = 0.0;   // the campaign's highest airspeed (0: checked for no wind only)
  double margin = 1.0;             // >= 1
  double checked_up_to_mps = 0.0;  // margin * airspeed_max_mps
  // Lowest flutter / divergence speed of the restrained airfoil in the checked sweep (null: none
  // up to sweep_max_mps).
  std::optional<double> flutter_speed_mps, divergence_speed_mps;
  double sweep_max_mps = 0.0;
  double wind_off_mps = 0.5;   // the airspeed at which the stop sequence may release the airfoil
  Json airfoil = Json();       // the scenario "airfoil" block checked (null: none checked)
  std::string airfoil_source;  // the scenario file it came from
  // The restrain laws as the VSDS realizes them (synthesis/vsds_loop.h: the linearized sampled
  // loop of drive models, rig parasitics, MESO and UIE-LQG gains), on a grid of airspeeds from 0
  // to checked_up_to_mps: every closed-loop pole inside the unit disc and every aeroelastic mode
  // damped at least required_damping_ratio. Absent in configs written before the check existed.
  struct Realized {
    std::string rig_source;  // the vsds.rig/1 file whose parasitics and I/O delay were used
    double required_damping_ratio = 0.0;
    double min_damping_ratio = 0.0;  // least damped aeroelastic mode over the grid
    double min_damping_airspeed_mps = 0.0;
    double spectral_radius_max = 0.0;  // of the whole loop over the grid
    int airspeeds_checked = 0;
  };
  std::optional<Realized> realized;
};

struct ControllerConfig {
  double rate_hz = 0.0;
  RestrainCheck restrain;
  std::map<std::string, DofConfig> dofs;  // keys "plunge", "pitch"
  MesoGains meso;
  // "encoder_interpolation": what the observer is fed from the encoder counts
  // (common/encoder_quantization.h, runtime/encoder_cell.h): "none" (absent; a config without the
  // key hashes as it did before it existed) or "cell" (the sub-count estimate).
  EncoderInterpolation encoder_interpolation = EncoderInterpolation::kNone;
  // "velocity_gain_correction_hz": cutoff of the correction of the observer's in-band velocity
  // gain (common/velocity_gain_correction.h), Hz; 0 (absent; hashes as before the key existed):
  // off.
  double velocity_gain_correction_hz = 0.0;
  // {"rate_hz", "sample_time_s", "p1", "p2", "p3", "source", ...}; the observer's discretized
  // form is added by the observer stage.
  Json meso_discrete = Json::object();
  std::string content_hash;
  // The whole document as read (or extra top-level keys to write: "design", "report", ...).
  Json raw = Json::object();
};

// Verifies the format AND the content hash: InputError on mismatch, missing or ill-typed keys.
ControllerConfig LoadControllerConfig(const std::string& path);
ControllerConfig ControllerConfigFromJson(const Json& j, const std::string& source);
// Computes the hash (stored into the written file), writes atomically.
void SaveControllerConfig(const std::string& path, const ControllerConfig& config);
// The document SaveControllerConfig writes, with "content_hash" filled in.
Json ControllerConfigToJson(const ControllerConfig& config);

// The optional "encoder_interpolation" key of r (a controller config or a design): InputError
// naming it for an unknown name.
EncoderInterpolation ReadEncoderInterpolation(const JsonReader& r);
// The optional "velocity_gain_correction_hz" key of r (a controller config or a design) at the
// loop rate rate_hz: 0 when absent, InputError naming it unless in (0, rate_hz / 4].
double ReadVelocityGainCorrection(const JsonReader& r, double rate_hz);

Json GainSetToJson(const GainSet& g);
GainSet GainSetFromJson(const JsonReader& r);
// The `live_bounds` block: {"stiffness_poly": [[min, max], ...], "damping": [min, max]}.
Json LiveBoundsToJson(const LiveBounds& b);
LiveBounds LiveBoundsFromJson(const JsonReader& r);
// The `friction_compensation` block: {"coulomb", "breakaway", "stribeck_velocity",
// "smoothing_velocity", "volts_per_unit", "max_voltage_v", "source", "source_hash"}.
Json FrictionCompensationToJson(const FrictionCompensation& f);
FrictionCompensation FrictionCompensationFromJson(const JsonReader& r);

// vsds.meso/1 files are read by observer::ReadMesoFile (src/observer/meso_file.h).

}  // namespace vsds::config
