#pragma once
// What the simulated-rig tests share: the committed scenarios and the default rig without noise.
#include <string>

#include "sim/rig.h"
#include "sim/scenario.h"
#include "testing/test_paths.h"

namespace vsds::sim::fixtures {

// data/scenarios/caseN.json.
inline Scenario Case(int n) {
  return LoadScenario(vsds::testing::SourceDir() + "/data/scenarios/case" + std::to_string(n) +
                      ".json");
}

// The default rig with every noise source, the quantization and the bias off.
inline RigParameters NoiselessRig() {
  RigParameters r = DefaultRigParameters();
  for (DriveChainParameters* c : {&r.plunge, &r.pitch}) {
    c->input_noise_v = 0.0;
    c->transducer_noise = 0.0;
    c->transducer_resolution = 0.0;
    c->transducer_bias = 0.0;
  }
  return r;
}

}  // namespace vsds::sim::fixtures
