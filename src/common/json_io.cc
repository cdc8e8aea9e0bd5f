#include "common/json_io.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/read_file.h"
#include "common/text.h"

namespace vsds {

std::string JsonTypeName(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float:
      return "a number";
    case Json::value_t::string:
      return "a string";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    default:
      return "an unsupported value";
  }
}

Json MatrixToJson(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index k = 0; k < m.cols(); ++k) {
      if (std::isfinite(m(i, k))) {
        row.push_back(m(i, k));
      } else {
        row.push_back(nullptr);
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

Json VectorToJson(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

Eigen::MatrixXd MatrixFromJson(const Json& j, const std::string& where) {
  auto fail = [&](const std::string& what) -> void {
    throw InputError(where + ": expected a matrix as an array of rows ([[a, b], [c, d]]): " + what);
  };
  if (!j.is_array()) fail("got " + JsonTypeName(j));
  if (j.empty()) fail("the array is empty");
  const size_t rows = j.size();
  size_t cols = 0;
  for (size_t i = 0; i < rows; ++i) {
    const Json& row = j[i];
    if (!row.is_array()) {
      fail("row " + std::to_string(i + 1) + " is " + JsonTypeName(row) +
           " (a column vector is written [[b1], [b2]])");
    }
    if (row.empty()) fail("row " + std::to_string(i + 1) + " is empty");
    if (i == 0) cols = row.size();
    if (row.size() != cols) {
      fail("row " + std::to_string(i + 1) + " has " + std::to_string(row.size()) +
           " entries but row 1 has " + std::to_string(cols) + " (not rectangular)");
    }
  }
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (size_t i = 0; i < rows; ++i) {
    for (size_t k = 0; k < cols; ++k) {
      const Json& v = j[i][k];
      if (!v.is_number()) {
        fail("entry (" + std::to_string(i + 1) + "," + std::to_string(k + 1) + ") is " +
             JsonTypeName(v));
      }
      const double x = v.get<double>();
      if (!std::isfinite(x)) {
        fail("entry (" + std::to_string(i + 1) + "," + std::to_string(k + 1) + ") is not finite");
      }
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = x;
    }
  }
  return m;
}

namespace {

// "file:LINE:COL" for a byte offset into `text` (nlohmann reports offsets; users want lines).
std::string TextPosition(const std::string& text, size_t byte_offset,
                         const std::string& source_name) {
  size_t line = 1, col = 1;
  const size_t end = std::min(byte_offset, text.size());
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return source_name + ":" + std::to_string(line) + ":" + std::to_string(col);
}

// Builds the document from nlohmann's SAX events, so that the checks happen while parsing, before
// any value is copied or dumped: nesting deeper than kMaxJsonDepth (nlohmann's parser is
// iterative, but copying and dumping a document recurse once per level, and 100 000 nested '['
// overflow the stack there), and a key that appears twice in one object (nlohmann keeps the last
// one silently). Every failure is recorded with the key path where it happened and parsing stops.
class StrictJsonBuilder : public nlohmann::json_sax<Json> {
 public:
  explicit StrictJsonBuilder(Json* root) : root_(root) {}

  bool null() override { return AddValue(nullptr); }
  bool boolean(bool v) override { return AddValue(v); }
  bool number_integer(number_integer_t v) override { return AddValue(v); }
  bool number_unsigned(number_unsigned_t v) override { return AddValue(v); }
  bool number_float(number_float_t v, const string_t&) override { return AddValue(v); }
  bool string(string_t& v) override { return AddValue(std::move(v)); }
  bool binary(binary_t& v) override { return AddValue(Json::binary(std::move(v))); }

  bool start_object(std::size_t) override { return Open(Json::object()); }
  bool start_array(std::size_t) override { return Open(Json::array()); }
  bool end_object() override { return Close(); }
  bool end_array() override { return Close(); }

  bool key(string_t& k) override {
    if (stack_.back().node->contains(k)) {
      return Refuse("key '" + PathWith(k) +
                    "' appears twice in one object (JSON keys must be unique)");
    }
    key_ = std::move(k);
    return true;
  }

  bool parse_error(std::size_t position, const std::string&, const Json::exception& ex) override {
    error_offset_ = position > 0 ? position - 1 : 0;
    std::string what = ex.what();
    // nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 4: ..." carries
    // its own position and id; the caller puts the line and column in front.
    if (ex.id == 406) {
      // out_of_range.406: a number beyond the double range (1e400).
      const size_t q = what.find('\'');
      const std::string token = q == std::string::npos ? "" : what.substr(q);
      what = "number " + token + " is outside the range of a double (about ±1.8e308)";
    } else {
      const size_t colon = what.find(": ", what.find("parse error"));
      if (what.find("parse error") != std::string::npos && colon != std::string::npos) {
        what = "parse error: " + what.substr(colon + 2);
      } else {
        const size_t bracket = what.find("] ");
        if (bracket != std::string::npos) what = what.substr(bracket + 2);
      }
    }
    // A number out of range is the value of the pending key; other errors are placed at their
    // innermost open container.
    const std::string at = ex.id == 406 ? PathWith(ChildName()) : CurrentPath();
    error_ = (at.empty() ? "" : "key '" + at + "': ") + what;
    return false;
  }

  // Set when the parse was refused: the message, and the byte offset when nlohmann knew it.
  const std::string& error() const { return error_; }
  std::optional<size_t> error_offset() const { return error_offset_; }

 private:
  struct Level {
    Json* node;
    std::string name;  // the key or [index] of this container in its parent ("" for the root)
  };

  // Where the next value goes: the root, the end of an array, or under key_ in an object.
  Json* Slot() {
    if (stack_.empty()) return root_;
    Json* parent = stack_.back().node;
    if (parent->is_array()) {
      parent->push_back(nullptr);
      return &parent->back();
    }
    return &(*parent)[key_];
  }

  std::string ChildName() const {
    if (stack_.empty()) return "";
    const Json* parent = stack_.back().node;
    if (parent->is_array()) return "[" + std::to_string(parent->size()) + "]";
    return key_;
  }

  bool AddValue(Json v) {
    *Slot() = std::move(v);
    return true;
  }

  bool Open(Json empty) {
    if (stack_.size() >= kMaxJsonDepth) {
      return Refuse("nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels at key '" +
                    PathWith(ChildName()) + "' (vsds files nest a few levels)");
    }
    std::string name = ChildName();
    Json* slot = Slot();
    *slot = std::move(empty);
    stack_.push_back({slot, std::move(name)});
    return true;
  }

  bool Close() {
    stack_.pop_back();
    return true;
  }

  // The key path of the innermost open container ("dofs.plunge.A[1]"), abbreviated in the middle
  // past a few dozen components.
  std::string CurrentPath() const {
    std::string p;
    const size_t n = stack_.size();
    for (size_t i = 1; i < n; ++i) {
      if (n > 24 && i == 8) {
        p += "...";
        i = n - 8;
      }
      const std::string& name = stack_[i].name;
      if (!p.empty() && name[0] != '[') p += ".";
      p += name;
    }
    return p;
  }

  std::string PathWith(const std::string& child) const {
    std::string p = CurrentPath();
    if (!p.empty() && !child.empty() && child[0] != '[') p += ".";
    return p + child;
  }

  bool Refuse(const std::string& what) {
    error_ = what;
    return false;
  }

  Json* root_;
  std::vector<Level> stack_;
  std::string key_;
  std::string error_;
  std::optional<size_t> error_offset_;
};

}  // namespace

Json ParseJson(const std::string& text, const std::string& source_name) {
  Json root;
  StrictJsonBuilder builder(&root);
  bool ok = false;
  try {
    ok = Json::sax_parse(text, &builder, Json::input_format_t::json, /*strict=*/true);
  } catch (const Json::exception& e) {
    // sax_parse reports through parse_error(); this is a defensive net so that no library
    // exception ever reaches the user raw.
    throw InputError(source_name + ": invalid JSON: " + e.what());
  }
  if (!ok) {
    if (builder.error_offset()) {
      throw InputError(TextPosition(text, *builder.error_offset(), source_name) +
                       ": invalid JSON: " + builder.error());
    }
    throw InputError(source_name + ": " + builder.error());
  }
  return root;
}

Json ReadJsonFile(const std::string& path) {
  return ParseJson(ReadRegularFile(path, "JSON file"), path);
}

void WriteJsonFileAtomically(const std::string& path, const Json& j) {
  std::string text;
  try {
    text = j.dump(2);
  } catch (const Json::type_error& e) {
    // type_error.316: a string (a --name, a path) that is not UTF-8; JSON cannot hold it.
    throw InputError(path + ": cannot write: a text value is not valid UTF-8 (" +
                     std::string(e.what()).substr(std::string(e.what()).find("] ") + 2) + ")");
  }
  WriteFileAtomically(path, text + "\n");
}

JsonReader::JsonReader(const Json& node, std::string source, std::string path)
    : node_(node), source_(std::move(source)), path_(std::move(path)) {
  if (!node_.is_object()) {
    throw InputError(Where() + ": expected a JSON object, got " + JsonTypeName(node_));
  }
}

JsonReader JsonReader::FromFile(const std::string& path, Json* storage) {
  *storage = ReadJsonFile(path);
  return JsonReader(*storage, path);
}

std::string JsonReader::KeyPath(const std::string& key) const {
  if (path_.empty()) return key;
  if (key.empty()) return path_;
  return path_ + "." + key;
}

std::string JsonReader::Where(const std::string& key) const {
  const std::string kp = KeyPath(key);
  if (kp.empty()) return source_;
  return source_ + ": key '" + kp + "'";
}

void JsonReader::Fail(const std::string& key, const std::string& what) const {
  throw InputError(Where(key) + ": " + what);
}

bool JsonReader::Has(const std::string& key) const { return node_.contains(key); }

const Json& JsonReader::Get(const std::string& key) const {
  auto it = node_.find(key);
  if (it == node_.end()) Fail(key, "missing required key");
  return *it;
}

JsonReader JsonReader::Child(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_object()) Fail(key, "expected an object, got " + JsonTypeName(v));
  return JsonReader(v, source_, KeyPath(key));
}

std::vector<std::string> JsonReader::Keys() const {
  std::vector<std::string> keys;
  for (auto it = node_.begin(); it != node_.end(); ++it) keys.push_back(it.key());
  return keys;
}

double JsonReader::GetDouble(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_number()) Fail(key, "expected a number, got " + JsonTypeName(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Fail(key, "expected a finite number");
  return x;
}

std::optional<double> JsonReader::GetOptionalDouble(const std::string& key) const {
  if (Get(key).is_null()) return std::nullopt;
  return GetDouble(key);
}

Json OptionalNumberToJson(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

double JsonReader::GetDouble(const std::string& key, double default_value) const {
  return Has(key) ? GetDouble(key) : default_value;
}

double JsonReader::GetPositiveDouble(const std::string& key) const {
  const double x = GetDouble(key);
  if (!(x > 0.0)) Fail(key, "expected a positive number, got " + FormatDouble(x));
  return x;
}

int JsonReader::GetInt(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_number_integer()) Fail(key, "expected an integer, got " + JsonTypeName(v));
  // Range-checked: get<int>() would wrap 4294967297 to 1.
  const bool fits = v.is_number_unsigned() ? v.get<Json::number_unsigned_t>() <= INT_MAX
                                           : v.get<Json::number_integer_t>() >= INT_MIN &&
                                                 v.get<Json::number_integer_t>() <= INT_MAX;
  if (!fits) {
    Fail(key, "integer " + v.dump() + " is outside the accepted range [" + std::to_string(INT_MIN) +
                  ", " + std::to_string(INT_MAX) + "]");
  }
  return v.get<int>();
}

int JsonReader::GetInt(const std::string& key, int default_value) const {
  return Has(key) ? GetInt(key) : default_value;
}

bool JsonReader::GetBool(const std::string& key, bool default_value) const {
  return Has(key) ? GetBool(key) : default_value;
}

uint64_t JsonReader::GetUint64(const std::string& key) const {
  const Json& v = Get(key);
  const bool ok =
      v.is_number_unsigned() || (v.is_number_integer() && v.get<Json::number_integer_t>() >= 0);
  if (!ok) Fail(key, "expected a non-negative integer, got " + JsonTypeName(v));
  return v.get<uint64_t>();
}

bool JsonReader::GetBool(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_boolean()) Fail(key, "expected true or false, got " + JsonTypeName(v));
  return v.get<bool>();
}

double JsonReader::GetDoubleOrNan(const std::string& key) const {
  return Get(key).is_null() ? NAN : GetDouble(key);
}

std::vector<std::string> JsonReader::GetStrings(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_array()) Fail(key, "expected an array of strings, got " + JsonTypeName(v));
  std::vector<std::string> out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string()) {
      Fail(key,
           "entry " + std::to_string(i + 1) + " is " + JsonTypeName(v[i]) + ", expected a string");
    }
    out.push_back(v[i].get<std::string>());
  }
  return out;
}

