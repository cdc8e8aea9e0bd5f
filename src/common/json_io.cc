#include "common/json_io.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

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

Json ParseJson(const std::string& text, const std::string& source_name) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // nlohmann reports a byte offset; translate it to line and column for the user.
    size_t line = 1, col = 1;
    const size_t end = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    for (size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    const size_t pos = what.find("parse error");
    if (pos != std::string::npos) what = what.substr(pos);
    throw InputError(source_name + ":" + std::to_string(line) + ":" + std::to_string(col) +
                     ": invalid JSON: " + what);
  }
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseJson(ss.str(), path);
}

void WriteJsonFileAtomically(const std::string& path, const Json& j) {
  WriteFileAtomically(path, j.dump(2) + "\n");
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

double JsonReader::GetDouble(const std::string& key, double default_value) const {
  return Has(key) ? GetDouble(key) : default_value;
}

double JsonReader::GetPositiveDouble(const std::string& key) const {
  const double x = GetDouble(key);
  if (!(x > 0.0)) Fail(key, "expected a positive number, got " + std::to_string(x));
  return x;
}

int JsonReader::GetInt(const std::string& key) const {
  const Json& v = Get(key);
  if (!v.is_number_integer()) Fail(key, "expected an integer, got " + JsonTypeName(v));
  return v.get<int>();
}

int JsonReader::GetInt(const std::string& key, int default_value) const {
  return Has(key) ? GetInt(key) : default_value;
}

bool JsonReader::GetBool(const std::string& key, bool default_value) const {
  if (!Has(key)) return default_value;
  const Json& v = Get(key);
  if (!v.is_boolean()) Fail(key, "expected true or false, got " + JsonTypeName(v));
  return v.get<bool>();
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
  const std::string ver = format.substr(prefix.size());
  int version = -1;
  try {
    size_t used = 0;
    version = std::stoi(ver, &used);
    if (used != ver.size()) version = -1;
  } catch (const std::exception&) {
    version = -1;
  }
  for (int v : supported_versions) {
    if (v == version) return version;
  }
  std::string list;
  for (int v : supported_versions) list += (list.empty() ? "" : ", ") + prefix + std::to_string(v);
  Fail("format", "unsupported version \"" + format + "\" (this vsds reads " + list + ")");
}

}  // namespace vsds
