#pragma once
// MAT files written by vsds, for MATLAB and Octave (README "MATLAB/Octave files"). One writer for
// every MAT file vsds produces (chirp logs, run logs, exported models and controller configs), on
// libmatio, in either of the two formats MATLAB reads today:
//   * v5   (MATLAB 5 to 7.x `-v7`): zlib-compressed, any MATLAB or Octave opens it; 2 GiB per
//          variable;
//   * v7.3 (HDF5): no size limit, variables can be appended in chunks (long run logs).
//
// Layout (what `vsds identify` reads back, src/ingest/log.h): every signal of a log is a top-level
// double column vector named like its CSV column; `units` is a struct with one char field per
// signal (its unit), `metadata` a struct with one char field per `# key: value` line of the CSV.
// A JSON file becomes one struct variable: objects are structs, a number a double scalar, an array
// of numbers a column vector, an array of equal-length number arrays a matrix (the rows of vsds's
// matrices: [[a11, a12], [a21, a22]] is A(i, k)), true/false logical scalars, a string a char row,
// null and JSON's non-finite placeholder an empty matrix ([]) or NaN inside a matrix, any other
// array a column cell array: the mapping of MATLAB's own jsondecode, so `s.model.A` is the model's
// A and `s.controller.dofs.plunge.discrete.Kx` the gain of that name.
// Text is stored as UTF-16 code units (MATLAB's char), so "N·m" reads as N·m in MATLAB.
//
// The file is written through AtomicFileWriter (common/atomic_file.h): a temporary file that is
// renamed over the destination only by Commit(); a writer destroyed without Commit() leaves the
// destination untouched. Values are written exactly (doubles are copied bit for bit).
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/atomic_file.h"
#include "common/json_io.h"

namespace vsds::matfile {

enum class MatVersion { kV5, kV73 };

// "5" / "7.3".
const char* MatVersionName(MatVersion v);
// Parses "5" or "7.3" (what --mat-version takes); InputError naming `what` otherwise.
MatVersion ParseMatVersion(const std::string& text, const std::string& what);
// True when `path` ends in ".mat" (case-insensitive): the CLI writes MAT for such an --out.
bool IsMatPath(const std::string& path);

// True when `name` is a MATLAB variable or field name: a letter, then letters, digits or '_', at
// most 63 characters.
bool IsValidMatName(const std::string& name);

// One signal of a log: a column of `data` under `name`, with its unit ("" for none).
struct MatSignal {
  std::string name;
  std::string unit;
  const std::vector<double>* data = nullptr;
};

class MatWriter {
 public:
  // Creates the temporary file and opens it with matio. Throws InputError naming `path` when it
  // cannot be created.
  MatWriter(const std::string& path, MatVersion version);
  // With the temporary file's options (a run log's kept ".partial").
  MatWriter(const std::string& path, MatVersion version,
            const AtomicFileWriter::Options& file_options);
  ~MatWriter();  // without Commit(): the temporary file is removed, the destination untouched
  MatWriter(const MatWriter&) = delete;
  MatWriter& operator=(const MatWriter&) = delete;

  // A double column vector (n x 1). Throws InputError for an invalid name or one written twice.
  void WriteColumn(const std::string& name, const double* data, size_t n);
  // v7.3 only: appends `n` values to the column vector `name` (created by the first call), so a
  // long log is written in chunks with bounded memory (matio's Mat_VarWriteAppend). InputError on
  // a v5 file, whose variables are written whole.
  void AppendColumn(const std::string& name, const double* data, size_t n);
  // A double matrix given column-major (rows x cols).
  void WriteMatrix(const std::string& name, const double* column_major, size_t rows, size_t cols);
  // A struct of char fields in the given order (units, metadata). Every key must be a valid name.
  void WriteTextStruct(const std::string& name,
                       const std::vector<std::pair<std::string, std::string>>& fields);
  // A JSON value converted as described above. Object keys that are not valid MATLAB names are
  // refused with an InputError naming the key path (vsds files use none).
  void WriteJson(const std::string& name, const Json& value);

  // A log: each signal as a column, then `units` and `metadata`. All signals must have the same
  // length.
  void WriteLog(const std::vector<MatSignal>& signals,
                const std::vector<std::pair<std::string, std::string>>& metadata);

  // Closes the MAT file and renames it over the destination. Throws Error on an I/O failure (the
  // destination is then untouched).
  void Commit();

  const std::string& path() const { return path_; }
  const std::string& temporary_path() const;
  MatVersion version() const { return version_; }

 private:
  struct State;
  void Put(void* var);  // writes and frees a matvar_t
  std::string path_;
  MatVersion version_;
  std::unique_ptr<State> state_;
  std::vector<std::string> names_;
  std::vector<std::string> appending_;  // columns AppendColumn has created
};

// Writes one JSON document (a model or controller config as read from its file) as the single
// struct variable `variable` of a new MAT file at `path`.
void WriteJsonMat(const std::string& path, MatVersion version, const std::string& variable,
                  const Json& document);

}  // namespace vsds::matfile