std::vector<JsonReader> JsonReader::GetObjects(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_array()) Fail(key, "expected an array of objects, got " + JsonTypeName(v));
  std::vector<JsonReader> out;
  for (size_t i = 0; i < v.size(); ++i) {
    out.emplace_back(v[i], source_, KeyPath(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

std::string JsonReader::GetString(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_string()) Fail(key, "expected a string, got " + JsonTypeName(v));
  return v.get<std::string>();
}

std::string JsonReader::GetString(const std::string& key, const std::string& default_value) const {
  return Has(key) ? GetString(key) : default_value;
}

Eigen::MatrixXd JsonReader::GetMatrix(const std::string& key) const {
  return MatrixFromJson(Get(key), Where(key));
}

Eigen::VectorXd JsonReader::GetVector(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_array()) Fail(key, "expected an array of numbers, got " + JsonTypeName(v));
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number()) {
      Fail(key,
           "entry " + std::to_string(i + 1) + " is " + JsonTypeName(v[i]) + ", expected a number");
    }
    out(static_cast<Eigen::Index>(i)) = v[i].get<double>();
    if (!std::isfinite(out(static_cast<Eigen::Index>(i)))) {
      Fail(key, "entry " + std::to_string(i + 1) + " is not finite");
    }
  }
  return out;
}

