#pragma once
// The one JSON reader and writer of each shared concept (virtual_law.h, limits.h, meso_gains.h),
// used by every file format that embeds them (scenario, design, controller config, MESO file).
// Readers throw InputError naming the file and the key path (JsonReader).
#include "common/json_io.h"
#include "common/limits.h"
#include "common/meso_gains.h"
#include "common/virtual_law.h"

namespace vsds {

// {"stiffness_poly": [k0, k1, ...], "damping": c}: at least one and at most
// VirtualLaw::kMaxTerms finite coefficients, damping >= 0.
VirtualLaw ReadVirtualLaw(const JsonReader& r);
Json VirtualLawToJson(const VirtualLaw& law);

// {"voltage_max_v", "slew_v_per_s", "position_min", "position_max", "force_max"}. Every key is
// required, unless `defaults` is given: then a missing key takes the default's value.
Limits ReadLimits(const JsonReader& r, const Limits* defaults = nullptr);
Json LimitsToJson(const Limits& limits);

// {"p1", "p2", "p3"}: positive, p1 p2 > p3 (a stable observer). WriteMesoGains sets the three keys
// in the object *j and leaves its other keys alone.
MesoGains ReadMesoGains(const JsonReader& r);
void WriteMesoGains(const MesoGains& gains, Json* j);

}  // namespace vsds
