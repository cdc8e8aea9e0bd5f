// libFuzzer target: CSV and whitespace-separated text logs (ingest::LoadLog). The first byte picks
// the extension and the selection, the rest is the file: .csv with named columns, a headerless
// .dat selected by index with a sample time, or a .txt whose first line decides.
#include "fuzz_util.h"
#include "ingest/log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t mode = data[0] % 3;
  static const char* const kExtension[] = {".csv", ".dat", ".txt"};
  const std::string path = vsds::fuzz::WriteInput(data + 1, size - 1, kExtension[mode]);
  vsds::ingest::LogSelection sel;
  if (mode == 1) {
    sel.input = "1";
    sel.output = "2";
    sel.sample_time_s = 1e-3;
  }
  sel.min_samples = 2;
  vsds::fuzz::ExpectCleanOutcome([&] { vsds::ingest::LoadLog(path, sel); });
  return 0;
}
