#pragma once
// Internal to the riccati stage: the Riccati solver's input conditions and its existence
// conditions in PBH form (documented in riccati/riccati.h).
#include "riccati/riccati.h"

namespace vsds::riccati::internal {

// Options, shapes, finiteness, symmetry and definiteness (InputError), then, with
// options.check_pbh, stabilizability and boundary modes unobservable from Q (ComputationError).
void CheckProblem(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o);

}  // namespace vsds::riccati::internal
