// libFuzzer targets: every vsds JSON format through its own loader. One source, compiled once per
// format with VSDS_FUZZ_JSON_KIND set (tests/fuzz/CMakeLists.txt), so each format has its own
// target and seed corpus.
#include "common/json_io.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "config/controller_config.h"
#include "fuzz_util.h"
#include "observer/meso_file.h"
#include "riccati/riccati_io.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "synthesis/design.h"

#define VSDS_KIND_config 1
#define VSDS_KIND_design 2
#define VSDS_KIND_model 3
#define VSDS_KIND_scenario 4
#define VSDS_KIND_rig 5
#define VSDS_KIND_meso 6
#define VSDS_KIND_riccati 7
#define VSDS_KIND_VALUE(k) VSDS_KIND_##k
#define VSDS_KIND(k) VSDS_KIND_VALUE(k)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vsds::fuzz::WriteInput(data, size, ".json");
  vsds::fuzz::ExpectCleanOutcome([&] {
#if VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_config
    vsds::config::LoadControllerConfig(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_design
    vsds::synthesis::LoadDesign(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_model
    vsds::LoadModel(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_scenario
    vsds::sim::LoadScenario(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_rig
    vsds::sim::LoadRigParameters(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_meso
    vsds::observer::ReadMesoFile(path);
#elif VSDS_KIND(VSDS_FUZZ_JSON_KIND) == VSDS_KIND_riccati
    vsds::Json storage;
    const vsds::JsonReader r = vsds::JsonReader::FromFile(path, &storage);
    vsds::riccati::RiccatiProblemFromJson(r);
#else
#error "VSDS_FUZZ_JSON_KIND must name a JSON format"
#endif
  });
  return 0;
}
