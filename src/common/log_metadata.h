#pragma once
// The "# key: value" metadata lines of vsds CSV logs (interfaces.md, "Logs"), written by the run
// log writer and the chirp writer and read by ingest. One format in one place so that a value can
// never inject lines: a scenario name with a newline and a fake header would otherwise become raw
// log lines (and the log unreadable, or worse, misread).
//
//   key:   1 to 64 characters of [A-Za-z0-9_.-]
//   value: EscapeText(value, escape_backslash=true): backslash, control characters and bytes that
//          are not UTF-8 are written as \\, \n, \r, \t, \xHH; the line holds no raw control byte.
#include <string>
#include <string_view>

namespace vsds {

bool IsValidMetadataKey(std::string_view key);

// "# key: escaped value\n". Throws InputError naming the key when it is not a valid key (keys are
// chosen by the program, so that is a programming or configuration error, never silently fixed).
std::string FormatMetadataLine(std::string_view key, std::string_view value);

// Parses one line that starts with '#' (after leading blanks). Returns false when it is a comment,
// not metadata (no ':' or no valid key before it). Returns true with the key and decoded value for
// metadata; `*error` is set (and the result still true) when the value is malformed: a raw control
// character or an invalid escape, described with its column.
bool ParseMetadataLine(std::string_view line, std::string* key, std::string* value,
                       std::string* error);

}  // namespace vsds
