#include "common/json_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "common/error.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

Eigen::MatrixXd RoundTrip(const Eigen::MatrixXd& m) {
  // Through text, as a file would be.
  const Json parsed = ParseJson(MatrixToJson(m).dump(), "<test>");
  return MatrixFromJson(parsed, "<test>");
}

TEST(MatrixJson, RoundTripsGeneralScalarAndVectors) {
  Eigen::MatrixXd a(2, 3);
  a << 1.0, -2.5, 3e-17, 4.0, 1e300, -0.1;
  EXPECT_EQ(RoundTrip(a), a);  // dump() writes shortest round-trip representation: exact

  Eigen::MatrixXd scalar(1, 1);
  scalar << 0.4412;
  EXPECT_EQ(RoundTrip(scalar), scalar);

  Eigen::MatrixXd column(3, 1);
  column << 45.5, 29.19, -1.0;
  const Json cj = MatrixToJson(column);
  EXPECT_EQ(cj.dump(), "[[45.5],[29.19],[-1.0]]");
  EXPECT_EQ(RoundTrip(column), column);

  Eigen::MatrixXd row(1, 2);
  row << 25.53, 3.903;
  EXPECT_EQ(MatrixToJson(row).dump(), "[[25.53,3.903]]");
  EXPECT_EQ(RoundTrip(row), row);
}

void ExpectRejected(const std::string& text, const std::string& fragment) {
  try {
    MatrixFromJson(ParseJson(text, "m.json"), "m.json: key 'A'");
    FAIL() << "accepted " << text;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("m.json: key 'A'"), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}

TEST(MatrixJson, RejectsMalformedInput) {
  ExpectRejected("[[1, 2], [3]]", "not rectangular");
  ExpectRejected("[1, 2]", "row 1 is a number");
  ExpectRejected("[]", "empty");
  ExpectRejected("[[]]", "row 1 is empty");
  ExpectRejected("[[1, \"x\"]]", "entry (1,2) is a string");
  ExpectRejected("[[1, null]]", "entry (1,2) is null");
  ExpectRejected("3", "got a number");
  ExpectRejected("{\"a\": 1}", "got an object");
}

TEST(MatrixJson, NonFiniteIsWrittenAsNullAndRejectedOnRead) {
  Eigen::MatrixXd m(1, 2);
  m << 1.0, std::numeric_limits<double>::quiet_NaN();
  const Json j = MatrixToJson(m);
  EXPECT_TRUE(j[0][1].is_null());
  EXPECT_THROW(MatrixFromJson(j, "x"), InputError);
}

TEST(ParseJson, ReportsLineAndColumn) {
  try {
    ParseJson("{\n  \"a\": 1,\n  \"b\": ]\n}", "bad.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json:3:"), std::string::npos) << e.what();
  }
}

TEST(ReadJsonFile, MissingFileIsInputError) {
  EXPECT_THROW(ReadJsonFile("/nonexistent/dir/x.json"), InputError);
}

TEST(JsonReader, ErrorsNameFileAndKeyPath) {
  const Json j =
      ParseJson(R"({"format": "vsds.design/1", "dofs": {"plunge": {"w": "ten"}}})", "design.json");
  const JsonReader root(j, "design.json");
  const JsonReader plunge = root.Child("dofs").Child("plunge");
  try {
    plunge.GetDouble("w");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "design.json: key 'dofs.plunge.w': expected a number, got a string");
  }
  try {
    plunge.GetDouble("missing");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "design.json: key 'dofs.plunge.missing': missing required key");
  }
  EXPECT_DOUBLE_EQ(plunge.GetDouble("missing", 2.5), 2.5);
  EXPECT_EQ(root.RequireFormat("vsds.design", {1}), 1);
}

