#include "matfile/mat_writer.h"

#include <matio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/text.h"

namespace vsds::matfile {

const char* MatVersionName(MatVersion v) { return v == MatVersion::kV5 ? "5" : "7.3"; }

MatVersion ParseMatVersion(const std::string& text, const std::string& what) {
  if (text == "5") return MatVersion::kV5;
  if (text == "7.3") return MatVersion::kV73;
  throw InputError(what + ": expected 5 or 7.3 (MAT file version), got '" +
                   EscapeText(text, false) + "'");
}

bool IsMatPath(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".mat";
}

bool IsValidMatName(const std::string& name) {
  // 63 = namelengthmax of MATLAB.
  if (name.empty() || name.size() > 63) return false;
  if (!std::isalpha(static_cast<unsigned char>(name[0]))) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

namespace {

struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using Var = std::unique_ptr<matvar_t, VarFreer>;

Var Checked(matvar_t* v, const std::string& what) {
  if (v == nullptr) throw Error("MAT writer: matio could not create " + what);
  return Var(v);
}

// matio copies the data of every variable created without MAT_F_DONT_COPY_DATA; the large log
// columns are created with it (written immediately, while the caller's vector lives).
Var DoubleMatrix(const char* name, const double* data, size_t rows, size_t cols, bool copy) {
  size_t dims[2] = {rows, cols};
  const bool empty = rows == 0 || cols == 0;
  return Checked(Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                               empty ? nullptr : const_cast<double*>(data),
                               copy || empty ? 0 : MAT_F_DONT_COPY_DATA),
                 std::string("the matrix '") + (name ? name : "") + "'");
}

Var Text(const char* name, const std::string& utf8) {
  const std::u16string units = Utf8ToUtf16(utf8);
  size_t dims[2] = {units.empty() ? size_t{0} : size_t{1}, units.size()};
  return Checked(Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UINT16, 2, dims,
                               units.empty() ? nullptr : const_cast<char16_t*>(units.data()), 0),
                 std::string("the text '") + (name ? name : "") + "'");
}

Var Logical(const char* name, bool value) {
  size_t dims[2] = {1, 1};
  uint8_t v = value ? 1 : 0;
  return Checked(Mat_VarCreate(name, MAT_C_UINT8, MAT_T_UINT8, 2, dims, &v, MAT_F_LOGICAL),
                 std::string("the logical '") + (name ? name : "") + "'");
}

// A struct (1 x 1) with the given fields, which it takes over.
Var Struct(const char* name, std::vector<std::pair<std::string, Var>> fields) {
  std::vector<const char*> names;
  for (const auto& f : fields) names.push_back(f.first.c_str());
  size_t dims[2] = {1, 1};
  names.push_back(nullptr);  // matio's field list is null-terminated
  Var s = Checked(Mat_VarCreateStruct2(name, 2, dims, names.data()),
                  std::string("the struct '") + (name ? name : "") + "'");
  for (auto& f : fields) {
    Mat_VarSetStructFieldByName(s.get(), f.first.c_str(), 0, f.second.release());
  }
  return s;
}

// A column cell array (n x 1) of the given elements, which it takes over.
Var Cell(const char* name, std::vector<Var> elements) {
  std::vector<matvar_t*> raw;
  for (auto& e : elements) raw.push_back(e.get());
  size_t dims[2] = {raw.size(), raw.empty() ? size_t{0} : size_t{1}};
  Var c = Checked(
      Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, dims, raw.empty() ? nullptr : raw.data(), 0),
      std::string("the cell array '") + (name ? name : "") + "'");
  for (auto& e : elements) e.release();  // the cell's copy of the pointers owns them now
  return c;
}

bool IsNumberOrNull(const Json& j) { return j.is_number() || j.is_null(); }

