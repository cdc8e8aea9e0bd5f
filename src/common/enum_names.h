#pragma once
// The one table shape behind every mode of vsds (Ceres types.h style): an enum, a list of all its
// values, and its XToString. Parsing, the "a, b or c" list of messages and help texts, and the
// name → value map CLI11's CheckedTransformer takes are derived from that pair here, so a mode's
// spelling lives in exactly one place (its XToString).
#include <iterator>
#include <map>
#include <string>
#include <vector>

namespace vsds {

// The parse of a name through the table: false (and *value untouched) for an unknown name.
template <typename Values, typename Enum>
bool StringToEnum(const std::string& name, const Values& values, const char* (*to_string)(Enum),
                  Enum* value) {
  for (Enum v : values) {
    if (name == to_string(v)) {
      *value = v;
      return true;
    }
  }
  return false;
}

// Every value's name, in table order (CLI11's IsMember, help texts).
template <typename Values, typename Enum>
std::vector<std::string> EnumNames(const Values& values, const char* (*to_string)(Enum)) {
  std::vector<std::string> names;
  for (Enum v : values) names.push_back(to_string(v));
  return names;
}

// "a, b or c": the accepted names, for messages (`quote` wraps each name, e.g. "\"").
template <typename Values, typename Enum>
std::string EnumNameList(const Values& values, const char* (*to_string)(Enum),
                         const std::string& quote = "") {
  const size_t n = static_cast<size_t>(std::distance(std::begin(values), std::end(values)));
  std::string s;
  size_t i = 0;
  for (Enum v : values) {
    s += (i == 0 ? "" : i + 1 == n ? " or " : ", ") + quote + to_string(v) + quote;
    ++i;
  }
  return s;
}

// name → value for every value (CLI11's CheckedTransformer takes this map).
template <typename Values, typename Enum>
std::map<std::string, Enum> EnumNameMap(const Values& values, const char* (*to_string)(Enum)) {
  std::map<std::string, Enum> m;
  for (Enum v : values) m.emplace(to_string(v), v);
  return m;
}

}  // namespace vsds
