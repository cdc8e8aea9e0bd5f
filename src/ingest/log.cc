#include "ingest/log.h"

#include <hdf5.h>
#include <matio.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string_view>

#include "common/error.h"
#include "common/isolated.h"
#include "common/log_metadata.h"
#include "common/read_file.h"
#include "common/text.h"

namespace vsds::ingest {

const char* DetrendName(Detrend d) {
  switch (d) {
    case Detrend::kNone:
      return "none";
    case Detrend::kMean:
      return "mean";
    case Detrend::kLinear:
      return "linear";
  }
  return "?";
}

bool LogSelection::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (input.empty() || output.empty()) return fail("input and output columns must be named");
  if (input == output) return fail("input and output select the same column '" + input + "'");
  if (!(sample_time_s >= 0.0) || !std::isfinite(sample_time_s))
    return fail("sample time must be > 0 (or 0 = from the time column)");
  if (!(sampling_tolerance > 0.0 && sampling_tolerance < 0.5))
    return fail("sampling tolerance must be in (0, 0.5) samples");
  if (min_samples < 2) return fail("min_samples must be at least 2");
  if (decimation < 1) return fail("decimation factor must be >= 1");
  if (!(mat73_time_limit_s >= 0.0 && mat73_time_limit_s <= 86400.0))
    return fail("the MAT v7.3 read deadline must be in [0, 86400] s (0 = from the file size)");
  if (!std::isnan(window_start_s) && !std::isnan(window_end_s) && window_end_s <= window_start_s)
    return fail("time window end must be after its start");
  return true;
}

namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Extension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return Lower(path.substr(dot + 1));
}

std::string_view TrimView(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::string Trim(const std::string& s) { return std::string(TrimView(s)); }

// Parses a whole cell as a double; false when not a number. NaN/Inf parse (and are checked later
// with their own message). std::from_chars (correctly rounded, like strtod, but without the
// string copy and locale) takes the common case; anything it does not accept completely (a
// leading '+', hex floats, out-of-range values) goes through strtod, so what is accepted and the
// values are exactly strtod's.
bool ParseDouble(std::string_view cell, double* value) {
  if (cell.empty()) return false;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (ec == std::errc() && ptr == cell.data() + cell.size()) {
    *value = v;
    return true;
  }
  // Out of range is not an error here: an underflow is strtod's (subnormal or zero) value, an
  // overflow is ±Inf, which CheckFinite refuses with its line.
  const std::string copy(cell);
  char* end = nullptr;
  v = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size()) return false;
  *value = v;
  return true;
}

// A positive integer (1-based column index) or -1.
int ParseIndex(const std::string& s) {
  if (s.empty() || s.size() > 6) return -1;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
  }
  return std::atoi(s.c_str());
}

std::string FormatNumber(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

// Raw signals before preprocessing.
struct RawSignals {
  std::vector<double> t, u, y;
  bool has_time = false;
  // Location of sample k for messages: "file:LINE" for text, "file: sample k" for .mat.
  std::vector<int> line_of_sample;  // text formats only
  std::string format;
  std::map<std::string, std::string> metadata;
};

std::string SampleWhere(const std::string& path, const RawSignals& raw, size_t k,
                        const std::string& signal) {
  if (!raw.line_of_sample.empty()) {
    return path + ":" + std::to_string(raw.line_of_sample[k]) + ": column '" + signal + "'";
  }
  return path + ": signal '" + signal + "' sample " + std::to_string(k + 1);
}

void CheckFinite(const std::string& path, const RawSignals& raw, const std::vector<double>& v,
                 const std::string& name) {
  for (size_t k = 0; k < v.size(); ++k) {
    if (!std::isfinite(v[k])) {
      throw InputError(SampleWhere(path, raw, k, name) + ": " + (std::isnan(v[k]) ? "NaN" : "Inf") +
                       " value; expected a finite number");
    }
  }
}

// Splits text into lines (views into it, without the line break), keeping 1-based line numbers.
std::vector<std::pair<int, std::string_view>> SplitLines(std::string_view text) {
  std::vector<std::pair<int, std::string_view>> lines;
  lines.reserve(static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) + 1);
  size_t pos = 0;
  int number = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.emplace_back(++number, line);
    pos = end + 1;
  }
  return lines;
}

// Comma-separated cells, each trimmed, into `cells` (reused between rows: no allocation per row).
void SplitCsv(std::string_view line, std::vector<std::string_view>* cells) {
  cells->clear();
  size_t pos = 0;
  while (true) {
    const size_t comma = line.find(',', pos);
    cells->push_back(TrimView(
        line.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos)));
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
}

// Whitespace-separated cells (isspace, as operator>> in the C locale).
void SplitWhitespace(std::string_view line, std::vector<std::string_view>* cells) {
  cells->clear();
  size_t i = 0;
  const size_t n = line.size();
  while (true) {
    while (i < n && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i == n) break;
    const size_t b = i;
    while (i < n && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    cells->push_back(line.substr(b, i - b));
  }
}

bool IsBlankOrComment(std::string_view line) {
  const std::string_view t = TrimView(line);
  return t.empty() || t[0] == '#' || t[0] == '%';
}

// Numbered lines of a text log (line number, text without the line end).
using TextLines = std::vector<std::pair<int, std::string_view>>;

// Splits one row with the file's separator (commas when the first data line has one).
void SplitCells(bool comma, std::string_view line, std::vector<std::string_view>* cells) {
  if (comma) {
    SplitCsv(line, cells);
  } else {
    SplitWhitespace(line, cells);
  }
}

// Metadata step of ReadText: the leading "# key: value" lines go into raw->metadata (a key given
// twice is an InputError: a log has one header); blank and comment lines are skipped. Returns the
// index of the first line that is neither, or throws when there is none.
size_t ReadTextMetadata(const std::string& path, const TextLines& lines, RawSignals* raw) {
  size_t first = 0;
  std::map<std::string, int> metadata_line;
  for (; first < lines.size(); ++first) {
    const std::string_view t = TrimView(lines[first].second);
    if (!t.empty() && t[0] == '#') {
      std::string key, value, error;
      if (ParseMetadataLine(t, &key, &value, &error)) {
        const std::string at = path + ":" + std::to_string(lines[first].first) + ": ";
        if (!error.empty()) throw InputError(at + error);
        const auto [it, inserted] = metadata_line.emplace(key, lines[first].first);
        if (!inserted) {
          throw InputError(at + "metadata '" + key + "' given twice (first at line " +
                           std::to_string(it->second) + "); a log has one header");
        }
        raw->metadata[key] = std::move(value);
      }
      continue;
    }
    if (!IsBlankOrComment(t)) break;
  }
  if (first == lines.size()) throw InputError(path + ": no data lines (expected a log)");
  return first;
}

// The layout of a text log as read from its first data line.
struct TextHeader {
  bool comma = false;       // comma-separated (else whitespace-separated)
  bool headerless = false;  // the first line is numbers: columns are named "1", "2", ...
  std::vector<std::string> names;
  int line = 0;           // line number of the header (or first row), for messages
  size_t data_begin = 0;  // index in the lines of the first data row
  int width() const { return static_cast<int>(names.size()); }
};

// Header step of ReadText: separator, header or headerless (every cell of the first line a number,
// unless force_csv), unique column names; sets raw->format.
TextHeader ReadTextHeader(const std::string& path, const TextLines& lines, size_t first,
                          bool force_csv, RawSignals* raw) {
  TextHeader h;
  const std::string_view first_line = lines[first].second;
  h.line = lines[first].first;
  h.comma = first_line.find(',') != std::string_view::npos;
  std::vector<std::string_view> first_cells;
  SplitCells(h.comma, first_line, &first_cells);
  double probe;
  h.headerless = !force_csv;
  for (const auto& c : first_cells) {
    if (!ParseDouble(c, &probe)) h.headerless = false;
  }
  h.data_begin = first;
  if (h.headerless) {
    for (size_t i = 0; i < first_cells.size(); ++i) h.names.push_back(std::to_string(i + 1));
    raw->format = "text";
    return h;
  }
  h.names.assign(first_cells.begin(), first_cells.end());
  for (size_t i = 0; i < h.names.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (h.names[k] == h.names[i]) {
        throw InputError(path + ":" + std::to_string(h.line) + ": duplicate column '" + h.names[i] +
                         "' (columns " + std::to_string(k + 1) + " and " + std::to_string(i + 1) +
                         "); column names must be unique");
      }
    }
  }
  h.data_begin = first + 1;
  raw->format = h.comma ? "csv" : "text with header";
  return h;
}

