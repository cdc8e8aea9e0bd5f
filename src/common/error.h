#pragma once
// The vsds error policy (one for the whole library; README "Developer notes" repeats it):
//
//  * Bad user input (a file that does not parse, a missing or ill-typed key, an inconsistent
//  option,
//    a log with NaN or ragged rows) throws vsds::InputError. Its message is one line that names the
//    file and the line or key and says what was expected. The CLI maps it to exit status 2.
//  * A computation that ran on valid input but cannot produce a trustworthy result (no stabilizing
//    Riccati solution, an unstable sampled-data loop, a fit that diverged) throws
//    vsds::ComputationError, saying why. The CLI maps it to exit status 1.
//  * A broken internal invariant (a programming error) is VSDS_CHECK, which aborts with file:line.
//    It is never used for anything a user can cause.
//  * Real-time code (the runtime step, observer and controller steps) never throws, never allocates
//    and never prints: it returns status codes and the runtime goes to its safe state.
//  * Library code never prints to stdout/stderr; reports are returned as strings or structs and the
//    thin apps/ layer prints them.
#include <stdexcept>
#include <string>

namespace vsds {

// Every message is passed through EscapeText (common/text.h): a user-supplied name with a newline
// or a non-UTF-8 byte cannot break the one-line rule or the terminal; it shows as \n or \xHH.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what);
  explicit Error(const char* what) : Error(std::string(what)) {}
};

// Bad usage or bad input: exit status 2.
class InputError : public Error {
 public:
  using Error::Error;
};

// A computation that failed on valid input: exit status 1.
class ComputationError : public Error {
 public:
  using Error::Error;
};

// Exit status of the CLI for an exception (0 is never returned here).
int ExitStatusFor(const std::exception& e);

[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace vsds

// Internal invariant check: aborts with the location. Not for user-caused conditions.
#define VSDS_CHECK(cond, msg)                                           \
  do {                                                                  \
    if (!(cond)) ::vsds::CheckFailed(#cond, __FILE__, __LINE__, (msg)); \
  } while (0)
