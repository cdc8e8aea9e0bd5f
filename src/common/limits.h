#pragma once
// The command and envelope limits of one DOF, the one type every stage uses: what a design file's
// `limits` block holds, what the controller config carries and what the runtime's safety
// supervisor enforces. The one set of defaults is DefaultLimits() below, documented (with the
// reasons) in data/designs/README.md; a design that omits a key gets that default.
#include <string>

namespace vsds {

struct Limits {
  double voltage_max_v = 0;  // |u| saturation (drive amplifier input range) [V]
  double slew_v_per_s = 0;   // |du/dt| limit [V/s]
  double position_min = 0;   // envelope on the encoder position [m (plunge) or rad (pitch)]
  double position_max = 0;
  double force_max = 0;  // envelope on |force_n| (plunge, N) or |torque_nm| (pitch, N·m)

  // Empty when usable: voltage_max_v, slew_v_per_s, force_max finite and > 0, and
  // position_min < position_max, both finite. Otherwise what is wrong (naming the key).
  std::string Validate() const;
};

// data/designs/README.md "Limits": ±10 V (the DAQ's analog output range), 1e5 V/s (one full-range
// step per 10 kHz period), ±0.1 m / ±0.6 rad (beyond the test cases' LCOs), 100 N / 5 N·m (a few
// times the largest virtual-spring force inside the envelope).
Limits DefaultPlungeLimits();
Limits DefaultPitchLimits();
// By DOF name: "pitch" -> DefaultPitchLimits(), anything else -> DefaultPlungeLimits().
Limits DefaultLimits(const std::string& dof_name);

}  // namespace vsds
