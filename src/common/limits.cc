#include "common/limits.h"

#include <cmath>

namespace vsds {

std::string Limits::Validate() const {
  if (!(voltage_max_v > 0) || !std::isfinite(voltage_max_v))
    return "voltage_max_v must be a positive number";
  if (!(slew_v_per_s > 0) || !std::isfinite(slew_v_per_s)) return "slew_v_per_s must be > 0";
  if (!(position_min < position_max) || !std::isfinite(position_min) ||
      !std::isfinite(position_max))
    return "position envelope must satisfy position_min < position_max";
  if (!(force_max > 0) || !std::isfinite(force_max)) return "force_max must be > 0";
  return "";
}

Limits DefaultPlungeLimits() { return Limits{10.0, 1e5, -0.1, 0.1, 100.0}; }

Limits DefaultPitchLimits() { return Limits{10.0, 1e5, -0.6, 0.6, 5.0}; }

Limits DefaultLimits(const std::string& dof_name) {
  return dof_name == "pitch" ? DefaultPitchLimits() : DefaultPlungeLimits();
}

}  // namespace vsds
