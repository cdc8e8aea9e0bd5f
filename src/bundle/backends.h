#pragma once
// The rig backends `vsds run` offers, in one list (backends.cc): adding a backend is its own file
// plus one line there. The CLI help, RunOptions::IsValid and the README table read this registry.
#include "runtime/backend_registry.h"

namespace vsds::bundle {

const runtime::BackendRegistry& RunBackends();

}  // namespace vsds::bundle