// The 0-based column of one selected signal: a 1-based index in a headerless file (falling back
// to the conventional index of the default name), a header name otherwise. -1 when not found
// and not required; an InputError naming the choices when required.
int TextColumnOf(const std::string& path, const TextHeader& h, const std::string& what,
                 const std::string& sel_name, bool required,
                 const std::string& conventional_index) {
  const int width = h.width();
  if (h.headerless) {
    int idx = ParseIndex(sel_name);
    if (idx < 0 && !conventional_index.empty()) idx = ParseIndex(conventional_index);
    if (idx < 0) {
      if (!required) return -1;
      throw InputError(path + ": headerless file: " + what +
                       " column must be a 1-based index, got '" + sel_name + "'");
    }
    if (idx < 1 || idx > width) {
      throw InputError(path + ":" + std::to_string(h.line) + ": " + what + " column " +
                       std::to_string(idx) + " does not exist (the file has " +
                       std::to_string(width) + " columns)");
    }
    return idx - 1;
  }
  for (int i = 0; i < width; ++i) {
    if (h.names[i] == sel_name) return i;
  }
  if (!required) return -1;
  std::string avail;
  for (const auto& n : h.names) avail += (avail.empty() ? "" : ", ") + n;
  throw InputError(path + ":" + std::to_string(h.line) + ": unknown " + what + " column '" +
                   sel_name + "' (header has: " + avail + ")");
}

// Selected columns of a text log (time -1: none).
struct TextColumns {
  int u = -1, y = -1, t = -1;
};

// Column selection step of ReadText. A headerless file has a time column only when an index is
// given explicitly; input and output must differ.
TextColumns SelectTextColumns(const std::string& path, const TextHeader& h,
                              const LogSelection& sel) {
  TextColumns c;
  c.u = TextColumnOf(path, h, "input", sel.input, true, sel.input == "u" ? "1" : "");
  c.y = TextColumnOf(path, h, "output", sel.output, true, sel.output == "y" ? "2" : "");
  c.t = h.headerless
            ? (ParseIndex(sel.time) > 0 ? TextColumnOf(path, h, "time", sel.time, true, "") : -1)
            : TextColumnOf(path, h, "time", sel.time, false, "");
  if (c.u == c.y) throw InputError(path + ": input and output select the same column");
  return c;
}

// Rows step of ReadText (and of LoadLogColumns): every non-blank, non-comment line after the
// header is a row of exactly the header's width; the cells of `cols` must be numbers (every cell,
// in a headerless file) and go to `outs` in order. Cells are views into the file text, reused
// between rows (no allocation per row).
void ReadTextRows(const std::string& path, const TextLines& lines, const TextHeader& h,
                  const std::vector<int>& cols, const std::vector<std::vector<double>*>& outs,
                  RawSignals* raw) {
  const int width = h.width();
  const size_t expected = lines.size() - h.data_begin;
  for (std::vector<double>* v : outs) v->reserve(expected);
  raw->line_of_sample.reserve(expected);
  std::vector<std::string_view> cells;
  cells.reserve(h.names.size());
  for (size_t li = h.data_begin; li < lines.size(); ++li) {
    const auto& [number, line] = lines[li];
    if (IsBlankOrComment(line)) continue;
    SplitCells(h.comma, line, &cells);
    // Built only for a message (a string per row would cost more than parsing the row).
    const auto where = [&, number = number] { return path + ":" + std::to_string(number); };
    if (static_cast<int>(cells.size()) != width) {
      throw InputError(where() + ": ragged row: expected " + std::to_string(width) +
                       " fields (as the " + (h.headerless ? "first row" : "header") + "), got " +
                       std::to_string(cells.size()));
    }
    if (h.headerless) {
      // Every cell of a headerless numeric file must be a number.
      for (int c = 0; c < width; ++c) {
        double v;
        if (!ParseDouble(cells[c], &v)) {
          throw InputError(where() + ": column " + std::to_string(c + 1) + ": non-numeric cell '" +
                           std::string(cells[c]) + "'; expected a number");
        }
      }
    }
    for (size_t i = 0; i < cols.size(); ++i) {
      double v;
      if (!ParseDouble(cells[cols[i]], &v)) {
        throw InputError(where() + ": column '" + h.names[cols[i]] + "': non-numeric cell '" +
                         std::string(cells[cols[i]]) + "'; expected a number");
      }
      outs[i]->push_back(v);
    }
    raw->line_of_sample.push_back(number);
  }
}

// Text log: CSV with header (comma-separated, or whitespace-separated with a header row) or
// headerless whitespace-separated numbers. In named steps: metadata, header, column selection,
// rows, finiteness.
RawSignals ReadText(const std::string& path, const LogSelection& sel, bool force_csv) {
  const std::string text = ReadRegularFile(path, "log file");
  std::string_view body = text;
  // A UTF-8 byte order mark (spreadsheet exports write one) is not part of the first column name.
  if (body.substr(0, 3) == "\xEF\xBB\xBF") body.remove_prefix(3);
  const TextLines lines = SplitLines(body);
  RawSignals raw;
  const size_t first = ReadTextMetadata(path, lines, &raw);
  const TextHeader header = ReadTextHeader(path, lines, first, force_csv, &raw);
  const TextColumns col = SelectTextColumns(path, header, sel);
  raw.has_time = col.t >= 0;
  std::vector<int> cols = {col.u, col.y};
  std::vector<std::vector<double>*> outs = {&raw.u, &raw.y};
  if (raw.has_time) {
    cols.push_back(col.t);
    outs.push_back(&raw.t);
  }
  ReadTextRows(path, lines, header, cols, outs, &raw);
  CheckFinite(path, raw, raw.u, header.names[col.u]);
  CheckFinite(path, raw, raw.y, header.names[col.y]);
  if (raw.has_time) CheckFinite(path, raw, raw.t, header.names[col.t]);
  return raw;
}

// ---- MATLAB files through libmatio ----

struct MatFileCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct MatVarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using MatFile = std::unique_ptr<mat_t, MatFileCloser>;
using MatVar = std::unique_ptr<matvar_t, MatVarFreer>;

