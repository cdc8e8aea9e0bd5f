#pragma once
// The run log as a MATLAB/Octave MAT file (`vsds run --log RUN.mat`), written by the LogWriter's
// thread. Layout of src/matfile/mat_writer.h: each column of LogColumns() is a double column vector
// under its CSV name, `units` holds their units, `metadata` the `# key: value` lines of the CSV
// (the run's metadata and, as the CSV's trailer does, how it ended).
//
// Always MAT v7.3, appended in chunks of kChunkRecords (matio's Mat_VarWriteAppend on HDF5): the
// memory is bounded by one chunk per column whatever the run's length, the data is written once
// (no temporary column file to read back at close, which a v5 file would need because a v5
// variable is written whole with its size up front), and v7.3 has no 2 GiB limit per variable.
// Like the CSV, the file is RUN.mat.partial until a clean Close() renames it (kept on failure).
#include <string>
#include <utility>
#include <vector>

#include "matfile/mat_writer.h"
#include "runtime/log_writer.h"

namespace vsds::runtime {

class MatLogSink {
 public:
  // 4096 records of 33 columns: about 1 MiB of buffer, 0.4 s of a 10 kHz loop per append.
  static constexpr size_t kChunkRecords = 4096;

  // Creates RUN.mat.partial. Throws InputError when it cannot be created or a metadata key is not
  // a MATLAB field name.
  MatLogSink(const std::string& path,
             const std::vector<std::pair<std::string, std::string>>& metadata);
  // Buffers one record; appends the chunk when full. Throws Error on a write failure.
  void Write(const LogRecord& r);
  // Appends the last chunk, writes units and metadata (with `trailer`) and renames the file.
  void Close(const std::vector<std::pair<std::string, std::string>>& trailer);

 private:
  void Flush();
  matfile::MatWriter writer_;
  std::vector<std::pair<std::string, std::string>> metadata_;
  std::vector<std::vector<double>> chunk_;  // one buffer per column
  size_t in_chunk_ = 0;
  bool any_written_ = false;
};

}  // namespace vsds::runtime
