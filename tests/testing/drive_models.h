#pragma once
// The two drive models of ../shared/spec/system.md section 3, as the tests' one copy: continuous
// time, input voltage [V], output force [N] (plunge) or torque [N m] (pitch), D = 0, named as
// data/models/*.json name them. Tests check the library against them (closed forms, identification
// back from simulated data).
#include "common/state_space.h"

namespace vsds::testing {

StateSpaceModel SpecPlungeDrive();
StateSpaceModel SpecPitchDrive();

}  // namespace vsds::testing
