#include "common/log_metadata.h"

#include <cctype>

#include "common/error.h"
#include "common/text.h"

namespace vsds {

namespace {
constexpr size_t kMaxKeyLength = 64;

std::string_view Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}
}  // namespace

bool IsValidMetadataKey(std::string_view key) {
  if (key.empty() || key.size() > kMaxKeyLength) return false;
  for (char c : key) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) {
      return false;
    }
  }
  return true;
}

std::string FormatMetadataLine(std::string_view key, std::string_view value) {
  if (!IsValidMetadataKey(key)) {
    throw InputError("log metadata key '" + std::string(key) +
                     "': expected 1 to 64 characters of A-Z a-z 0-9 _ . -");
  }
  return "# " + std::string(key) + ": " + EscapeText(value, /*escape_backslash=*/true) + "\n";
}

bool ParseMetadataLine(std::string_view line, std::string* key, std::string* value,
                       std::string* error) {
  error->clear();
  std::string_view t = Trim(line);
  if (t.empty() || t[0] != '#') return false;
  t.remove_prefix(1);
  const size_t colon = t.find(':');
  if (colon == std::string_view::npos) return false;
  const std::string_view k = Trim(t.substr(0, colon));
  if (!IsValidMetadataKey(k)) return false;
  *key = std::string(k);
  const std::string_view raw = Trim(t.substr(colon + 1));
  size_t bad = 0;
  if (!UnescapeText(raw, value, &bad)) {
    const size_t column = static_cast<size_t>(raw.data() - line.data()) + bad + 1;
    *error = "metadata '" + *key + "': malformed value at column " + std::to_string(column) +
             " (expected text with \\\\, \\n, \\r, \\t or \\xHH escapes and no control characters)";
  }
  return true;
}

}  // namespace vsds
