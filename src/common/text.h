#pragma once
// Text that comes from users (file contents, flags, key names) and goes into messages or into the
// line-oriented metadata of logs: one escaping for both, so that neither a non-UTF-8 byte nor a
// control character (a newline that would end a message or fake a log line) gets through raw.
#include <complex>
#include <string>
#include <string_view>

namespace vsds {

// True when `s` is well-formed UTF-8 (no overlong forms, no surrogates, nothing above U+10FFFF).
bool IsValidUtf8(std::string_view s);

// `s` with every byte that is not part of a well-formed UTF-8 sequence, and every control
// character (U+0000..U+001F, U+007F), replaced by an escape: \n, \r, \t, or \xHH. With
// `escape_backslash` a backslash becomes "\\" too, which makes the escaping reversible
// (UnescapeText); messages leave backslashes alone (they are readable and never ambiguous there).
std::string EscapeText(std::string_view s, bool escape_backslash);

// Inverse of EscapeText(s, true): "\\", "\n", "\r", "\t" and "\xHH" are decoded. A raw control
// character, a backslash followed by anything else, or a truncated "\x" makes it return false
// with the 0-based byte offset of the defect in `*bad_offset`.
bool UnescapeText(std::string_view s, std::string* out, size_t* bad_offset);

// UTF-16 code units of UTF-8 text (MATLAB's char arrays are UTF-16). A byte that is not part of a
// well-formed UTF-8 sequence becomes U+FFFD.
std::u16string Utf8ToUtf16(std::string_view s);
// UTF-8 of UTF-16 code units; an unpaired surrogate becomes U+FFFD.
std::string Utf16ToUtf8(std::u16string_view s);

// A double for a message: shortest round-trip %g-style form ("1e+308", never 309 digits of %f).
std::string FormatDouble(double v);

// One number with a printf format of one conversion ("%12.2f", "%.4g"), except that a fixed-point
// conversion (f) of a number not below 1e9 in magnitude, or not finite, prints FormatDouble's short
// form padded to the format's width (left-aligned with '-'): a report or message never shows 309
// digits of %f, nor a number cut at a buffer's end.
std::string FormatNumber(const char* format, double v);

// v with `digits` significant digits in %g form ("%.*g", what an ostream prints at that
// precision): the one way a message or report prints a number to a given precision.
std::string FormatSignificant(double v, int digits);
// v with `digits` digits after the point ("%.*f"), through FormatNumber's guard: a huge or
// non-finite v prints in the short form.
std::string FormatFixed(double v, int digits);
// z as "re+imi" / "re-imi", each part with `digits` significant digits (FormatSignificant); with
// omit_zero_imaginary a real z prints as "re".
std::string FormatComplex(std::complex<double> z, int digits = 6, bool omit_zero_imaginary = false);

}  // namespace vsds