// The report readers' getters: a required bool, a number that may be null (NaN), a list of
// strings, the objects of an array each with its own key path, and an unsigned count.
TEST(JsonReader, ReportGettersAreStrictAndNameTheElement) {
  const Json j = ParseJson(
      R"({"ok": true, "bad": 1, "x": null, "y": 2.5, "s": ["a", "b"], "t": ["a", 3],
          "rows": [{"v": 1}, {"w": 2}], "n": 18446744073709551615, "m": -1})",
      "r.json");
  const JsonReader r(j, "r.json", "top");
  EXPECT_TRUE(r.GetBool("ok"));
  EXPECT_THROW(r.GetBool("bad"), InputError);
  EXPECT_THROW(r.GetBool("absent"), InputError);  // no default: required
  EXPECT_TRUE(std::isnan(r.GetDoubleOrNan("x")));
  EXPECT_EQ(r.GetDoubleOrNan("y"), 2.5);
  EXPECT_THROW(r.GetDoubleOrNan("absent"), InputError);
  EXPECT_THROW(r.GetDoubleOrNan("s"), InputError);
  EXPECT_EQ(r.GetStrings("s"), (std::vector<std::string>{"a", "b"}));
  EXPECT_THROW(r.GetStrings("t"), InputError);
  EXPECT_EQ(r.GetUint64("n"), std::numeric_limits<uint64_t>::max());
  EXPECT_THROW(r.GetUint64("m"), InputError);
  const std::vector<JsonReader> rows = r.GetObjects("rows");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].GetDouble("v"), 1.0);
  try {
    rows[1].GetDouble("v");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "r.json: key 'top.rows[1].v': missing required key");
  }
  EXPECT_THROW(r.GetObjects("s"), InputError);  // strings, not objects
}

TEST(JsonReader, RequireFormatRejectsUnknownVersionAndKind) {
  const Json v2 = ParseJson(R"({"format": "vsds.model/2"})", "m.json");
  try {
    JsonReader(v2, "m.json").RequireFormat("vsds.model", {1});
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("m.json: key 'format'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("unsupported version"), std::string::npos) << msg;
  }
  const Json other = ParseJson(R"({"format": "vsds.design/1"})", "m.json");
  EXPECT_THROW(JsonReader(other, "m.json").RequireFormat("vsds.model", {1}), InputError);
  const Json missing = ParseJson(R"({"A": 1})", "m.json");
  EXPECT_THROW(JsonReader(missing, "m.json").RequireFormat("vsds.model", {1}), InputError);
  const Json junk = ParseJson(R"({"format": "vsds.model/1x"})", "m.json");
  EXPECT_THROW(JsonReader(junk, "m.json").RequireFormat("vsds.model", {1}), InputError);
}

TEST(JsonReader, ScalarOrSquareMatrix) {
  const Json j = ParseJson(R"({"s": 2, "m": [[1, 0], [0, 3]], "bad": [[1, 2]]})", "w.json");
  const JsonReader r(j, "w.json");
  EXPECT_EQ(r.GetScalarOrSquareMatrix("s", 2), 2.0 * Eigen::MatrixXd::Identity(2, 2));
  EXPECT_EQ(r.GetScalarOrSquareMatrix("m", 2)(1, 1), 3.0);
  EXPECT_THROW(r.GetScalarOrSquareMatrix("bad", 2), InputError);
}

// The message of the InputError `f` throws (empty and a test failure when it does not).
template <typename F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "accepted";
  return "";
}

// Issue 19: 100 000 nested '[' crashed vsds (stack overflow when the parsed document was copied
// and dumped for its content hash). The nesting limit refuses it while parsing.
TEST(ParseJson, DeepNestingIsRefusedWhileParsing) {
  const std::string deep = "{\"A\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const std::string msg = InputErrorOf([&] { ParseJson(deep, "model.json"); });
  EXPECT_NE(msg.find("model.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nesting deeper than 64"), std::string::npos) << msg;
  EXPECT_NE(msg.find("key 'A[0][0]"), std::string::npos) << msg;
  EXPECT_LT(msg.size(), 300u) << "the key path is abbreviated";
  // At the limit itself it parses (root object + 63 arrays = 64 levels).
  const std::string ok = "{\"A\": " + std::string(63, '[') + "1" + std::string(63, ']') + "}";
  EXPECT_NO_THROW(ParseJson(ok, "model.json"));
  const std::string over = "{\"A\": " + std::string(64, '[') + "1" + std::string(64, ']') + "}";
  EXPECT_THROW(ParseJson(over, "model.json"), InputError);
}

