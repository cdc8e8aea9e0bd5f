#pragma once
// The MESO observer gains p1, p2, p3 of system.md section 4, the one type every stage uses (the
// observer, its tuner, the design file, the controller config, the runtime). The default is the
// source's hand-tuned set, written here once.
#include <string>

namespace vsds {

struct MesoGains {
  double p1 = 90;     // 1/s
  double p2 = 20000;  // 1/s²
  double p3 = 80000;  // 1/s³
  // All finite and > 0, and p1 p2 > p3 (the Routh–Hurwitz condition for a stable observer).
  bool IsValid(std::string* error) const;
};

// The source's hand-tuned gains (90, 20000, 80000): the reference tunings are compared with.
inline MesoGains HandTunedMesoGains() { return MesoGains{}; }

}  // namespace vsds
