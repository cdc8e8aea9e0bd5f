#include "common/error.h"

#include <cstdio>
#include <cstdlib>

#include "common/text.h"

namespace vsds {

Error::Error(const std::string& what)
    : std::runtime_error(EscapeText(what, /*escape_backslash=*/false)) {}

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
