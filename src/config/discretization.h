#pragma once
// How the discrete controller of a DOF is obtained from its continuous design (the design file's
// "discretization" key, the controller config's "discretization_method", `vsds synthesize
// --discretization`):
//   kDare    DARE designs on the ZOH plant augmented with the one-sample computation delay
//            (and the model's input delay): the default, and the only one for a delayed model;
//   kZoh     the continuous controller discretized, exact (zero-order hold) for observer and
//   filter; kTustin  the continuous controller discretized by the bilinear state transition.
// Names are the lower-case "dare", "zoh", "tustin" of the files and the CLI.
#include <string>

namespace vsds::config {

enum class Discretization { kDare, kZoh, kTustin };

// Every value, in the order of the names in messages and --help.
constexpr Discretization kAllDiscretizations[] = {Discretization::kDare, Discretization::kZoh,
                                                  Discretization::kTustin};

// "dare", "zoh" or "tustin".
const char* ToString(Discretization d);
// Exact (case-sensitive) name; false (and *d unchanged) for anything else.
bool StringToDiscretization(const std::string& name, Discretization* d);
// "expected \"dare\", \"zoh\" or \"tustin\", got \"<name>\"": the message for a name that
// StringToDiscretization refused (callers add the file and key).
std::string UnknownDiscretizationMessage(const std::string& name);

}  // namespace vsds::config
