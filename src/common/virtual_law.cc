#include "common/virtual_law.h"

#include <cmath>

#include "common/error.h"

namespace vsds {

VirtualLaw VirtualLaw::FromCoefficients(const std::vector<double>& stiffness_poly, double damping,
                                        const std::string& what) {
  if (stiffness_poly.empty()) {
    throw InputError(what + ": stiffness_poly: expected at least one coefficient [k0, k1, ...], " +
                     "got an empty array");
  }
  if (stiffness_poly.size() > size_t(kMaxTerms)) {
    throw InputError(what + ": stiffness_poly has " + std::to_string(stiffness_poly.size()) +
                     " coefficients; at most " + std::to_string(kMaxTerms) + " are supported");
  }
  VirtualLaw law;
  for (size_t i = 0; i < stiffness_poly.size(); ++i) {
    if (!std::isfinite(stiffness_poly[i])) {
      throw InputError(what + ": stiffness_poly: non-finite coefficient " + std::to_string(i));
    }
    law.stiffness_poly[i] = stiffness_poly[i];
  }
  if (!std::isfinite(damping)) throw InputError(what + ": damping: expected a finite number");
  if (damping < 0.0) throw InputError(what + ": damping: expected a damping >= 0");
  law.terms = int(stiffness_poly.size());
  law.damping = damping;
  return law;
}

std::vector<double> VirtualLaw::Coefficients() const {
  return std::vector<double>(stiffness_poly, stiffness_poly + terms);
}

bool VirtualLaw::operator==(const VirtualLaw& o) const noexcept {
  if (terms != o.terms || damping != o.damping) return false;
  for (int i = 0; i < terms; ++i) {
    if (stiffness_poly[i] != o.stiffness_poly[i]) return false;
  }
  return true;
}

}  // namespace vsds