bool IsNumericClass(matio_classes c) {
  switch (c) {
    case MAT_C_DOUBLE:
    case MAT_C_SINGLE:
    case MAT_C_INT8:
    case MAT_C_UINT8:
    case MAT_C_INT16:
    case MAT_C_UINT16:
    case MAT_C_INT32:
    case MAT_C_UINT32:
    case MAT_C_INT64:
    case MAT_C_UINT64:
      return true;
    default:
      return false;
  }
}

// Every count, size and pointer matio hands back comes from the file: a corrupt file makes them
// anything (null dims or field names, ranks of billions, dims whose product overflows). Each is
// checked before it is used.

// Number of elements (product of the dims) in *n; false when the dims are absent or overflow.
bool MatNumel(const matvar_t* v, size_t* n) {
  if (v == nullptr || v->rank < 0 || (v->rank > 0 && v->dims == nullptr)) return false;
  size_t count = 1;
  for (int d = 0; d < v->rank; ++d) {
    const size_t dim = v->dims[d];
    if (dim != 0 && count > std::numeric_limits<size_t>::max() / dim) return false;
    count *= dim;
  }
  *n = count;
  return true;
}

// A struct whose field names and element pointers can be used: Mat_VarGetStructFieldByName
// strcmp()s every field name and indexes the data array without checking either.
bool MatStructIsSane(const matvar_t* v) {
  if (v == nullptr || v->class_type != MAT_C_STRUCT) return false;
  size_t numel = 0;
  if (!MatNumel(v, &numel)) return false;
  const unsigned nf = Mat_VarGetNumberOfFields(const_cast<matvar_t*>(v));
  if (nf == 0) return true;
  char* const* names = Mat_VarGetStructFieldnames(v);
  if (names == nullptr) return false;
  for (unsigned f = 0; f < nf; ++f) {
    if (names[f] == nullptr) return false;
  }
  if (numel == 0) return true;
  if (numel > std::numeric_limits<size_t>::max() / nf / sizeof(matvar_t*)) return false;
  return v->data != nullptr && v->nbytes >= numel * nf * sizeof(matvar_t*);
}

// Field `name` of element `index` of struct `v`, or null (also when `v` is not a sane struct).
matvar_t* MatField(matvar_t* v, const char* name, size_t index) {
  size_t numel = 0;
  if (!MatStructIsSane(v) || !MatNumel(v, &numel) || index >= numel) return nullptr;
  return Mat_VarGetStructFieldByName(v, name, index);
}

// A real numeric vector out of a matio variable (data loaded).
std::vector<double> MatVector(const std::string& path, const std::string& name, matvar_t* v) {
  if (v == nullptr) throw InputError(path + ": signal '" + name + "': missing");
  if (!IsNumericClass(v->class_type) || v->isComplex) {
    throw InputError(path + ": signal '" + name + "': expected a real numeric vector");
  }
  size_t n = 0;
  if (!MatNumel(v, &n)) {
    throw InputError(path + ": signal '" + name + "': corrupt dimensions (file damaged?)");
  }
  size_t non_singleton = 0;
  for (int d = 0; d < v->rank; ++d) {
    if (v->dims[d] > 1) ++non_singleton;
  }
  if (non_singleton > 1) {
    throw InputError(path + ": signal '" + name + "': expected a vector, got a " +
                     std::to_string(v->dims[0]) + "x" + std::to_string(v->dims[1]) + " matrix");
  }
  const size_t element = Mat_SizeOfClass(v->class_type);
  if (n > 0 && (v->data == nullptr || element == 0 ||
                n > std::numeric_limits<size_t>::max() / element || v->nbytes < n * element)) {
    throw InputError(path + ": signal '" + name + "': " + std::to_string(n) +
                     " samples declared but the data is missing or shorter (file damaged?)");
  }
  std::vector<double> out(n);
  for (size_t k = 0; k < n; ++k) {
    switch (v->class_type) {
      case MAT_C_DOUBLE:
        out[k] = static_cast<const double*>(v->data)[k];
        break;
      case MAT_C_SINGLE:
        out[k] = static_cast<const float*>(v->data)[k];
        break;
      case MAT_C_INT8:
        out[k] = static_cast<const int8_t*>(v->data)[k];
        break;
      case MAT_C_UINT8:
        out[k] = static_cast<const uint8_t*>(v->data)[k];
        break;
      case MAT_C_INT16:
        out[k] = static_cast<const int16_t*>(v->data)[k];
        break;
      case MAT_C_UINT16:
        out[k] = static_cast<const uint16_t*>(v->data)[k];
        break;
      case MAT_C_INT32:
        out[k] = static_cast<const int32_t*>(v->data)[k];
        break;
      case MAT_C_UINT32:
        out[k] = static_cast<const uint32_t*>(v->data)[k];
        break;
      case MAT_C_INT64:
        out[k] = static_cast<double>(static_cast<const int64_t*>(v->data)[k]);
        break;
      case MAT_C_UINT64:
        out[k] = static_cast<double>(static_cast<const uint64_t*>(v->data)[k]);
        break;
      default:
        break;
    }
  }
  return out;
}

// The text of a char array, or "" when `v` is not one or its data does not hold its dims.
std::string MatString(matvar_t* v) {
  if (v == nullptr || v->class_type != MAT_C_CHAR || v->data == nullptr) return "";
  size_t n = 0;
  if (!MatNumel(v, &n)) return "";
  const bool wide =
      v->data_type == MAT_T_UINT16 || v->data_type == MAT_T_UTF16 || v->data_size == 2;
  const size_t width = wide ? 2 : 1;
  if (n > v->nbytes / width) return "";
  std::string s;
  if (wide) {
    const char16_t* p = static_cast<const char16_t*>(v->data);
    s = Utf16ToUtf8(std::u16string_view(p, n));
  } else {
    const char* p = static_cast<const char*>(v->data);
    s.assign(p, p + n);
  }
  return s;
}

// libmatio trusts the dims of a v5 struct or cell: Mat_VarReadNextInfo allocates and walks
// dims-product × fields entries before it notices the file holds far fewer (one byte of a 1.6 kB
// dSPACE file turned into 16.7 million elements: 40 s and 400 MB; a second byte, 4.3 billion).
// This walks the element tree of an uncompressed v5 file first and refuses any matrix whose
// declared children cannot fit in the bytes it spans (each child needs at least its 8-byte tag).
// Compressed elements (miCOMPRESSED) and v7.3 files are left to the library.
class MatV5Walker {
 public:
  explicit MatV5Walker(const std::string& bytes) : b_(bytes) {}

  // "" when the file is plausible (or not an uncompressed v5 file), else what is wrong.
  std::string Check() {
    if (b_.size() < 128) return "";
    if (b_[126] == 'I' && b_[127] == 'M') {
      swap_ = false;
    } else if (b_[126] == 'M' && b_[127] == 'I') {
      swap_ = true;
    } else {
      return "";  // v4 or not a MAT file: matio decides
    }
    const uint16_t version = U16(124);
    if (version != 0x0100) return "";  // 0x0200 is v7.3 (HDF5)
    v5_ = true;
    size_t pos = 128;
    while (pos + 8 <= b_.size()) {
      const uint32_t type = U32(pos), size = U32(pos + 4);
      // A truncated last element is walked as far as the file goes: matio would otherwise trust
      // its dims and spend seconds on what is not there.
      const size_t avail = std::min<size_t>(size, b_.size() - pos - 8);
      if (type == kMiMatrix && !Matrix(pos + 8, avail, 0)) return error_;
      pos += 8 + Padded(size);
    }
    return "";
  }

