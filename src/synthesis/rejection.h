#pragma once
// Disturbance rejection in the flutter band: the force loop's share of spring fidelity.
//
// The transducer measures F_s = F_d + m_r q̈ + F_f (system.md section 3): the rig's own inertia and
// friction act as an additive disturbance on the force the airfoil feels, and the loop leaves
// |S(jω)| = 1 / |1 + L(jω)| of it there. At the flutter frequency the inertia term is an
// apparent stiffness of −m_r ω²: on the default rig 14 % of the pitch spring k_α = 0.3 N·m/rad
// at 1.9 Hz, so |S| = 0.085 (the demo's weights) softens the realized pitch spring by 1.2 % and
// the VSDS flutters early. The design file's "disturbance_rejection" block states the
// requirement; synthesize meets it by raising the LQI integral weight (the integral of the force
// error r − y, whose gain sets |S| ∝ ω/K_i far below the crossover) by the smallest factor that
// gives
//   max |S| over band_hz ≤ max_sensitivity   with   the sampled loop stable and
//   peak |S| over all frequencies ≤ max_peak_sensitivity (M_s ≤ 2: gain margin ≥ 6 dB, phase
//   margin ≥ 29°, the classic robustness bound),
// found on a geometric grid of factors (×√10 from 1 to max_weight_scale), refined by bisection in
// log between the last failing and the first passing factor. A factor of 1 (the design's own
// weight) is kept when it already passes. No factor passing is a ComputationError naming the best
// band |S| found. Why the integral weight and not the UIE's: on the demo's identified pitch model
// the UIE state weight ×100 reaches |S| 0.04 at 2 Hz with M_s 4.4 (gain margin 2.5 dB), ×1000
// (with a faster G_f) M_s 109, while the integral weight ×1e5 gives |S| 0.005 with M_s 1.31
// (gain margin 16 dB): integral action raises the loop gain in the band only.
//
// The ripple band (optional "ripple_band_hz"): above the airfoil's band the force the airfoil
// feels carries the rig's broadband disturbances, the input-referred drive noise and the dry
// friction's steps at the velocity reversals, which the loop leaves as |S| of them there
// (tests/bench/tracking_budget.py measures that share of the tracking NRMSE). Integral action
// cannot reach that band; the UIE's direct term K_d (its state weight) raises the loop gain
// up to the crossover. With a ripple band synthesize raises the UIE state weight by factors of 2
// from 1 up to max_uie_weight_scale, runs the integral-weight search above at each, and keeps
// the factor whose design meets the requirement with the smallest max |S| over the ripple band;
// the first factor that cannot meet it ends the search (a larger UIE weight only raises the
// loop gain further, and with it the peak |S|), and 3 bisections in log between the last
// passing and that factor refine it. The peak bound M_s is what limits the factor.
#include <string>

#include "common/json_io.h"
#include "common/state_space.h"
#include "synthesis/uie_lqg.h"

namespace vsds::synthesis {

struct RejectionDesign {
  bool enabled = false;  // false: the design has no "disturbance_rejection" block
  double band_lo_hz = 0, band_hi_hz = 0;
  double max_sensitivity = 0;
  double max_peak_sensitivity = 2.0;
  double max_weight_scale = 1e8;
  bool ripple = false;  // false: no "ripple_band_hz" (the UIE weight as given)
  double ripple_lo_hz = 0, ripple_hi_hz = 0;
  double max_uie_weight_scale = 256;
};

// Reads {"band_hz": [lo, hi], "max_sensitivity", "max_peak_sensitivity" (2),
// "max_weight_scale" (1e8), "ripple_band_hz": [lo, hi] (optional), "max_uie_weight_scale" (256)}.
// InputError naming the key.
RejectionDesign ReadRejectionDesign(const JsonReader& block);

struct RejectionResult {
  DofSynthesisSummary summary;  // of the chosen weights; its integral_weight_scale is the factor
  int designs_tried = 0;
  std::string BriefReport() const;
};

// SynthesizeDof with the LQI integral weight (and, with a ripple band, the UIE state weight) scaled
// as above (`rejection.enabled` false: the plain SynthesizeDof, factors 1). The summary's loops
// carry the band figures either way.
RejectionResult SynthesizeDofForRejection(const std::string& name, const StateSpaceModel& model,
                                          const DofWeights& weights,
                                          const RejectionDesign& rejection,
                                          SynthesisOptions options);

}  // namespace vsds::synthesis
