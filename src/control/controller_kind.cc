#include "control/controller_kind.h"

#include "common/enum_names.h"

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
  return StringToEnum(name, kKinds, ToString, kind);
}

std::vector<std::string> ControllerKindNames() { return EnumNames(kKinds, ToString); }

}  // namespace vsds::control
