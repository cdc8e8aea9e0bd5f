#include "common/text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace vsds {

namespace {

// Length of the well-formed UTF-8 sequence starting at s[i], or 0 when the bytes there are not
// one (RFC 3629, table 3-7 of the Unicode standard).
size_t Utf8SequenceLength(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  size_t len = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    len = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    len = 3;
    if (c == 0xE0) lo = 0xA0;  // no overlong forms
    if (c == 0xED) hi = 0x9F;  // no UTF-16 surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    len = 4;
    if (c == 0xF0) lo = 0x90;  // no overlong forms
    if (c == 0xF4) hi = 0x8F;  // nothing above U+10FFFF
  } else {
    return 0;
  }
  if (i + len > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (size_t k = 2; k < len; ++k) {
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  }
  return len;
}

void AppendHexEscape(std::string* out, unsigned char c) {
  static const char kHex[] = "0123456789ABCDEF";
  out->append("\\x");
  out->push_back(kHex[c >> 4]);
  out->push_back(kHex[c & 0xF]);
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool IsValidUtf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    const size_t len = Utf8SequenceLength(s, i);
    if (len == 0) return false;
    i += len;
  }
  return true;
}

std::u16string Utf8ToUtf16(std::string_view s) {
  std::u16string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t len = Utf8SequenceLength(s, i);
    if (len == 0) {
      out.push_back(u'\uFFFD');
      ++i;
      continue;
    }
    const unsigned char c0 = static_cast<unsigned char>(s[i]);
    char32_t cp = len == 1 ? c0 : len == 2 ? (c0 & 0x1F) : len == 3 ? (c0 & 0x0F) : (c0 & 0x07);
    for (size_t k = 1; k < len; ++k) cp = (cp << 6) | (static_cast<unsigned char>(s[i + k]) & 0x3F);
    if (cp >= 0x10000) {
      cp -= 0x10000;
      out.push_back(static_cast<char16_t>(0xD800 + (cp >> 10)));
      out.push_back(static_cast<char16_t>(0xDC00 + (cp & 0x3FF)));
    } else {
      out.push_back(static_cast<char16_t>(cp));
    }
    i += len;
  }
  return out;
}

std::string Utf16ToUtf8(std::u16string_view s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    char32_t cp = s[i];
    if (cp >= 0xD800 && cp <= 0xDBFF && i + 1 < s.size() && s[i + 1] >= 0xDC00 &&
        s[i + 1] <= 0xDFFF) {
      cp = 0x10000 + ((cp - 0xD800) << 10) + (s[i + 1] - 0xDC00);
      ++i;
    } else if (cp >= 0xD800 && cp <= 0xDFFF) {
      cp = 0xFFFD;
    }
    if (cp < 0x80) {
      out.push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
      out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
      out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
      out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  }
  return out;
}

std::string EscapeText(std::string_view s, bool escape_backslash) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t len = Utf8SequenceLength(s, i);
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (len == 0) {
      AppendHexEscape(&out, c);
      ++i;
      continue;
    }
    if (len == 1) {
      if (c == '\n') {
        out.append("\\n");
      } else if (c == '\r') {
        out.append("\\r");
      } else if (c == '\t') {
        out.append("\\t");
      } else if (c < 0x20 || c == 0x7F) {
        AppendHexEscape(&out, c);
      } else if (c == '\\' && escape_backslash) {
        out.append("\\\\");
      } else {
        out.push_back(static_cast<char>(c));
      }
    } else {
      out.append(s.substr(i, len));
    }
    i += len;
  }
  return out;
}

bool UnescapeText(std::string_view s, std::string* out, size_t* bad_offset) {
  out->clear();
  out->reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7F) {
      *bad_offset = i;
      return false;
    }
    if (c != '\\') {
      out->push_back(static_cast<char>(c));
      continue;
    }
    if (i + 1 >= s.size()) {
      *bad_offset = i;
      return false;
    }
    const char e = s[i + 1];
    if (e == '\\') {
      out->push_back('\\');
    } else if (e == 'n') {
      out->push_back('\n');
    } else if (e == 'r') {
      out->push_back('\r');
    } else if (e == 't') {
      out->push_back('\t');
    } else if (e == 'x' && i + 3 < s.size() && HexValue(s[i + 2]) >= 0 && HexValue(s[i + 3]) >= 0) {
      out->push_back(static_cast<char>(HexValue(s[i + 2]) * 16 + HexValue(s[i + 3])));
      i += 2;
    } else {
      *bad_offset = i;
      return false;
    }
    ++i;
  }
  return true;
}

std::string FormatDouble(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::string FormatNumber(const char* format, double v) {
  const std::string_view f(format);
  if (!f.empty() && f.back() == 'f' && !(std::fabs(v) < 1e9)) {
    // The width: the digits after '%' and its flags.
    size_t i = f.find('%');
    bool left = false;
    for (++i; i < f.size() && std::string_view("-+ #0").find(f[i]) != std::string_view::npos; ++i) {
      left = left || f[i] == '-';
    }
    size_t width = 0;
    for (; i < f.size() && f[i] >= '0' && f[i] <= '9'; ++i) width = 10 * width + size_t(f[i] - '0');
    std::string s = FormatDouble(v);
    if (s.size() < width) s.insert(left ? s.end() : s.begin(), width - s.size(), ' ');
    return s;
  }
  char buf[64];  // 1e9 > |v|: at most 10 integer digits, and the reports' precisions are small
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string FormatSignificant(double v, int digits) {
  char buf[64];  // digits beyond 17 add nothing to a double
  std::snprintf(buf, sizeof buf, "%.*g", std::clamp(digits, 1, 17), v);
  return buf;
}

std::string FormatFixed(double v, int digits) {
  const std::string format = "%." + std::to_string(std::clamp(digits, 0, 17)) + "f";
  return FormatNumber(format.c_str(), v);
}

std::string FormatComplex(std::complex<double> z, int digits, bool omit_zero_imaginary) {
  std::string s = FormatSignificant(z.real(), digits);
  if (!omit_zero_imaginary || z.imag() != 0.0) {
    s += (z.imag() < 0 ? "-" : "+") + FormatSignificant(std::abs(z.imag()), digits) + "i";
  }
  return s;
}

}  // namespace vsds
