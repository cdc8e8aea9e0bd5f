#include "config/discretization.h"

#include "common/enum_names.h"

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
  return StringToEnum(name, kAllDiscretizations, ToString, d);
}

std::string UnknownDiscretizationMessage(const std::string& name) {
  return "expected " + EnumNameList(kAllDiscretizations, ToString, "\"") + ", got \"" + name + "\"";
}

}  // namespace vsds::config