// Issue 19: "airspeed_mps": 1e400 escaped as a raw nlohmann out_of_range.406 (exit 1, no file).
TEST(ParseJson, NumberOverflowNamesFileLineAndKey) {
  const std::string msg = InputErrorOf(
      [] { ParseJson("{\n  \"name\": \"x\",\n  \"airspeed_mps\": 1e400\n}", "scenario.json"); });
  EXPECT_NE(msg.find("scenario.json:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("key 'airspeed_mps'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1e400"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("json.exception"), std::string::npos) << msg;
  // Inside nested objects and arrays the path is complete.
  const std::string nested =
      InputErrorOf([] { ParseJson(R"({"dofs": {"plunge": {"A": [[1, -1e999]]}}})", "c.json"); });
  EXPECT_NE(nested.find("key 'dofs.plunge.A[0][1]'"), std::string::npos) << nested;
}

TEST(ParseJson, DuplicateKeysAreRefused) {
  const std::string msg = InputErrorOf(
      [] { ParseJson(R"({"limits": {"max_voltage_v": 5, "max_voltage_v": 50}})", "c.json"); });
  EXPECT_NE(msg.find("c.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'limits.max_voltage_v' appears twice"), std::string::npos) << msg;
  // The same key in different objects is fine.
  EXPECT_NO_THROW(ParseJson(R"({"a": {"k": 1}, "b": {"k": 2}, "c": [{"k": 1}, {"k": 2}]})", "x"));
}

TEST(ParseJson, SyntaxErrorsHaveNoLibraryPrefix) {
  const std::string msg = InputErrorOf([] { ParseJson("{\"a\": [1, 2,]}", "x.json"); });
  EXPECT_NE(msg.find("x.json:1:"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("json.exception"), std::string::npos) << msg;
  EXPECT_THROW(ParseJson("{} trailing", "x.json"), InputError);
  EXPECT_THROW(ParseJson("", "x.json"), InputError);
}

TEST(ReadJsonFile, DirectoryIsNamedAsSuch) {
  const std::string msg = InputErrorOf([] { ReadJsonFile("/tmp"); });
  EXPECT_NE(msg.find("/tmp: is a directory"), std::string::npos) << msg;
}

// Issue 19: "vsds.design/ 1" was accepted (std::stoi skips blanks).
TEST(JsonReader, RequireFormatIsExact) {
  for (const char* f : {"vsds.design/ 1", "vsds.design/01", "vsds.design/1.0", "vsds.design/+1",
                        "vsds.design/1 "}) {
    const Json j = {{"format", f}};
    const std::string msg =
        InputErrorOf([&] { JsonReader(j, "d.json").RequireFormat("vsds.design", {1}); });
    EXPECT_NE(msg.find("d.json: key 'format'"), std::string::npos) << f << ": " << msg;
  }
}

// Issue 19: subdevice 4294967297 was read as 1.
TEST(JsonReader, GetIntIsRangeChecked) {
  const Json j = ParseJson(
      R"({"big": 4294967297, "neg": -4294967297, "max": 2147483647, "min": -2147483648,
          "huge": 18446744073709551615})",
      "rig.json");
  const JsonReader r(j, "rig.json");
  EXPECT_EQ(r.GetInt("max"), 2147483647);
  EXPECT_EQ(r.GetInt("min"), -2147483647 - 1);
  for (const char* k : {"big", "neg", "huge"}) {
    const std::string msg = InputErrorOf([&] { r.GetInt(k); });
    EXPECT_NE(msg.find(std::string("rig.json: key '") + k + "'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("outside the accepted range"), std::string::npos) << msg;
  }
}

TEST(JsonReader, RequireKnownKeysNamesTheUnknownOne) {
  const Json j = ParseJson(R"({"limits": {"max_voltage_v": 5, "max_curent_a": 2}})", "c.json");
  const JsonReader limits = JsonReader(j, "c.json").Child("limits");
  const std::string msg = InputErrorOf([&] {
    limits.RequireKnownKeys({"max_voltage_v", "max_current_a"});
  });
  EXPECT_NE(msg.find("c.json: key 'limits.max_curent_a': unknown key"), std::string::npos) << msg;
  EXPECT_NE(msg.find("max_current_a"), std::string::npos) << msg;
  EXPECT_NO_THROW(limits.RequireKnownKeys({"max_voltage_v", "max_curent_a", "other"}));
}

// A number printed with %f could be 309 digits long; messages use the shortest form.
TEST(JsonReader, NumbersInMessagesAreShort) {
  const Json j = ParseJson(R"({"rate_hz": -1e308})", "d.json");
  const std::string msg =
      InputErrorOf([&] { JsonReader(j, "d.json").GetPositiveDouble("rate_hz"); });
  EXPECT_NE(msg.find("-1e+308"), std::string::npos) << msg;
  EXPECT_LT(msg.size(), 120u) << msg;
}

TEST(WriteJsonFile, NonUtf8TextIsInputErrorAndWritesNothing) {
  const std::string dir = testing::MakeTempDir("json_write");
  const Json j = {{"name", std::string("pl\xff"
                                       "unge")}};
  const std::string msg = InputErrorOf([&] { WriteJsonFileAtomically(dir + "/m.json", j); });
  EXPECT_NE(msg.find(dir + "/m.json: cannot write"), std::string::npos) << msg;
  EXPECT_NE(msg.find("UTF-8"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(dir + "/m.json"));
}

}  // namespace
}  // namespace vsds