  // After Check(): the header says MATLAB v5 (read by matio without HDF5).
  bool IsV5() const { return v5_; }

 private:
  static constexpr uint32_t kMiMatrix = 14, kMiInt32 = 5, kMiInt8 = 1, kMiUint32 = 6;
  static constexpr int kMaxDepth = 32;

  static size_t Padded(size_t n) { return (n + 7) & ~size_t{7}; }
  // Bytes per value of a v5 storage type (miINT8 ... miUTF32), 0 for others (left to matio).
  static size_t StorageBytes(uint32_t type) {
    switch (type) {
      case 1:
      case 2:
      case 16:
        return 1;  // miINT8, miUINT8, miUTF8
      case 3:
      case 4:
      case 17:
        return 2;  // miINT16, miUINT16, miUTF16
      case 5:
      case 6:
      case 7:
      case 18:
        return 4;  // miINT32, miUINT32, miSINGLE, miUTF32
      case 9:
      case 12:
      case 13:
        return 8;  // miDOUBLE, miINT64, miUINT64
      default:
        return 0;
    }
  }
  uint16_t U16(size_t at) const {
    const auto c = [&](size_t k) {
      return static_cast<uint16_t>(static_cast<uint8_t>(b_[at + k]));
    };
    return swap_ ? static_cast<uint16_t>(c(0) << 8 | c(1))
                 : static_cast<uint16_t>(c(1) << 8 | c(0));
  }
  uint32_t U32(size_t at) const {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const uint32_t c = static_cast<uint8_t>(b_[at + (swap_ ? k : 3 - k)]);
      v = v << 8 | c;
    }
    return v;
  }

  bool Fail(const std::string& what) {
    error_ = what;
    return false;
  }

  // One sub-element at *pos within [.., end): its type, data offset and size; advances *pos.
  // Handles the small data element format (size in the upper half of the type word).
  bool Sub(size_t* pos, size_t end, uint32_t* type, size_t* data, size_t* size) {
    if (*pos + 8 > end) return Fail("a matrix element ends inside its header");
    const uint32_t word = U32(*pos);
    if ((word >> 16) != 0) {
      *type = word & 0xFFFF;
      *size = word >> 16;
      if (*size > 4) return Fail("a small data element claims more than 4 bytes");
      *data = *pos + 4;
      *pos += 8;
      return true;
    }
    *type = word;
    *size = U32(*pos + 4);
    *data = *pos + 8;
    if (*size > end - *data) return Fail("a sub-element is longer than its matrix");
    *pos = *data + Padded(*size);
    if (*pos > end) *pos = end;
    return true;
  }

  // The miMATRIX whose data is [at, at + size).
  bool Matrix(size_t at, size_t size, int depth) {
    if (depth > kMaxDepth) return Fail("structs nested deeper than 32 levels");
    const size_t end = at + size;
    if (size == 0) return true;  // an empty element (an empty struct field)
    size_t pos = at, data = 0, n = 0;
    uint32_t type = 0;
    if (!Sub(&pos, end, &type, &data, &n)) return false;  // array flags
    if (type != kMiUint32 || n < 8) return Fail("a matrix without array flags");
    const uint32_t cls = U32(data) & 0xFF;
    if (!Sub(&pos, end, &type, &data, &n)) return false;  // dims
    if (type != kMiInt32 || n < 8 || n % 4 != 0) return Fail("a matrix without dimensions");
    uint64_t numel = 1;
    bool saturated = false;
    for (size_t k = 0; k < n / 4; ++k) {
      const int32_t d = static_cast<int32_t>(U32(data + 4 * k));
      if (d < 0) return Fail("a negative dimension");
      numel *= static_cast<uint64_t>(d);
      if (numel > b_.size()) {  // saturate: more than the file can hold, whatever the rest says
        numel = b_.size() + 1;
        saturated = true;
      }
    }
    if (!Sub(&pos, end, &type, &data, &n)) return false;  // array name
    const bool is_struct = cls == 2 || cls == 3;          // mxSTRUCT_CLASS, mxOBJECT_CLASS
    const bool is_cell = cls == 1;                        // mxCELL_CLASS
    if (cls >= 4 && cls <= 15 && numel > 0) {
      // Numeric or char: the real part must hold numel values of its storage type (matio
      // allocates numel doubles first and reads later: 16 s for one mutated dims byte).
      if (!Sub(&pos, end, &type, &data, &n)) return false;
      const size_t width = StorageBytes(type);
      if (width > 0 && numel > n / width) {
        return Fail("an array declares " +
                    (saturated ? "more than " + std::to_string(b_.size()) : std::to_string(numel)) +
                    " values but holds " + std::to_string(n / width));
      }
      return true;
    }
    if (!is_struct && !is_cell) return true;  // sparse, function handles: matio checks
    uint64_t fields = 1;
    if (is_struct) {
      if (cls == 3 && !Sub(&pos, end, &type, &data, &n)) return false;  // class name
      if (!Sub(&pos, end, &type, &data, &n)) return false;              // field name length
      if (type != kMiInt32 || n != 4) return Fail("a struct without its field name length");
      const uint32_t name_len = U32(data);
      if (!Sub(&pos, end, &type, &data, &n)) return false;  // field names
      if (type != kMiInt8) return Fail("a struct without field names");
      if (name_len == 0) {
        if (n != 0) return Fail("struct field names of length 0");
        fields = 0;
      } else {
        fields = n / name_len;
      }
    }
    if (fields > 0 && numel > std::numeric_limits<uint64_t>::max() / fields) {
      return Fail("a struct whose element count overflows");
    }
    const uint64_t children = numel * fields;
    if (children > (end - pos) / 8) {
      return Fail("a " + std::string(is_cell ? "cell array" : "struct") + " declares " +
                  (saturated ? "more than " + std::to_string(b_.size()) : std::to_string(numel)) +
                  " elements" +
                  (is_struct ? " of " + std::to_string(fields) + " fields" : std::string()) +
                  " but its " + std::to_string(size) + " bytes cannot hold them");
    }
    for (uint64_t c = 0; c < children; ++c) {
      if (pos + 8 > end) return Fail("a struct or cell ends before its last element");
      const uint32_t ctype = U32(pos), csize = U32(pos + 4);
      if (ctype != kMiMatrix) return Fail("a struct or cell element that is not a matrix");
      if (csize > end - pos - 8) return Fail("a struct or cell element longer than its parent");
      if (!Matrix(pos + 8, csize, depth + 1)) return false;
      pos += 8 + Padded(csize);
      if (pos > end) pos = end;
    }
    return true;
  }

  const std::string& b_;
  bool swap_ = false;
  bool v5_ = false;
  std::string error_;
};

// matio reports problems of a damaged file through its log (to stderr by default) and HDF5 (v7.3
// files) prints its multi-line error stack: both are routed here instead, and the last matio
// message is added to the one-line InputError.
thread_local std::string mat_last_message;

void MatLog(int, char* message) {
  if (message != nullptr) mat_last_message = message;
}

