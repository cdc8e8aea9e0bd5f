#include "common/error.h"

#include <cstdio>
#include <cstdlib>

namespace vsds {

int ExitStatusFor(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e) != nullptr) return 2;
  return 1;
}

void CheckFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "vsds internal error: %s:%d: check '%s' failed: %s\n", file, line, expr,
               msg.c_str());
  std::abort();
}

}  // namespace vsds
