#pragma once
// CLI11 transformers for vsds' modes (the enums with name tables, common/enum_names.h).
#include <CLI/CLI.hpp>
#include <string>

#include "common/enum_names.h"

namespace vsds::cli {

// A CLI11 transformer from an enum's name table (common/enum_names.h): the name becomes the enum's
// value, anything else is "expected a, b or c, got 'x'" (CLI11 prefixes the flag).
template <typename Values, typename Enum>
CLI::Validator EnumChoice(const Values& values, const char* (*to_string)(Enum)) {
  const std::string list = EnumNameList(values, to_string);
  const auto map = EnumNameMap(values, to_string);
  return CLI::Validator(
      [map, list](std::string& input) -> std::string {
        const auto it = map.find(input);
        if (it == map.end()) return "expected " + list + ", got '" + input + "'";
        input = std::to_string(static_cast<int>(it->second));
        return std::string();
      },
      "{" + list + "}");
}

}  // namespace vsds::cli