void QuietMatioAndHdf5() {
  static const bool once = [] {
    Mat_LogInitFunc("vsds", MatLog);
    return true;
  }();
  (void)once;
  // Not once: an HDF5 library initialised later (by matio's first v7.3 open) would restore its
  // default printing; turning the automatic error stack printing off is idempotent and cheap.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  mat_last_message.clear();
}

// " (matio: <last message>)" when matio complained, for messages about unreadable data.
std::string MatDiagnostic() {
  if (mat_last_message.empty()) return "";
  return " (matio: " + mat_last_message + ")";
}

// The last component of a dSPACE signal path ("Model Root/Plant/y" → "y").
std::string LastComponent(const std::string& s) {
  const size_t slash = s.find_last_of("/\\");
  std::string last = slash == std::string::npos ? s : s.substr(slash + 1);
  if (last.size() >= 2 && last.front() == '"' && last.back() == '"')
    last = last.substr(1, last.size() - 2);
  return Trim(last);
}

// The top-level variables of a .mat file: every name, and the first struct with fields X and Y
// (the dSPACE ControlDesk layout) when there is one. Read from the variable headers only, so the
// signals are not loaded until the layout is known.
struct MatInventory {
  std::vector<std::string> names;
  std::string dspace_struct;  // empty: no dSPACE-like struct
  bool Has(const std::string& n) const {
    return std::find(names.begin(), names.end(), n) != names.end();
  }
};

// Variable lookup step of ReadMat: lists the variables and finds a dSPACE struct candidate.
MatInventory ReadMatInventory(mat_t* mat) {
  MatInventory inv;
  while (true) {
    MatVar info(Mat_VarReadNextInfo(mat));
    if (!info) break;
    if (info->name == nullptr) continue;
    inv.names.push_back(info->name);
    if (info->class_type == MAT_C_STRUCT && inv.dspace_struct.empty() &&
        MatStructIsSane(info.get())) {
      char* const* fields = Mat_VarGetStructFieldnames(info.get());
      const unsigned nf = Mat_VarGetNumberOfFields(info.get());
      bool has_x = false, has_y = false;
      for (unsigned f = 0; f < nf; ++f) {
        if (fields[f] && std::string(fields[f]) == "X") has_x = true;
        if (fields[f] && std::string(fields[f]) == "Y") has_y = true;
      }
      if (has_x && has_y) inv.dspace_struct = info->name;
    }
  }
  return inv;
}

// Plain-variable step of ReadMat (flat layout: one vector per signal): input and output must be
// variables of the file, time is taken when a variable of that name exists.
void ReadMatPlainVariables(const std::string& path, mat_t* mat, const MatInventory& inv,
                           const LogSelection& sel, RawSignals* raw) {
  auto read_var = [&](const std::string& n) {
    MatVar v(Mat_VarRead(mat, n.c_str()));
    if (!v) throw InputError(path + ": signal '" + n + "': cannot be read" + MatDiagnostic());
    return MatVector(path, n, v.get());
  };
  for (const auto* s : {&sel.input, &sel.output}) {
    if (!inv.Has(*s)) {
      std::string avail;
      for (const auto& n : inv.names) avail += (avail.empty() ? "" : ", ") + n;
      throw InputError(path + ": unknown signal '" + *s +
                       "' (variables: " + (avail.empty() ? "none" : avail) + ")");
    }
  }
  raw->u = read_var(sel.input);
  raw->y = read_var(sel.output);
  if (inv.Has(sel.time)) {
    raw->t = read_var(sel.time);
    raw->has_time = true;
  }
  // The logs vsds writes (src/matfile/mat_writer.h) carry the CSV's `# key: value` lines as a
  // struct `metadata` of char fields: read back, so a MAT log round-trips like its CSV twin.
  if (inv.Has("metadata")) {
    MatVar m(Mat_VarRead(mat, "metadata"));
    size_t numel = 0;
    if (MatStructIsSane(m.get()) && MatNumel(m.get(), &numel) && numel == 1) {
      char* const* fields = Mat_VarGetStructFieldnames(m.get());
      const unsigned nf = Mat_VarGetNumberOfFields(m.get());
      for (unsigned f = 0; f < nf; ++f) {
        matvar_t* value = MatField(m.get(), fields[f], 0);
        if (value != nullptr && value->class_type == MAT_C_CHAR) {
          raw->metadata[fields[f]] = MatString(value);
        }
      }
    }
  }
}

// Part of the dSPACE struct step: the indices in Y(k) of the selected input and output signals,
// matched by full signal path or by its last component; an unknown name is an InputError listing
// the Y(k).Name entries.
void FindDspaceSignals(matvar_t* y, size_t ny, const std::string& where, const LogSelection& sel,
                       int* iu, int* iy) {
  std::vector<std::string> signal_names;
  *iu = -1;
  *iy = -1;
  for (size_t k = 0; k < ny; ++k) {
    const std::string full = MatString(MatField(y, "Name", k));
    signal_names.push_back(full);
    for (auto [sel_name, idx] : {std::pair<const std::string*, int*>{&sel.input, iu},
                                 std::pair<const std::string*, int*>{&sel.output, iy}}) {
      if (*idx < 0 && (full == *sel_name || LastComponent(full) == *sel_name)) {
        *idx = static_cast<int>(k);
      }
    }
  }
  for (auto [sel_name, idx] : {std::pair<const std::string*, int>{&sel.input, *iu},
                               std::pair<const std::string*, int>{&sel.output, *iy}}) {
    if (idx < 0) {
      std::string avail;
      for (const auto& n : signal_names) avail += (avail.empty() ? "" : ", ") + n;
      throw InputError(where + ": unknown signal '" + *sel_name +
                       "' (Y(k).Name: " + (avail.empty() ? "none" : avail) + ")");
    }
  }
}

// dSPACE struct step of ReadMat (ControlDesk layout): time from X(1).Data, input and output from
// the Y(k).Data whose Y(k).Name matches the selection. Every level is checked for sanity first,
// because a damaged struct must be an InputError, not a crash inside matio.
void ReadMatDspaceStruct(const std::string& path, mat_t* mat, const std::string& dspace_struct,
                         const LogSelection& sel, RawSignals* raw) {
  raw->format += " dSPACE";
  MatVar s(Mat_VarRead(mat, dspace_struct.c_str()));
  if (!s) {
    throw InputError(path + ": struct '" + dspace_struct + "': cannot be read" + MatDiagnostic());
  }
  const std::string where = path + ": struct '" + dspace_struct + "'";
  if (!MatStructIsSane(s.get())) {
    throw InputError(where + ": corrupt struct (field names or elements missing; file damaged?)");
  }
  matvar_t* x = MatField(s.get(), "X", 0);
  matvar_t* y = MatField(s.get(), "Y", 0);
  if (!MatStructIsSane(x) || !MatStructIsSane(y)) {
    throw InputError(where + ": expected struct fields X and Y (dSPACE ControlDesk layout)");
  }
  matvar_t* xdata = MatField(x, "Data", 0);
  if (xdata == nullptr) throw InputError(where + ": X(1).Data (time) is missing");
  raw->t = MatVector(path, dspace_struct + ".X(1).Data", xdata);
  raw->has_time = true;
  size_t ny = 0;
  if (!MatNumel(y, &ny)) throw InputError(where + ": Y has corrupt dimensions (file damaged?)");
  int iu = -1, iy = -1;
  FindDspaceSignals(y, ny, where, sel, &iu, &iy);
  raw->u = MatVector(path, sel.input, MatField(y, "Data", static_cast<size_t>(iu)));
  raw->y = MatVector(path, sel.output, MatField(y, "Data", static_cast<size_t>(iy)));
}