double NumberOf(const Json& j) {
  // null inside a matrix is MatrixToJson's non-finite entry.
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

// Rows of equal nonzero length holding only numbers (or null), as a matrix: the vsds matrix form.
bool IsJsonMatrix(const Json& j, size_t* rows, size_t* cols) {
  if (!j.is_array() || j.empty() || !j.front().is_array() || j.front().empty()) return false;
  const size_t n = j.front().size();
  for (const Json& row : j) {
    if (!row.is_array() || row.size() != n) return false;
    if (!std::all_of(row.begin(), row.end(), IsNumberOrNull)) return false;
    if (std::none_of(row.begin(), row.end(), [](const Json& x) { return x.is_number(); })) {
      return false;
    }
  }
  *rows = j.size();
  *cols = n;
  return true;
}

Var FromJson(const char* name, const Json& j, const std::string& where) {
  if (j.is_null()) return DoubleMatrix(name, nullptr, 0, 0, true);
  if (j.is_boolean()) return Logical(name, j.get<bool>());
  if (j.is_number()) {
    const double v = j.get<double>();
    return DoubleMatrix(name, &v, 1, 1, true);
  }
  if (j.is_string()) return Text(name, j.get<std::string>());
  if (j.is_object()) {
    std::vector<std::pair<std::string, Var>> fields;
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string path = where.empty() ? it.key() : where + "." + it.key();
      if (!IsValidMatName(it.key())) {
        throw InputError("key '" + EscapeText(path, false) +
                         "': not a MATLAB field name (a letter, then letters, digits or '_', at "
                         "most 63 characters)");
      }
      fields.emplace_back(it.key(), FromJson(it.key().c_str(), it.value(), path));
    }
    return Struct(name, std::move(fields));
  }
  // Arrays.
  if (j.empty()) return DoubleMatrix(name, nullptr, 0, 0, true);
  size_t rows = 0, cols = 0;
  if (IsJsonMatrix(j, &rows, &cols)) {
    std::vector<double> m(rows * cols);
    for (size_t i = 0; i < rows; ++i) {
      for (size_t k = 0; k < cols; ++k) m[k * rows + i] = NumberOf(j[i][k]);
    }
    return DoubleMatrix(name, m.data(), rows, cols, true);
  }
  if (std::all_of(j.begin(), j.end(), IsNumberOrNull) &&
      std::any_of(j.begin(), j.end(), [](const Json& x) { return x.is_number(); })) {
    std::vector<double> v;
    for (const Json& x : j) v.push_back(NumberOf(x));
    return DoubleMatrix(name, v.data(), v.size(), 1, true);
  }
  std::vector<Var> elements;
  for (size_t k = 0; k < j.size(); ++k) {
    elements.push_back(FromJson(nullptr, j[k], where + "[" + std::to_string(k) + "]"));
  }
  return Cell(name, std::move(elements));
}

}  // namespace

struct MatWriter::State {
  State(const std::string& path, const AtomicFileWriter::Options& options) : file(path, options) {}
  AtomicFileWriter file;
  mat_t* mat = nullptr;
};

MatWriter::MatWriter(const std::string& path, MatVersion version)
    : MatWriter(path, version, AtomicFileWriter::Options()) {}

MatWriter::MatWriter(const std::string& path, MatVersion version,
                     const AtomicFileWriter::Options& file_options)
    : path_(path), version_(version), state_(std::make_unique<State>(path, file_options)) {
  // matio creates the file by name: it reopens (and truncates) the temporary file that
  // AtomicFileWriter created with O_EXCL, and Commit() fsyncs and renames that same file.
  state_->mat = Mat_CreateVer(state_->file.temporary_path().c_str(), nullptr,
                              version == MatVersion::kV5 ? MAT_FT_MAT5 : MAT_FT_MAT73);
  if (state_->mat == nullptr) {
    throw InputError(path + ": cannot create a MAT v" + MatVersionName(version) + " file");
  }
}

MatWriter::~MatWriter() {
  if (state_ && state_->mat != nullptr) Mat_Close(state_->mat);
}

void MatWriter::Put(void* var) {
  Var v(static_cast<matvar_t*>(var));
  const std::string name = v->name ? v->name : "";
  if (!IsValidMatName(name)) {
    throw InputError(path_ + ": '" + EscapeText(name, false) +
                     "' is not a MATLAB variable name (a letter, then letters, digits or '_', at "
                     "most 63 characters)");
  }
  if (std::find(names_.begin(), names_.end(), name) != names_.end()) {
    throw InputError(path_ + ": variable '" + name + "' written twice");
  }
  if (state_->mat == nullptr) throw Error(path_ + ": MAT file already closed");
  // zlib compression is lossless; both formats support it.
  if (Mat_VarWrite(state_->mat, v.get(), MAT_COMPRESSION_ZLIB) != 0) {
    throw Error(path_ + ": writing variable '" + name + "' failed (disk full?)");
  }
  names_.push_back(name);
}

