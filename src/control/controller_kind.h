#pragma once
// Which force controller a run uses, with its name/parse pair (Ceres types.h style). The names
// are the public contract of `vsds run --controller` (interfaces.md).
#include <string>
#include <vector>

namespace vsds::control {

enum class ControllerKind {
  kUieLqg,  // "uie-lqg": LQG with the unknown-input estimator (system.md section 5)
  kLqg,     // "lqg": the same controller with d̂_e ≡ 0 ("standard LQG" of the comparisons)
};

const char* ToString(ControllerKind kind);
// False (and *kind untouched) for any other name.
bool StringToControllerKind(const std::string& name, ControllerKind* kind);
// Every kind's name, in declaration order (for CLI checks and help).
std::vector<std::string> ControllerKindNames();

}  // namespace vsds::control