// Final step of ReadMat: all signals have the input's length and only finite samples.
void CheckMatSignals(const std::string& path, const LogSelection& sel, const RawSignals& raw) {
  const size_t n = raw.u.size();
  auto check_len = [&](const std::vector<double>& v, const std::string& name) {
    if (v.size() != n) {
      throw InputError(path + ": signal '" + name + "' has " + std::to_string(v.size()) +
                       " samples, signal '" + sel.input + "' has " + std::to_string(n));
    }
  };
  check_len(raw.y, sel.output);
  if (raw.has_time)
    check_len(raw.t, raw.format.find("dSPACE") != std::string::npos ? "X(1).Data" : sel.time);
  CheckFinite(path, raw, raw.u, sel.input);
  CheckFinite(path, raw, raw.y, sel.output);
  if (raw.has_time) CheckFinite(path, raw, raw.t, sel.time);
}

// A .mat log in named steps: structural pre-check of v5 files (a damaged file is refused before
// matio reads it), open, variable lookup, then the plain-variable or the dSPACE struct layout,
// then the length/finiteness checks. The flat layout wins whenever the selected input or output
// is a top-level variable.
RawSignals ReadMatUnguarded(const std::string& path, const LogSelection& sel) {
  QuietMatioAndHdf5();
  MatFile mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) {
    throw InputError(path + ": cannot open as a MATLAB .mat file (v5 or v7.3 expected)" +
                     MatDiagnostic());
  }
  RawSignals raw;
  const mat_ft version = Mat_GetVersion(mat.get());
  raw.format = version == MAT_FT_MAT73 ? "mat-v7.3" : version == MAT_FT_MAT5 ? "mat-v5" : "mat-v4";
  const MatInventory inv = ReadMatInventory(mat.get());
  if (inv.Has(sel.input) || inv.Has(sel.output) || inv.dspace_struct.empty()) {
    ReadMatPlainVariables(path, mat.get(), inv, sel, &raw);
  } else {
    ReadMatDspaceStruct(path, mat.get(), inv.dspace_struct, sel, &raw);
  }
  CheckMatSignals(path, sel, raw);
  return raw;
}

// RawSignals of a .mat file across the isolation pipe (below): a status byte ('S' signals, 'I' an
// InputError, 'E' any other error) and then the signals or the message.
void PutSize(std::string* b, size_t n) { b->append(reinterpret_cast<const char*>(&n), sizeof n); }
void PutString(std::string* b, const std::string& s) {
  PutSize(b, s.size());
  b->append(s);
}
void PutDoubles(std::string* b, const std::vector<double>& v) {
  PutSize(b, v.size());
  b->append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
}

