#pragma once
// The smooth viscous + Coulomb + Stribeck friction model of one drive chain, the one type every
// stage uses: the simulated rig's true friction (sim/rig.h, data/rig/default.json), the estimate
// `vsds friction` fits to a run log (campaign/friction.h) and the feedforward the runtime's force
// loop adds (config/friction_compensation.h).
//
//   F_f(v) = (F_C + (F_S − F_C) exp(−(v/v_S)²)) σ(v/v_eps) + b v,   σ(s) = s/√(1+s²)
//
// N or N·m as a function of m/s or rad/s. The smooth sign σ keeps it integrable at a fixed step
// and, in a feedforward, keeps the command from chattering with the velocity estimate's noise at
// rest. Plain data, Eigen- and JSON-free; Force() is real-time safe.
#include <cmath>

namespace vsds {

struct FrictionModel {
  double viscous = 0.0;              // b: N·s/m or N·m·s/rad
  double coulomb = 0.0;              // F_C: sliding level
  double breakaway = 0.0;            // F_S >= F_C: level near zero speed (Stribeck peak)
  double stribeck_velocity = 1.0;    // v_S: speed over which the level falls from F_S to F_C
  double smoothing_velocity = 1e-3;  // v_eps: width of the smooth sign

  // No allocation, no exception; NaN in, NaN out. Inline: the simulated rig evaluates it 8 times
  // per simulated period.
  double Force(double v) const noexcept { return DryForce(v) + viscous * v; }
  // The dry (Coulomb + Stribeck) part alone: Force(v) − b v.
  double DryForce(double v) const noexcept {
    const double r2 = (v / stribeck_velocity) * (v / stribeck_velocity);
    // Beyond r² = 50 the Stribeck term is below 2e-22 of its peak; skipping exp there also avoids
    // libm's slow underflow path, which otherwise dominates the step time at LCO speeds.
    const double level = r2 < 50.0 ? coulomb + (breakaway - coulomb) * std::exp(-r2) : coulomb;
    // Algebraic sigmoid v/√(v² + v_eps²) in place of sign(v): the same slope at zero as
    // tanh(v/v_eps), smooth, and ~5x cheaper than tanh.
    const double s = v / smoothing_velocity;
    return level * s / std::sqrt(1.0 + s * s);
  }
};

}  // namespace vsds
