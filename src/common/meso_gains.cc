#include "common/meso_gains.h"

#include <cmath>
#include <sstream>

namespace vsds {

bool MesoGains::IsValid(std::string* error) const {
  std::ostringstream why;
  const double p[3] = {p1, p2, p3};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(p[i]) || p[i] <= 0.0) {
      why << "p" << (i + 1) << " must be a finite number > 0, got " << p[i];
      if (error) *error = why.str();
      return false;
    }
  }
  if (!(p1 * p2 > p3)) {
    why << "p1·p2 must exceed p3 for a stable observer (Routh–Hurwitz), got p1·p2 = " << p1 * p2
        << " <= p3 = " << p3;
    if (error) *error = why.str();
    return false;
  }
  return true;
}

}  // namespace vsds