class Unpacker {
 public:
  explicit Unpacker(const std::string& b) : b_(b) {}
  size_t Size() {
    size_t n = 0;
    Take(&n, sizeof n);
    return n;
  }
  std::string String() {
    const size_t n = Size();
    Need(n);
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::vector<double> Doubles() {
    const size_t n = Size();
    if (n > (b_.size() - pos_) / sizeof(double)) Need(b_.size() + 1);
    std::vector<double> v(n);
    Take(v.data(), n * sizeof(double));
    return v;
  }
  char Byte() {
    char c = 0;
    Take(&c, 1);
    return c;
  }

 private:
  void Need(size_t n) const {
    if (n > b_.size() - pos_)
      throw ComputationError("MAT reader: truncated result from its process");
  }
  void Take(void* dst, size_t n) {
    Need(n);
    std::memcpy(dst, b_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& b_;
  size_t pos_ = 0;
};

std::string EncodeMatRead(const std::string& path, const LogSelection& sel) {
  std::string b;
  try {
    const RawSignals raw = ReadMatUnguarded(path, sel);
    b.push_back('S');
    PutString(&b, raw.format);
    b.push_back(raw.has_time ? 1 : 0);
    PutDoubles(&b, raw.t);
    PutDoubles(&b, raw.u);
    PutDoubles(&b, raw.y);
    PutSize(&b, raw.metadata.size());
    for (const auto& [k, v] : raw.metadata) {
      PutString(&b, k);
      PutString(&b, v);
    }
  } catch (const InputError& e) {
    b = "I";
    PutString(&b, e.what());
  } catch (const std::bad_alloc&) {
    b = "I";
    PutString(&b, path + ": the MAT reader ran out of memory on this file (damaged, or larger " +
                      "than its bound)");
  } catch (const std::exception& e) {
    b = "E";
    PutString(&b, e.what());
  }
  return b;
}

RawSignals DecodeMatRead(const std::string& bytes) {
  Unpacker in(bytes);
  const char status = in.Byte();
  if (status == 'I') throw InputError(in.String());
  if (status != 'S') throw ComputationError(in.String());
  RawSignals raw;
  raw.format = in.String();
  raw.has_time = in.Byte() != 0;
  raw.t = in.Doubles();
  raw.u = in.Doubles();
  raw.y = in.Doubles();
  for (size_t k = 0, n = in.Size(); k < n; ++k) {
    std::string key = in.String();
    raw.metadata[key] = in.String();
  }
  return raw;
}

// A .mat log. An uncompressed v5 file is walked first (MatV5Walker: a damaged one is refused
// before matio reads it) and read in this process. Anything else, a v7.3 (HDF5) file above all,
// is read in a child process with a deadline and a memory bound: libhdf5 loops for minutes inside
// H5HG_read on some corrupt v7.3 files (fuzz_mat_log found one, tests/fuzz/corpus/fuzz_mat_log/
// hdf5_loop_on_corrupt_v73), and no check of ours can rule that out before the call.
RawSignals ReadMat(const std::string& path, const LogSelection& sel) {
  const std::string bytes = ReadRegularFile(path, "log file");
  MatV5Walker walker(bytes);
  const std::string defect = walker.Check();
  if (!defect.empty()) {
    throw InputError(path + ": corrupt MATLAB v5 file: " + defect + " (file damaged?)");
  }
  if (walker.IsV5()) return ReadMatUnguarded(path, sel);
  IsolationLimits limits;
  // 30 s and 1 s per 2 MB of file: identify_bench's BM_LoadMat200k reads a 4.8 MB v7.3 log in
  // ~0.3 s on a loaded 2-CPU machine (~17 MB/s), so a healthy file has 8x margin or more. 4 GB and
  // 16 bytes per byte of the file bound its (possibly compressed) contents in memory.
  limits.time_s = sel.mat73_time_limit_s > 0
                      ? sel.mat73_time_limit_s
                      : std::ceil(30.0 + static_cast<double>(bytes.size()) / 2e6);
  limits.memory_bytes = (size_t{4} << 30) + 16 * bytes.size();
  IsolationFailure failure;
  const std::string result =
      RunIsolated([&] { return EncodeMatRead(path, sel); }, limits, &failure);
  if (failure.kind == IsolationFailure::Kind::kSystem) {
    throw ComputationError(path + ": cannot read the MAT file: " + failure.detail);
  }
  if (failure.kind != IsolationFailure::Kind::kNone) {
    throw InputError(path + ": the MATLAB v7.3 (HDF5) reader " + failure.detail +
                     " on this file: it is damaged or not a MAT file");
  }
  return DecodeMatRead(result);
}

// Symmetric windowed-sinc low-pass for decimation by `factor`: cutoff at 80 % of the new Nyquist
// frequency, Blackman window, 16 taps per decimation step on each side (stop-band attenuation
// ~ 70 dB, enough for 16-bit-class transducer data).
std::vector<double> DecimationFilter(int factor) {
  const int half = 16 * factor;
  const double fc = 0.8 / factor;  // cutoff as a fraction of the original Nyquist frequency
  std::vector<double> h(2 * half + 1);
  double sum = 0;
  for (int k = -half; k <= half; ++k) {
    const double x = M_PI * fc * k;
    const double sinc = k == 0 ? 1.0 : std::sin(x) / x;
    const double w = 0.42 + 0.5 * std::cos(M_PI * k / half) + 0.08 * std::cos(2 * M_PI * k / half);
    h[k + half] = fc * sinc * w;
    sum += h[k + half];
  }
  for (double& v : h) v /= sum;  // unit DC gain
  return h;
}

Log Preprocess(const std::string& label, const std::string& format, std::vector<double> t,
               bool has_time, std::vector<double> u, std::vector<double> y, double sample_time_s,
               const LogSelection& sel, const std::vector<int>& line_of_sample, double worst_dev) {
  Log log;
  log.source = label;
  log.format = format;
  log.input_name = sel.input;
  log.output_name = sel.output;
  log.raw_samples = static_cast<int>(u.size());
  const double ts = sample_time_s;
  // Window.
  size_t begin = 0, end = u.size();
  const double t0 = has_time ? t.front() : 0.0;
  auto time_of = [&](size_t k) { return has_time ? t[k] : t0 + ts * static_cast<double>(k); };
  if (!std::isnan(sel.window_start_s)) {
    while (begin < end && time_of(begin) < sel.window_start_s - 1e-9 * ts) ++begin;
  }
  if (!std::isnan(sel.window_end_s)) {
    while (end > begin && time_of(end - 1) > sel.window_end_s + 1e-9 * ts) --end;
  }
  log.start_time_s = begin < u.size() ? time_of(begin) : t0;
  Eigen::VectorXd uu = Eigen::Map<Eigen::VectorXd>(u.data() + begin, end - begin);
  Eigen::VectorXd yy = Eigen::Map<Eigen::VectorXd>(y.data() + begin, end - begin);
  (void)line_of_sample;
  if (sel.decimation > 1) {
    uu = Decimate(uu, sel.decimation);
    yy = Decimate(yy, sel.decimation);
  }
  log.decimation = sel.decimation;
  log.sample_time_s = ts * sel.decimation;
  if (uu.size() < sel.min_samples) {
    throw InputError(label + ": too short: " + std::to_string(uu.size()) +
                     " samples after windowing/decimation, at least " +
                     std::to_string(sel.min_samples) + " needed");
  }
  log.detrend = sel.detrend;
  const Eigen::Index n = uu.size();
  if (sel.detrend == Detrend::kMean) {
    log.input_offset = uu.mean();
    log.output_offset = yy.mean();
    uu.array() -= log.input_offset;
    yy.array() -= log.output_offset;
  } else if (sel.detrend == Detrend::kLinear) {
    // Least-squares line a + b·t_k over the record, t_k = k·Ts from the first sample kept.
    const Eigen::VectorXd k = Eigen::VectorXd::LinSpaced(n, 0.0, static_cast<double>(n - 1));
    const double km = k.mean();
    const double skk = (k.array() - km).square().sum();
    for (auto [v, off, slope] :
         {std::tuple<Eigen::VectorXd*, double*, double*>{&uu, &log.input_offset, &log.input_slope},
          std::tuple<Eigen::VectorXd*, double*, double*>{&yy, &log.output_offset,
                                                         &log.output_slope}}) {
      const double vm = v->mean();
      const double b = skk > 0 ? ((k.array() - km) * (v->array() - vm)).sum() / skk : 0.0;
      *off = vm - b * km;
      *slope = b / log.sample_time_s;
      v->array() -= *off + b * k.array();
    }
  }
  log.u = std::move(uu);
  log.y = std::move(yy);
  log.worst_sampling_deviation = worst_dev;
  return log;
}

}  // namespace

Eigen::VectorXd Decimate(const Eigen::VectorXd& x, int factor) {
  VSDS_CHECK(factor >= 1, "Decimate: factor must be >= 1");
  if (factor == 1) return x;
  const std::vector<double> h = DecimationFilter(factor);
  const int half = static_cast<int>(h.size() / 2);
  const Eigen::Index n = x.size();
  const Eigen::Index m = (n + factor - 1) / factor;
  Eigen::VectorXd out(m);
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Index c = j * factor;
    double acc = 0;
    if (c >= half && c + half < n) {
      // Inside the record: the same sum without the reflection's branches (a third of a
      // 200 000-sample continuous fit's subspace step went to them).
      const double* xc = x.data() + c - half;
      for (int k = 0; k <= 2 * half; ++k) acc += h[k] * xc[k];
      out[j] = acc;
      continue;
    }
    for (int k = -half; k <= half; ++k) {
      Eigen::Index i = c + k;
      // Odd (point) reflection at the ends keeps the filtered signal's level and slope there,
      // which avoids the step a zero padding would create.
      double v;
      if (i < 0) {
        v = 2 * x[0] - x[std::min<Eigen::Index>(-i, n - 1)];
      } else if (i >= n) {
        v = 2 * x[n - 1] - x[std::max<Eigen::Index>(2 * (n - 1) - i, 0)];
      } else {
        v = x[i];
      }
      acc += h[k + half] * v;
    }
    out[j] = acc;
  }
  return out;
}

Log MakeLog(const std::string& label, const Eigen::VectorXd& u, const Eigen::VectorXd& y,
            double sample_time_s, const LogSelection& selection) {
  std::string err;
  if (!selection.IsValid(&err)) throw InputError(label + ": " + err);
  if (u.size() != y.size()) {
    throw InputError(label + ": input has " + std::to_string(u.size()) + " samples, output " +
                     std::to_string(y.size()));
  }
  if (!u.allFinite() || !y.allFinite()) throw InputError(label + ": non-finite samples");
  if (!(sample_time_s > 0) || !std::isfinite(sample_time_s))
    throw InputError(label + ": sample time must be > 0");
  std::vector<double> uu(u.data(), u.data() + u.size()), yy(y.data(), y.data() + y.size());
  return Preprocess(label, "memory", {}, false, std::move(uu), std::move(yy), sample_time_s,
                    selection, {}, 0.0);
}

// The sample time of a log: from its time column when it has one (increasing, uniform within
// sel.sampling_tolerance, agreeing with a given --sample-time), else the given one. `worst`: the
// largest deviation from the uniform grid, in samples.
double SampleTimeOf(const std::string& path, const RawSignals& raw, const LogSelection& sel,
                    double* worst_out) {
  const size_t n = raw.has_time ? raw.t.size() : 0;
  double ts = sel.sample_time_s;
  double worst = 0.0;
  if (raw.has_time) {
    const std::string tname =
        raw.format.find("dSPACE") != std::string::npos ? "X(1).Data" : sel.time;
    for (size_t k = 1; k < n; ++k) {
      if (!(raw.t[k] > raw.t[k - 1])) {
        throw InputError(SampleWhere(path, raw, k, tname) + ": time is not increasing (" +
                         FormatNumber(raw.t[k]) + " after " + FormatNumber(raw.t[k - 1]) + ")");
      }
    }
    const double ts_est = (raw.t[n - 1] - raw.t[0]) / static_cast<double>(n - 1);
    size_t worst_k = 0;
    for (size_t k = 0; k < n; ++k) {
      const double dev = std::abs(raw.t[k] - raw.t[0] - ts_est * static_cast<double>(k)) / ts_est;
      if (dev > worst) {
        worst = dev;
        worst_k = k;
      }
    }
    if (worst > sel.sampling_tolerance) {
      throw InputError(SampleWhere(path, raw, worst_k, tname) +
                       ": non-uniform sampling: time deviates from the uniform grid (Ts = " +
                       FormatNumber(ts_est) + " s) by " + FormatNumber(worst) +
                       " samples; tolerance " + FormatNumber(sel.sampling_tolerance) +
                       " (--sampling-tolerance)");
    }
    if (ts > 0 && std::abs(ts - ts_est) > sel.sampling_tolerance * ts / static_cast<double>(n)) {
      // Over the whole record a wrong sample time accumulates: compare at the record's end.
      if (std::abs(ts - ts_est) * static_cast<double>(n - 1) > sel.sampling_tolerance * ts) {
        throw InputError(path + ": --sample-time " + FormatNumber(ts) +
                         " s disagrees with the time column '" + tname + "' (" +
                         FormatNumber(ts_est) + " s)");
      }
    }
    ts = ts_est;
  } else if (!(ts > 0)) {
    throw InputError(path + ": the log has no time column" +
                     (raw.format.rfind("text", 0) == 0 && raw.format == "text"
                          ? std::string(" (headerless file)")
                          : std::string(" '") + sel.time + "'") +
                     ": give the sample time (--sample-time S)");
  }
  *worst_out = worst;
  return ts;
}

// LoadLogColumns on a text log: one pass over the rows, each of the header's width; the named
// cells must parse as numbers (NaN and Inf included: a run log's truth columns on a real rig).
void ReadTextTable(const std::string& path, const std::vector<std::string>& names,
                   const std::vector<std::string>& optional_names, const LogSelection& sel,
                   RawSignals* raw, LogTable* table) {
  const std::string text = ReadRegularFile(path, "log file");
  std::string_view body = text;
  if (body.substr(0, 3) == "\xEF\xBB\xBF") body.remove_prefix(3);
  const TextLines lines = SplitLines(body);
  const size_t first = ReadTextMetadata(path, lines, raw);
  const TextHeader h = ReadTextHeader(path, lines, first, Extension(path) == "csv", raw);
  std::vector<int> cols;
  std::vector<std::vector<double>*> outs;
  for (const std::string& name : names) {
    cols.push_back(TextColumnOf(path, h, "log", name, true, ""));
    outs.push_back(&table->columns[name]);
  }
  for (const std::string& name : optional_names) {
    const int c = h.headerless ? -1 : TextColumnOf(path, h, "log", name, false, "");
    if (c < 0 || table->columns.count(name) > 0) continue;
    cols.push_back(c);
    outs.push_back(&table->columns[name]);
  }
  const int tcol = TextColumnOf(path, h, "time", sel.time, false, "");
  raw->has_time = tcol >= 0;
  if (raw->has_time) {
    cols.push_back(tcol);
    outs.push_back(&raw->t);
  }
  ReadTextRows(path, lines, h, cols, outs, raw);
  if (raw->has_time) CheckFinite(path, *raw, raw->t, sel.time);
  // The trailer: metadata lines after the header (ReadTextRows skips them as comments).
  for (size_t li = h.data_begin; li < lines.size(); ++li) {
    const std::string_view t = TrimView(lines[li].second);
    if (t.empty() || t[0] != '#') continue;
    std::string key, value, error;
    if (!ParseMetadataLine(t, &key, &value, &error)) continue;
    if (!error.empty()) {
      throw InputError(path + ":" + std::to_string(lines[li].first) + ": " + error);
    }
    table->trailer.emplace_back(std::move(key), std::move(value));
  }
}

const std::vector<double>& LogTable::at(const std::string& name) const {
  const auto it = columns.find(name);
  if (it == columns.end()) throw InputError(source + ": column '" + name + "' was not loaded");
  return it->second;
}

LogTable LoadLogColumns(const std::string& path, const std::vector<std::string>& names,
                        const LogSelection& sel, const std::vector<std::string>& optional_names) {
  std::string err;
  if (!sel.IsValid(&err)) throw InputError(path + ": " + err);
  if (names.empty()) throw InputError(path + ": no columns asked for");
  LogTable table;
  table.source = path;
  RawSignals raw;
  if (Extension(path) == "mat") {
    if (!optional_names.empty()) {
      throw InputError(path + ": a MAT log cannot be read here (expected a text or CSV log)");
    }
    // MAT variables are read one by one anyway: two per ReadMat (its input and output; an odd
    // last one is paired with the first), with ReadMat's checks, finite values included.
    for (size_t i = 0; i < names.size(); i += 2) {
      LogSelection pair = sel;
      pair.input = names[i];
      pair.output = i + 1 < names.size() ? names[i + 1] : names[0];
      if (pair.input == pair.output) pair.output = names.size() > 1 ? names[1] : sel.time;
      RawSignals r = ReadMat(path, pair);
      table.columns[pair.input] = std::move(r.u);
      table.columns[pair.output] = std::move(r.y);
      if (i == 0) raw = std::move(r);
    }
  } else {
    ReadTextTable(path, names, optional_names, sel, &raw, &table);
  }
  const size_t n = table.columns.at(names[0]).size();
  if (n < static_cast<size_t>(sel.min_samples)) {
    throw InputError(path + ": too short: " + std::to_string(n) + " samples, at least " +
                     std::to_string(sel.min_samples) + " needed");
  }
  double worst = 0.0;
  table.sample_time_s = SampleTimeOf(path, raw, sel, &worst);
  table.format = raw.format;
  table.metadata = std::move(raw.metadata);
  return table;
}

Log LoadLog(const std::string& path, const LogSelection& sel) {
  std::string err;
  if (!sel.IsValid(&err)) throw InputError(path + ": " + err);
  const std::string ext = Extension(path);
  RawSignals raw = ext == "mat" ? ReadMat(path, sel) : ReadText(path, sel, ext == "csv");
  const size_t n = raw.u.size();
  if (n < static_cast<size_t>(sel.min_samples)) {
    throw InputError(path + ": too short: " + std::to_string(n) + " samples, at least " +
                     std::to_string(sel.min_samples) + " needed");
  }
  double worst = 0.0;
  const double ts = SampleTimeOf(path, raw, sel, &worst);
  Log log = Preprocess(path, raw.format, std::move(raw.t), raw.has_time, std::move(raw.u),
                       std::move(raw.y), ts, sel, raw.line_of_sample, worst);
  log.metadata = std::move(raw.metadata);
  return log;
}

}  // namespace vsds::ingest
