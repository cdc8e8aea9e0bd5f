#pragma once
// The friction feedforward of one DOF's force loop (issue 15): the rig's own dry friction,
// estimated from a run log (`vsds friction`, campaign/friction.h) and cancelled in the drive
// command through the identified drive model's DC gain,
//
//   u = u_c − d̂_e + u_ff,    u_ff = −volts_per_unit · F̂_dry(v̂)
//
// with F̂_dry the Coulomb + Stribeck part of common/friction_model.h (no viscous term: the linear
// force loop already tracks viscous friction; the linearized loop that has it predicts the onset
// within 0.1 %), v̂ the observer's (MESO) velocity of the DOF, and the smoothing velocity of the
// model wide enough that the estimate's noise at rest does not make the command chatter.
// The transducer reads F_s = F_d + m_r q̈ + F_f(q̇) (sim/rig.h): the drive must produce the
// reference minus the rig's friction, hence the minus sign. |u_ff| <= max_voltage_v
// (= F_S · volts_per_unit) by construction; the runtime's command limits apply after the sum.
// Plain data, no JSON (controller_config.h reads and writes it as a DOF's
// "friction_compensation" block; absent = off).
#include <cmath>
#include <string>

#include "common/friction_model.h"

namespace vsds::config {

struct FrictionCompensation {
  FrictionModel model;          // viscous is 0 (see above)
  double volts_per_unit = 0.0;  // 1 / DC gain of the drive model: V per N (or per N·m)
  double max_voltage_v = 0.0;   // bound of |u_ff| (synthesis checks it against the limits)
  std::string source;           // the vsds.friction/1 estimate it came from
  std::string source_hash;      // SHA-256 of that file's content

  // The feedforward voltage at velocity v. NaN-safe: a non-finite v gives 0 V (the loop's
  // own checks stop the run on a non-finite estimate). No allocation, no exception.
  double Voltage(double v) const noexcept {
    if (!std::isfinite(v)) return 0.0;
    const double u = -volts_per_unit * model.DryForce(v);
    return u > max_voltage_v ? max_voltage_v : (u < -max_voltage_v ? -max_voltage_v : u);
  }
  // Empty when usable, otherwise what is wrong (naming the key).
  std::string Validate() const;
};

}  // namespace vsds::config