const std::string& MatWriter::temporary_path() const { return state_->file.temporary_path(); }

void MatWriter::AppendColumn(const std::string& name, const double* data, size_t n) {
  if (version_ != MatVersion::kV73) {
    throw InputError(path_ + ": appending to a variable needs MAT v7.3 (v5 variables are whole)");
  }
  const bool first = std::find(appending_.begin(), appending_.end(), name) == appending_.end();
  if (first) {
    if (!IsValidMatName(name) || std::find(names_.begin(), names_.end(), name) != names_.end()) {
      Put(DoubleMatrix(name.c_str(), data, 0, 0, true).release());  // throws the naming error
    }
    if (n == 0) {
      throw Error(path_ + ": the first chunk of column '" + name + "' is empty");
    }
  } else if (n == 0) {
    return;
  }
  if (state_->mat == nullptr) throw Error(path_ + ": MAT file already closed");
  Var v = DoubleMatrix(name.c_str(), data, n, 1, false);
  // Dimension 1 (1-based): the rows of the column vector grow. The first call creates the
  // variable as an extendible (chunked) HDF5 dataset.
  if (Mat_VarWriteAppend(state_->mat, v.get(), MAT_COMPRESSION_ZLIB, 1) != 0) {
    throw Error(path_ + ": appending to variable '" + name + "' failed (disk full?)");
  }
  if (first) {
    appending_.push_back(name);
    names_.push_back(name);
  }
}

void MatWriter::WriteColumn(const std::string& name, const double* data, size_t n) {
  Put(DoubleMatrix(name.c_str(), data, n, 1, false).release());
}

void MatWriter::WriteMatrix(const std::string& name, const double* column_major, size_t rows,
                            size_t cols) {
  Put(DoubleMatrix(name.c_str(), column_major, rows, cols, false).release());
}

void MatWriter::WriteTextStruct(const std::string& name,
                                const std::vector<std::pair<std::string, std::string>>& fields) {
  std::vector<std::pair<std::string, Var>> vars;
  for (const auto& [key, value] : fields) {
    if (!IsValidMatName(key)) {
      throw InputError(path_ + ": " + name + " key '" + EscapeText(key, false) +
                       "' is not a MATLAB field name");
    }
    for (const auto& v : vars) {
      if (v.first == key) throw InputError(path_ + ": " + name + " key '" + key + "' given twice");
    }
    vars.emplace_back(key, Text(key.c_str(), value));
  }
  Put(Struct(name.c_str(), std::move(vars)).release());
}

void MatWriter::WriteJson(const std::string& name, const Json& value) {
  try {
    Put(FromJson(name.c_str(), value, "").release());
  } catch (const InputError& e) {
    throw InputError(path_ + ": " + e.what());
  }
}

void MatWriter::WriteLog(const std::vector<MatSignal>& signals,
                         const std::vector<std::pair<std::string, std::string>>& metadata) {
  std::vector<std::pair<std::string, std::string>> units;
  for (const MatSignal& s : signals) {
    if (s.data == nullptr || s.data->size() != signals.front().data->size()) {
      throw Error(path_ + ": signal '" + s.name + "' has a different length than '" +
                  signals.front().name + "'");
    }
    WriteColumn(s.name, s.data->data(), s.data->size());
    units.emplace_back(s.name, s.unit);
  }
  WriteTextStruct("units", units);
  WriteTextStruct("metadata", metadata);
}

void MatWriter::Commit() {
  if (state_->mat == nullptr) throw Error(path_ + ": MAT file already closed");
  const int rc = Mat_Close(state_->mat);
  state_->mat = nullptr;
  if (rc != 0) throw Error(path_ + ": closing the MAT file failed (disk full?)");
  state_->file.Commit();
}

void WriteJsonMat(const std::string& path, MatVersion version, const std::string& variable,
                  const Json& document) {
  MatWriter w(path, version);
  w.WriteJson(variable, document);
  w.Commit();
}

}  // namespace vsds::matfile
