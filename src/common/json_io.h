#pragma once
// JSON reading and writing for vsds files.
//
// Every vsds file carries "format": "vsds.<kind>/<version>". Loaders go through JsonReader, which
// remembers the file and the key path so that every error names both, e.g.
//   design.json: key 'dofs.plunge.lqi.output_weight': expected a number or a matrix, got a string
// Matrices are arrays of rows ([[a11, a12], [a21, a22]]; a column vector is [[b1], [b2]]).
#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace vsds {

using Json = nlohmann::json;

// Converts a matrix to an array of rows. Non-finite entries are written as null (JSON has no NaN)
// and rejected on reading.
Json MatrixToJson(const Eigen::MatrixXd& m);
// A number that may be absent: the number, or null (read back by JsonReader::GetOptionalDouble).
Json OptionalNumberToJson(const std::optional<double>& v);
// A vector as a flat JSON array (for pole lists etc., not for matrices).
Json VectorToJson(const Eigen::VectorXd& v);

// Parses an array of rows. `where` names the source for errors ("file: key 'A'"). Throws
// InputError for non-arrays, empty or ragged rows, non-numbers and non-finite values.
Eigen::MatrixXd MatrixFromJson(const Json& j, const std::string& where);

// A finite number, or null (JSON has no NaN or infinity; JsonReader::GetDoubleOrNan reads it back).
inline Json FiniteOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

// Deepest nesting of arrays and objects accepted. vsds files nest at most about 8 levels (a matrix
// row inside a DOF inside "dofs"); deeper input is refused while parsing, before anything recurses
// over it (copying or dumping 100 000 levels overflows the stack).
inline constexpr size_t kMaxJsonDepth = 64;

// Reads and parses a JSON file (which must be a regular file). Throws InputError.
Json ReadJsonFile(const std::string& path);
// Parses JSON text from `source_name` (used in messages), strictly: syntax errors and numbers
// beyond the double range (1e400) name the line, column and key path; nesting deeper than
// kMaxJsonDepth and a key repeated within one object are refused naming the key path. No
// nlohmann exception escapes: every failure is an InputError.
Json ParseJson(const std::string& text, const std::string& source_name);

// Pretty-prints `j` and writes it atomically (temp file + rename).
void WriteJsonFileAtomically(const std::string& path, const Json& j);

// A view of one JSON object inside a file, for loaders. All getters throw InputError naming the
// file and the full key path when the key is missing or has the wrong type.
class JsonReader {
 public:
  // `source` is the file name (or "<stdin>"), `path` the key path of `node` ("" for the root).
  JsonReader(const Json& node, std::string source, std::string path = "");

  // Reads `path` and wraps its root.
  static JsonReader FromFile(const std::string& path, Json* storage);

  bool Has(const std::string& key) const;
  const Json& Raw() const { return node_; }
  const std::string& source() const { return source_; }
  const std::string& path() const { return path_; }  // the key path of this object
  // "file: key 'a.b'" (or "file" for the root), for composing messages.
  std::string Where(const std::string& key = "") const;

  JsonReader Child(const std::string& key) const;  // must be an object
  std::vector<std::string> Keys() const;           // of this object, sorted

  double GetDouble(const std::string& key) const;
  double GetDouble(const std::string& key, double default_value) const;
  // A finite number or null (nullopt); the key must be present.
  std::optional<double> GetOptionalDouble(const std::string& key) const;
  // A number that must be > 0 (rates, time constants, weights that define norms).
  double GetPositiveDouble(const std::string& key) const;
  // An integer in the range of int (4294967297 is refused, not wrapped to 1).
  int GetInt(const std::string& key) const;
  int GetInt(const std::string& key, int default_value) const;
  bool GetBool(const std::string& key, bool default_value) const;
  // A non-negative integer in the range of uint64_t (counts, seeds).
  uint64_t GetUint64(const std::string& key) const;
  // A required true or false.
  bool GetBool(const std::string& key) const;
  // A number, or null read as NaN: how the writers store a non-finite figure (an infinite gain
  // margin, an undefined ratio) in a report. The key must be present; a report prints NaN "n/a".
  double GetDoubleOrNan(const std::string& key) const;
  // An array of strings.
  std::vector<std::string> GetStrings(const std::string& key) const;
  // The objects of the array at `key`, each a reader with its own key path ("key[2]"), so a
  // message names the element. The readers refer into this node: it must outlive them.
  std::vector<JsonReader> GetObjects(const std::string& key) const;
  std::string GetString(const std::string& key) const;
  std::string GetString(const std::string& key, const std::string& default_value) const;
  Eigen::MatrixXd GetMatrix(const std::string& key) const;
  // Flat array of numbers.
  Eigen::VectorXd GetVector(const std::string& key) const;
  // A scalar or a matrix: the scalar s becomes s·I of size n×n; a matrix must be n×n.
  Eigen::MatrixXd GetScalarOrSquareMatrix(const std::string& key, int n) const;

  // Checks "format" == "<kind>/<version>" exactly, for a supported version; returns the version.
  // Missing key, a different kind or an unknown version → InputError naming the file and key.
  int RequireFormat(const std::string& kind, const std::vector<int>& supported_versions) const;

  // Refuses any key of this object not in `allowed`, naming it and the allowed ones. For objects
  // where a misspelt key would silently fall back to a default (limits, safety settings).
  void RequireKnownKeys(std::initializer_list<std::string_view> allowed) const;

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;

 private:
  const Json& Get(const std::string& key) const;
  std::string KeyPath(const std::string& key) const;

  const Json& node_;
  std::string source_;
  std::string path_;
};

// The JSON type name of `j` ("a number", "a string", ...), for error messages.
std::string JsonTypeName(const Json& j);

}  // namespace vsds
