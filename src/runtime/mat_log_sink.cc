#include "runtime/mat_log_sink.h"

#include <string>
#include <utility>
#include <vector>

#include "common/error.h"

namespace vsds::runtime {
namespace {

AtomicFileWriter::Options PartialFile() {
  AtomicFileWriter::Options o;
  o.temporary_suffix = ".partial";  // as the CSV log: a run that fails leaves RUN.mat.partial
  o.keep_on_failure = true;
  return o;
}

}  // namespace

MatLogSink::MatLogSink(const std::string& path,
                       const std::vector<std::pair<std::string, std::string>>& metadata)
    : writer_(path, matfile::MatVersion::kV73, PartialFile()), metadata_(metadata) {
  for (const auto& kv : metadata_) {
    if (!matfile::IsValidMatName(kv.first)) {
      throw InputError(path + ": metadata key '" + kv.first + "' is not a MATLAB field name");
    }
  }
  chunk_.assign(LogColumns().size(), std::vector<double>(kChunkRecords));
}

void MatLogSink::Write(const LogRecord& r) {
  const std::vector<LogColumn>& columns = LogColumns();
  for (size_t c = 0; c < columns.size(); ++c) chunk_[c][in_chunk_] = columns[c].get(r);
  if (++in_chunk_ == kChunkRecords) Flush();
}

void MatLogSink::Flush() {
  if (in_chunk_ == 0) return;
  const std::vector<LogColumn>& columns = LogColumns();
  for (size_t c = 0; c < columns.size(); ++c) {
    writer_.AppendColumn(columns[c].name, chunk_[c].data(), in_chunk_);
  }
  in_chunk_ = 0;
  any_written_ = true;
}

void MatLogSink::Close(const std::vector<std::pair<std::string, std::string>>& trailer) {
  Flush();
  const std::vector<LogColumn>& columns = LogColumns();
  if (!any_written_) {  // a run without records: empty columns, still named
    for (const LogColumn& c : columns) writer_.WriteColumn(c.name, nullptr, 0);
  }
  std::vector<std::pair<std::string, std::string>> units;
  for (const LogColumn& c : columns) units.emplace_back(c.name, c.unit);
  writer_.WriteTextStruct("units", units);
  // The CSV's trailer lines come after its head; a key in both keeps the trailer's value.
  std::vector<std::pair<std::string, std::string>> all = metadata_;
  for (const auto& kv : trailer) {
    bool replaced = false;
    for (auto& existing : all) {
      if (existing.first == kv.first) {
        existing.second = kv.second;
        replaced = true;
      }
    }
    if (!replaced) all.push_back(kv);
  }
  writer_.WriteTextStruct("metadata", all);
  writer_.Commit();
}

}  // namespace vsds::runtime
