#pragma once
// The bounds within which an operator may change the virtual law of one DOF while a run is live
// (`vsds set`, the monitor page; runtime/param_slot.h). Fixed in the controller config at
// synthesis (the config's `live_bounds` block per DOF, part of its content hash), so a live change
// can never leave what the config was signed for. A change outside them is refused with the reason
// (never clamped).
//
// Default (DefaultLiveBounds, used when the design names none), from the DOF's limits alone:
//   stiffness_poly[i] in [0, force_max / q_ref^(i+1)] for i < kBoundedTerms, q_ref =
//   position_max/2:
//     each spring term alone reaches the force envelope no nearer than half-way to the position
//     envelope; 0 below (a negative coefficient makes the law itself diverge);
//   damping in [0, force_max / (2 pi f_ref q_ref)], f_ref = 16 Hz: an oscillation of amplitude
//     q_ref at 16 Hz keeps the damper force alone inside the force envelope. 16 Hz, not lower,
//     because that is what the force loop was measured to track: with the demo's design (the
//     models identified from the simulated rig, reports/demo/design.json), case 1 at 1.3 times its
//     flutter onset, 12 s lock-step runs, plunge damping 20 kg/s tracks (NRMSE 4 %), 21.2 already
//     degrades it (47 %) and 24 breaks it (213 %, a 7.9 Hz force-loop oscillation); the 10 Hz
//     bound (31.8 kg/s) would admit those.
// For the default limits (100 N / 0.1 m, 5 N m / 0.6 rad) that is plunge k0 <= 2000 N/m,
// k2 <= 8e5 N/m^3, c <= 19.9 kg/s; pitch k0 <= 16.7, k2 <= 185, c <= 0.166: both test cases' laws
// lie inside.
#include <cmath>
#include <string>

#include "common/limits.h"
#include "common/virtual_law.h"

namespace vsds {

struct LiveRange {
  double min = 0, max = 0;
  bool Contains(double v) const noexcept { return v >= min && v <= max; }  // NaN: never
};

struct LiveBounds {
  static constexpr int kBoundedTerms = 3;  // k0, k1, k2: a cubic hardening law
  LiveRange stiffness[VirtualLaw::kMaxTerms];
  int terms = 0;  // bounded coefficients; a change of a higher one is refused
  LiveRange damping;

  // Empty when usable: every range finite with min <= max, damping.min >= 0, 1 <= terms <= kMax.
  std::string Validate() const {
    if (terms < 1 || terms > VirtualLaw::kMaxTerms) return "stiffness_poly: expected 1 to 8 ranges";
    auto bad = [](const LiveRange& r) {
      return !std::isfinite(r.min) || !std::isfinite(r.max) || !(r.min <= r.max);
    };
    for (int i = 0; i < terms; ++i) {
      if (bad(stiffness[i])) {
        return "stiffness_poly[" + std::to_string(i) + "]: expected finite [min, max], min <= max";
      }
    }
    if (bad(damping) || damping.min < 0)
      return "damping: expected finite [min, max], 0 <= min <= max";
    return "";
  }
};

inline LiveBounds DefaultLiveBounds(const Limits& limits) {
  const double kPi = 3.14159265358979323846;
  const double q_ref = 0.5 * std::fmax(std::fabs(limits.position_min), limits.position_max);
  const double f_ref_hz = 16.0;
  LiveBounds b;
  b.terms = LiveBounds::kBoundedTerms;
  for (int i = 0; i < b.terms; ++i)
    b.stiffness[i] = {0.0, limits.force_max / std::pow(q_ref, i + 1)};
  b.damping = {0.0, limits.force_max / (2 * kPi * f_ref_hz * q_ref)};
  return b;
}

}  // namespace vsds
