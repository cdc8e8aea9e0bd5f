#include "runtime/control_law.h"

#include "common/error.h"

namespace vsds::runtime {

VirtualLaw VirtualLaw::FromCoefficients(const std::vector<double>& stiffness_poly, double damping,
                                        const std::string& what) {
  if (stiffness_poly.size() > size_t(kMaxTerms)) {
    throw InputError(what + ": stiffness_poly has " + std::to_string(stiffness_poly.size()) +
                     " coefficients; the runtime supports at most " + std::to_string(kMaxTerms));
  }
  VirtualLaw law;
  for (size_t i = 0; i < stiffness_poly.size(); ++i) {
    if (!std::isfinite(stiffness_poly[i]))
      throw InputError(what + ": non-finite stiffness coefficient");
    law.stiffness_poly[i] = stiffness_poly[i];
  }
  if (!std::isfinite(damping)) throw InputError(what + ": non-finite damping");
  law.terms = int(stiffness_poly.size());
  law.damping = damping;
  return law;
}

}  // namespace vsds::runtime
