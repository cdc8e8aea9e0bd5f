// libFuzzer target: MATLAB logs through libmatio (ingest::LoadLog on a .mat file), v5 and v7.3
// (the file's header decides), flat vectors and the dSPACE ControlDesk struct layout.
#include "fuzz_util.h"
#include "ingest/log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vsds::fuzz::WriteInput(data, size, ".mat");
  vsds::ingest::LogSelection sel;
  sel.min_samples = 2;
  sel.mat73_time_limit_s = 2;  // a healthy seed reads in milliseconds; libFuzzer's -timeout is 20 s
  vsds::fuzz::ExpectCleanOutcome([&] { vsds::ingest::LoadLog(path, sel); });
  sel.output = "F";  // the dSPACE seeds name their output signal ".../F"
  vsds::fuzz::ExpectCleanOutcome([&] { vsds::ingest::LoadLog(path, sel); });
  return 0;
}
