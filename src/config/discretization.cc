#include "config/discretization.h"

namespace vsds::config {

const char* ToString(Discretization d) {
  switch (d) {
    case Discretization::kDare:
      return "dare";
    case Discretization::kZoh:
      return "zoh";
    case Discretization::kTustin:
      return "tustin";
  }
  return "unknown";
}

bool StringToDiscretization(const std::string& name, Discretization* d) {
  for (Discretization candidate : kAllDiscretizations) {
    if (name == ToString(candidate)) {
      *d = candidate;
      return true;
    }
  }
  return false;
}

std::string UnknownDiscretizationMessage(const std::string& name) {
  std::string names = "expected ";
  const size_t count = sizeof(kAllDiscretizations) / sizeof(kAllDiscretizations[0]);
  for (size_t i = 0; i < count; ++i) {
    if (i > 0) names += i + 1 == count ? " or " : ", ";
    names += std::string("\"") + ToString(kAllDiscretizations[i]) + "\"";
  }
  return names + ", got \"" + name + "\"";
}

}  // namespace vsds::config
