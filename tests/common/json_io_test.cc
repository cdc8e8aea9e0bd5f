#include "common/json_io.h"

#include <gtest/gtest.h>

#include <limits>

#include "common/error.h"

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

}  // namespace
}  // namespace vsds