Eigen::MatrixXd JsonReader::GetScalarOrSquareMatrix(const std::string& key, int n) const {
  const Json& v = Get(key);
  if (v.is_number()) {
    return GetDouble(key) * Eigen::MatrixXd::Identity(n, n);
  }
  if (!v.is_array()) Fail(key, "expected a number or a matrix, got " + JsonTypeName(v));
  Eigen::MatrixXd m = GetMatrix(key);
  if (m.rows() != n || m.cols() != n) {
    Fail(key, "expected a scalar or a " + std::to_string(n) + "x" + std::to_string(n) +
                  " matrix, got " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()));
  }
  return m;
}

int JsonReader::RequireFormat(const std::string& kind,
                              const std::vector<int>& supported_versions) const {
  const std::string format = GetString("format");
  const std::string prefix = kind + "/";
  if (format.compare(0, prefix.size(), prefix) != 0) {
    Fail("format", "expected \"" + kind + "/<version>\", got \"" + format + "\"");
  }
  // Exact spelling: "vsds.design/1" only (not "/ 1", "/01" or "/1.0"), compared as text.
  for (int v : supported_versions) {
    if (format == prefix + std::to_string(v)) return v;
  }
  std::string list;
  for (int v : supported_versions) list += (list.empty() ? "" : ", ") + prefix + std::to_string(v);
  Fail("format", "unsupported version \"" + format + "\" (this vsds reads " + list + ")");
}

void JsonReader::RequireKnownKeys(std::initializer_list<std::string_view> allowed) const {
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    std::string list;
    for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    Fail(it.key(), "unknown key (a typo here would silently fall back to a default); expected " +
                       (list.empty() ? std::string("no keys") : "one of: " + list));
  }
}

}  // namespace vsds
