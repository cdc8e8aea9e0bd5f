#include "common/text.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "common/error.h"
#include "common/log_metadata.h"

namespace vsds {
namespace {

TEST(Utf8, ValidAndInvalidSequences) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plunge \xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80"));  // é € 😀
  EXPECT_FALSE(IsValidUtf8("\xFF"));
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));      // surrogate U+D800
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xE2\x82"));          // truncated
}

TEST(EscapeText, ControlAndInvalidBytesAreEscapedValidTextKept) {
  EXPECT_EQ(EscapeText("a\nb\r\tc\x01\x7f", false), "a\\nb\\r\\tc\\x01\\x7F");
  EXPECT_EQ(EscapeText("pl\xffunge \xC3\xA9", false), "pl\\xFFunge \xC3\xA9");
  EXPECT_EQ(EscapeText("C:\\data", false), "C:\\data");
  EXPECT_EQ(EscapeText("C:\\data", true), "C:\\\\data");
}

TEST(EscapeText, UnescapeInvertsEscapeForEveryByte) {
  std::string all;
  for (int c = 0; c < 256; ++c) all.push_back(static_cast<char>(c));
  all += "\\x41\\n";  // text that looks like escapes must survive too
  const std::string escaped = EscapeText(all, true);
  for (char c : escaped) {
    EXPECT_FALSE(static_cast<unsigned char>(c) < 0x20 || c == 0x7f) << "raw control byte";
  }
  std::string back;
  size_t bad = 0;
  ASSERT_TRUE(UnescapeText(escaped, &back, &bad)) << bad;
  EXPECT_EQ(back, all);
  EXPECT_FALSE(UnescapeText("a\\q", &back, &bad));
  EXPECT_EQ(bad, 1u);
  EXPECT_FALSE(UnescapeText("a\\x4", &back, &bad));
  EXPECT_FALSE(UnescapeText("a\\", &back, &bad));
  EXPECT_FALSE(UnescapeText("a\x01", &back, &bad));
}

// Issue 19: a non-UTF-8 --name reached the terminal raw; every vsds::Error is one clean line.
TEST(ErrorMessages, AreOneLineOfValidUtf8) {
  const InputError e(std::string("vsds identify: --name 'pl\xff\nunge'"));
  EXPECT_STREQ(e.what(), "vsds identify: --name 'pl\\xFF\\nunge'");
  EXPECT_TRUE(IsValidUtf8(e.what()));
}

TEST(FormatDouble, ShortestRoundTrip) {
  EXPECT_EQ(FormatDouble(1e308), "1e+308");
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(-2.5), "-2.5");
  EXPECT_EQ(std::stod(FormatDouble(1.0 / 3.0)), 1.0 / 3.0);
}

// Issue 19: "%f" printed a 309-digit number for 1e308 (and a 64-byte buffer cut it silently).
TEST(FormatNumber, FixedPointOnlyForModestNumbers) {
  EXPECT_EQ(FormatNumber("%.2f", 3.14159), "3.14");
  EXPECT_EQ(FormatNumber("%12.2f", -42.5), "      -42.50");
  EXPECT_EQ(FormatNumber("%.2f", 999999999.994), "999999999.99");  // just below the 1e9 bound
  EXPECT_EQ(FormatNumber("%.2f", -1e300), "-1e+300");
  EXPECT_EQ(FormatNumber("%12.2f", 1e308), "      1e+308");  // the width is kept
  EXPECT_EQ(FormatNumber("%-9.1f", 2e9), "2e+09    ");       // '-': left-aligned
  EXPECT_EQ(FormatNumber("%3.1f", -1.5e200), "-1.5e+200");   // wider than the width: as is
  EXPECT_EQ(FormatNumber("%.0f", std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(FormatNumber("%8.3f", std::nan("")), "     nan");
  EXPECT_EQ(FormatNumber("%.4g", 1e308), "1e+308");  // %g is short already: printf's own
}

// The one significant-digits and fixed-digits formatting every stage's messages use: the same
// text an ostream prints at that precision (what the stages' own helpers printed before).
TEST(FormatSignificant, PrintsWhatAnOstreamPrintsAtThatPrecision) {
  for (double v : {0.0, -0.0, 1.0, -2.5, 1.0 / 3.0, 123456789.0, 1e-300, 6.02214076e23,
                   std::numeric_limits<double>::infinity(), -1e308}) {
    for (int digits : {1, 4, 6, 10, 17}) {
      std::ostringstream s;
      s.precision(digits);
      s << v;
      EXPECT_EQ(FormatSignificant(v, digits), s.str()) << v << " at " << digits;
    }
  }
  EXPECT_EQ(FormatSignificant(1.0 / 3.0, 0), "0.3");  // clamped to 1 digit
  EXPECT_EQ(FormatSignificant(std::nan(""), 4), "nan");
}

TEST(FormatFixed, IsFormatNumbersFixedPoint) {
  EXPECT_EQ(FormatFixed(3.14159, 2), "3.14");
  EXPECT_EQ(FormatFixed(-0.5, 0), "-0");
  EXPECT_EQ(FormatFixed(1e308, 1), "1e+308");  // the guard against 309 digits
  EXPECT_EQ(FormatFixed(2.0, 3), FormatNumber("%.3f", 2.0));
}

// Issue 19: a scenario name with a newline and a fake header injected raw lines into a run log.
TEST(LogMetadata, ValuesCannotInjectLines) {
  const std::string name = "case1\nt,u,y\n# config_hash: forged";
  const std::string line = FormatMetadataLine("scenario", name);
  EXPECT_EQ(line, "# scenario: case1\\nt,u,y\\n# config_hash: forged\n");
  EXPECT_EQ(line.find('\n'), line.size() - 1) << "exactly one line";
  std::string key, value, error;
  ASSERT_TRUE(ParseMetadataLine(line.substr(0, line.size() - 1), &key, &value, &error));
  EXPECT_EQ(error, "");
  EXPECT_EQ(key, "scenario");
  EXPECT_EQ(value, name);
  EXPECT_THROW(FormatMetadataLine("bad key", "v"), InputError);
  EXPECT_THROW(FormatMetadataLine("", "v"), InputError);
}

TEST(LogMetadata, CommentsAndMalformedValues) {
  std::string key, value, error;
  EXPECT_FALSE(ParseMetadataLine("# vsds chirp log", &key, &value, &error));
  EXPECT_FALSE(ParseMetadataLine("# a comment: with a colon", &key, &value, &error));
  ASSERT_TRUE(ParseMetadataLine("#rate_hz:  2000 ", &key, &value, &error));
  EXPECT_EQ(key, "rate_hz");
  EXPECT_EQ(value, "2000");
  ASSERT_TRUE(ParseMetadataLine("# path: C:\\data", &key, &value, &error));
  EXPECT_NE(error.find("metadata 'path': malformed value at column 11"), std::string::npos)
      << error;
}

}  // namespace
}  // namespace vsds
