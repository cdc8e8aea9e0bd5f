#include "control/controller_kind.h"

namespace vsds::control {

namespace {
constexpr ControllerKind kKinds[] = {ControllerKind::kUieLqg, ControllerKind::kLqg};
}  // namespace

const char* ToString(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kUieLqg:
      return "uie-lqg";
    case ControllerKind::kLqg:
      return "lqg";
  }
  return "unknown";
}

bool StringToControllerKind(const std::string& name, ControllerKind* kind) {
  for (ControllerKind k : kKinds) {
    if (name == ToString(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

std::vector<std::string> ControllerKindNames() {
  std::vector<std::string> names;
  for (ControllerKind k : kKinds) names.push_back(ToString(k));
  return names;
}

}  // namespace vsds::control
