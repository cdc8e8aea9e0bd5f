// The MAT writer (src/matfile): logs read back by ingest bit for bit (the reader `vsds identify`
// uses), JSON documents as the structs the header describes (read back with matio, v5 and v7.3
// compared element by element), names and failures. Octave's view of the same files is checked by
// octave_mat_test.py.
#include <gtest/gtest.h>
#include <matio.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/json_io.h"
#include "ingest/log.h"
#include "matfile/mat_writer.h"
#include "runtime/log_writer.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::matfile {
namespace {

struct VarFree {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using Var = std::unique_ptr<matvar_t, VarFree>;
struct MatClose {
  void operator()(mat_t* m) const { Mat_Close(m); }
};

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

// Values whose decimal forms are long: a log written with %.10g would not reproduce them.
std::vector<double> Awkward(size_t n, double phase) {
  std::vector<double> v(n);
  for (size_t k = 0; k < n; ++k) v[k] = std::sin(0.37 * k + phase) / 3.0 + 1e-17 * k;
  return v;
}

class MatLogRoundTrip : public ::testing::TestWithParam<MatVersion> {};

TEST_P(MatLogRoundTrip, IngestReadsSignalsAndMetadataBitForBit) {
  const std::string dir = testing::MakeTempDir("matfile_log");
  const std::string path = dir + "/log.mat";
  const size_t n = 500;
  std::vector<double> t(n), u = Awkward(n, 0.1), y = Awkward(n, 0.7);
  for (size_t k = 0; k < n; ++k) t[k] = k * 1e-4;
  {
    MatWriter w(path, GetParam());
    w.WriteLog(
        {{"t", "s", &t}, {"u", "V", &u}, {"y", "N\u00b7m", &y}},
        {{"dof", "pitch"}, {"scenario", "caf\u00e9 \u2013 \"quoted\""}, {"rate_hz", "10000"}});
    EXPECT_FALSE(Exists(path)) << "the destination appears only at Commit()";
    w.Commit();
  }
  ingest::LogSelection sel;
  sel.detrend = ingest::Detrend::kNone;
  const ingest::Log log = ingest::LoadLog(path, sel);
  EXPECT_EQ(log.format, GetParam() == MatVersion::kV5 ? "mat-v5" : "mat-v7.3");
  ASSERT_EQ(log.num_samples(), static_cast<int>(n));
  for (size_t k = 0; k < n; ++k) {
    // Exact: a MAT file holds the doubles themselves.
    ASSERT_EQ(std::memcmp(&log.u[k], &u[k], sizeof(double)), 0) << k;
    ASSERT_EQ(std::memcmp(&log.y[k], &y[k], sizeof(double)), 0) << k;
  }
  EXPECT_DOUBLE_EQ(log.sample_time_s, 1e-4);
  EXPECT_EQ(log.metadata.at("dof"), "pitch");
  EXPECT_EQ(log.metadata.at("scenario"), "caf\u00e9 \u2013 \"quoted\"");  // UTF-16 both ways
  EXPECT_EQ(log.metadata.at("rate_hz"), "10000");
  EXPECT_EQ(log.metadata.size(), 3u);
}

INSTANTIATE_TEST_SUITE_P(Versions, MatLogRoundTrip,
                         ::testing::Values(MatVersion::kV5, MatVersion::kV73));

// Reads every top-level variable of a MAT file.
std::vector<Var> ReadAll(const std::string& path) {
  std::unique_ptr<mat_t, MatClose> mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  EXPECT_TRUE(mat) << path;
  std::vector<Var> vars;
  if (!mat) return vars;
  std::vector<std::string> names;
  while (Var info{Mat_VarReadNextInfo(mat.get())}) names.push_back(info->name);
  for (const auto& n : names) vars.emplace_back(Mat_VarRead(mat.get(), n.c_str()));
  return vars;
}

size_t Numel(const matvar_t* v) {
  size_t n = 1;
  for (int d = 0; d < v->rank; ++d) n *= v->dims[d];
  return n;
}

// Element-by-element equality of two matio trees (class, dims, field names, bytes).
void ExpectSameTree(const matvar_t* a, const matvar_t* b, const std::string& where) {
  ASSERT_NE(a, nullptr) << where;
  ASSERT_NE(b, nullptr) << where;
  ASSERT_EQ(a->class_type, b->class_type) << where;
  ASSERT_EQ(a->rank, b->rank) << where;
  for (int d = 0; d < a->rank; ++d) ASSERT_EQ(a->dims[d], b->dims[d]) << where;
  EXPECT_EQ(a->isLogical, b->isLogical) << where;
  const size_t n = Numel(a);
  if (a->class_type == MAT_C_STRUCT) {
    const unsigned nf = Mat_VarGetNumberOfFields(const_cast<matvar_t*>(a));
    ASSERT_EQ(nf, Mat_VarGetNumberOfFields(const_cast<matvar_t*>(b))) << where;
    char* const* fa = Mat_VarGetStructFieldnames(a);
    char* const* fb = Mat_VarGetStructFieldnames(b);
    for (unsigned f = 0; f < nf; ++f) {
      ASSERT_STREQ(fa[f], fb[f]) << where;
      for (size_t i = 0; i < n; ++i) {
        ExpectSameTree(Mat_VarGetStructFieldByIndex(const_cast<matvar_t*>(a), f, i),
                       Mat_VarGetStructFieldByIndex(const_cast<matvar_t*>(b), f, i),
                       where + "." + fa[f]);
      }
    }
  } else if (a->class_type == MAT_C_CELL) {
    for (size_t i = 0; i < n; ++i) {
      ExpectSameTree(Mat_VarGetCell(const_cast<matvar_t*>(a), static_cast<int>(i)),
                     Mat_VarGetCell(const_cast<matvar_t*>(b), static_cast<int>(i)),
                     where + "{" + std::to_string(i + 1) + "}");
    }
  } else if (n > 0) {
    const size_t bytes = n * Mat_SizeOfClass(a->class_type);
    ASSERT_GE(a->nbytes, bytes) << where;
    ASSERT_GE(b->nbytes, bytes) << where;
    EXPECT_EQ(std::memcmp(a->data, b->data, bytes), 0) << where;
  }
}

const matvar_t* Field(const matvar_t* s, const char* name) {
  return Mat_VarGetStructFieldByName(const_cast<matvar_t*>(s), name, 0);
}

TEST(MatJson, MappingOfEveryJsonKindAndV5EqualsV73) {
  const std::string dir = testing::MakeTempDir("matfile_json");
  const Json doc = Json::parse(R"({
    "A": [[1.5, -2.25], [0.1, 1e-300]], "col": [[3], [4]], "poles": [0.5, -0.25],
    "nan_entry": [[1, null]], "empty": [], "nothing": null, "flag": true, "off": false,
    "name": "plunge \u00b7 N", "blank": "", "nested": {"k": 7, "inner": {}},
    "list": [{"a": 1}, "text", [1, 2]], "big": 123456789012345678 })");
  WriteJsonMat(dir + "/v5.mat", MatVersion::kV5, "doc", doc);
  WriteJsonMat(dir + "/v73.mat", MatVersion::kV73, "doc", doc);
  const std::vector<Var> v5 = ReadAll(dir + "/v5.mat");
  const std::vector<Var> v73 = ReadAll(dir + "/v73.mat");
  ASSERT_EQ(v5.size(), 1u);
  ASSERT_EQ(v73.size(), 1u);
  ExpectSameTree(v5[0].get(), v73[0].get(), "doc");

  const matvar_t* s = v5[0].get();
  ASSERT_EQ(s->class_type, MAT_C_STRUCT);
  const matvar_t* a = Field(s, "A");
  ASSERT_EQ(a->class_type, MAT_C_DOUBLE);
  ASSERT_EQ(a->dims[0], 2u);
  ASSERT_EQ(a->dims[1], 2u);
  const double* ad = static_cast<const double*>(a->data);
  // Column-major: A(2,1) = 0.1 is the second element.
  EXPECT_EQ(ad[0], 1.5);
  EXPECT_EQ(ad[1], 0.1);
  EXPECT_EQ(ad[2], -2.25);
  EXPECT_EQ(ad[3], 1e-300);
  EXPECT_EQ(Field(s, "col")->dims[0], 2u);
  EXPECT_EQ(Field(s, "col")->dims[1], 1u);
  EXPECT_EQ(Field(s, "poles")->dims[0], 2u);  // a flat array is a column, as jsondecode does
  EXPECT_TRUE(std::isnan(static_cast<const double*>(Field(s, "nan_entry")->data)[1]));
  EXPECT_EQ(Numel(Field(s, "empty")), 0u);
  EXPECT_EQ(Numel(Field(s, "nothing")), 0u);
  EXPECT_TRUE(Field(s, "flag")->isLogical);
  EXPECT_EQ(static_cast<const uint8_t*>(Field(s, "off")->data)[0], 0);
  const matvar_t* name = Field(s, "name");
  ASSERT_EQ(name->class_type, MAT_C_CHAR);
  EXPECT_EQ(name->dims[1], 10u);  // UTF-16 code units: "plunge · N"
  EXPECT_EQ(static_cast<const uint16_t*>(name->data)[7], 0x00B7);
  EXPECT_EQ(Numel(Field(s, "blank")), 0u);
  EXPECT_EQ(static_cast<const double*>(Field(Field(s, "nested"), "k")->data)[0], 7.0);
  EXPECT_EQ(Field(Field(s, "nested"), "inner")->class_type, MAT_C_STRUCT);
  const matvar_t* list = Field(s, "list");
  ASSERT_EQ(list->class_type, MAT_C_CELL);
  EXPECT_EQ(list->dims[0], 3u);
  EXPECT_EQ(Mat_VarGetCell(const_cast<matvar_t*>(list), 0)->class_type, MAT_C_STRUCT);
  EXPECT_EQ(Mat_VarGetCell(const_cast<matvar_t*>(list), 2)->dims[0], 2u);
  EXPECT_EQ(static_cast<const double*>(Field(s, "big")->data)[0], 123456789012345678.0);
}

TEST(MatJson, InvalidKeyIsAnInputErrorNamingTheKeyAndWritesNothing) {
  const std::string dir = testing::MakeTempDir("matfile_badkey");
  const std::string path = dir + "/bad.mat";
  try {
    WriteJsonMat(path, MatVersion::kV5, "doc", Json::parse(R"({"ok": {"not-valid": 1}})"));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.mat: key 'ok.not-valid': not a MATLAB field name"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(Exists(path));
}

TEST(MatWriterNames, RefusesInvalidAndRepeatedNames) {
  const std::string dir = testing::MakeTempDir("matfile_names");
  MatWriter w(dir + "/n.mat", MatVersion::kV5);
  const std::vector<double> x = {1, 2};
  EXPECT_THROW(w.WriteColumn("1x", x.data(), x.size()), InputError);
  EXPECT_THROW(w.WriteColumn(std::string(64, 'a'), x.data(), x.size()), InputError);
  w.WriteColumn(std::string(63, 'a'), x.data(), x.size());
  w.WriteColumn("x", x.data(), x.size());
  EXPECT_THROW(w.WriteColumn("x", x.data(), x.size()), InputError);
  EXPECT_THROW(w.WriteTextStruct("meta", {{"a.b", "v"}}), InputError);
  EXPECT_THROW(w.WriteTextStruct("meta2", {{"a", "v"}, {"a", "w"}}), InputError);
  w.Commit();
  EXPECT_EQ(ReadAll(dir + "/n.mat").size(), 2u);
}

TEST(MatWriterNames, VersionParsingAndPathTest) {
  EXPECT_EQ(ParseMatVersion("5", "--mat-version"), MatVersion::kV5);
  EXPECT_EQ(ParseMatVersion("7.3", "--mat-version"), MatVersion::kV73);
  try {
    ParseMatVersion("7", "--mat-version");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--mat-version: expected 5 or 7.3 (MAT file version), got '7'");
  }
  EXPECT_TRUE(IsMatPath("run.MAT"));
  EXPECT_TRUE(IsMatPath("a/b.mat"));
  EXPECT_FALSE(IsMatPath("mat"));
  EXPECT_FALSE(IsMatPath("run.csv"));
}

TEST(MatWriterFailure, UncommittedWriterLeavesTheDestinationAsItWas) {
  const std::string dir = testing::MakeTempDir("matfile_abandon");
  const std::string path = dir + "/keep.mat";
  { std::ofstream(path) << "previous"; }
  {
    MatWriter w(path, MatVersion::kV73);
    const std::vector<double> x = {1, 2, 3};
    w.WriteColumn("x", x.data(), x.size());
  }  // destroyed without Commit()
  std::ifstream in(path);
  std::string content;
  std::getline(in, content);
  EXPECT_EQ(content, "previous");
}

TEST(MatCli, ExportRefusesOtherFormatsNamingTheKey) {
  const std::string dir = testing::MakeTempDir("matfile_export");
  testing::WriteTextFile(dir + "/s.json", R"({"format": "vsds.scenario/1"})");
  const auto r = testing::RunVsds({"export", dir + "/s.json", "--mat", dir + "/s.mat"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_EQ(r.err, "vsds: error: " + dir +
                       "/s.json: key 'format': expected vsds.model/1 or vsds.controller/1, got "
                       "'vsds.scenario/1'\n");
  EXPECT_FALSE(Exists(dir + "/s.mat"));
}

// The run log's MAT sink: every column of the one column table, across several append chunks, with
// the metadata and the trailer, and nothing at the destination before Close().
TEST(MatRunLog, LogWriterWritesEveryColumnInChunks) {
  const std::string dir = testing::MakeTempDir("matfile_runlog");
  const std::string path = dir + "/run.mat";
  const size_t n = 9000;  // over two chunks of 4096 records
  runtime::LogWriter w;
  w.Open(path, {{"format", "vsds.runlog/1"}, {"scenario", "case1"}});
  for (size_t k = 0; k < n; ++k) {
    runtime::LogRecord r;
    r.t_s = k * 1e-4;
    r.sequence = k;
    r.encoder_counts[1] = -static_cast<int64_t>(k);
    r.u_v[0] = std::sin(0.01 * k) / 3.0;
    r.wake_latency_ns = std::numeric_limits<double>::quiet_NaN();
    w.WaitForSpace(1);
    ASSERT_TRUE(w.Push(r));
  }
  EXPECT_FALSE(Exists(path));
  const runtime::LogWriterSummary s = w.Close({{"final_state", "SAFE"}});
  ASSERT_TRUE(s.closed_cleanly) << s.error;
  EXPECT_EQ(s.records_written, n);
  EXPECT_FALSE(Exists(path + ".partial"));
  const std::vector<Var> vars = ReadAll(path);
  const auto& columns = runtime::LogColumns();
  ASSERT_EQ(vars.size(), columns.size() + 2);  // + units, metadata
  for (const auto& v : vars) {
    const std::string name = v->name;
    if (name == "units" || name == "metadata") continue;
    ASSERT_EQ(v->dims[0], n) << name;
    const double* d = static_cast<const double*>(v->data);
    if (name == "u_plunge_v") {
      for (size_t k = 0; k < n; ++k) ASSERT_EQ(d[k], std::sin(0.01 * k) / 3.0) << k;
    } else if (name == "enc_pitch") {
      EXPECT_EQ(d[n - 1], -static_cast<double>(n - 1));
    } else if (name == "wake_latency_ns") {
      EXPECT_TRUE(std::isnan(d[0]));
    }
  }
  ingest::LogSelection sel;
  sel.input = "u_plunge_v";
  sel.output = "enc_pitch";
  sel.detrend = ingest::Detrend::kNone;
  const ingest::Log log = ingest::LoadLog(path, sel);  // what `vsds identify` reads
  EXPECT_EQ(log.metadata.at("scenario"), "case1");
  EXPECT_EQ(log.metadata.at("final_state"), "SAFE");
  EXPECT_EQ(log.num_samples(), static_cast<int>(n));
}

// `vsds chirp --out X.mat` then `vsds identify --log X.mat`: the CLI reads its own MAT logs, v5 and
// v7.3 give the same model to the last bit (they hold the same doubles), and the CSV of the same
// run (10 significant digits) a model within the rounding's reach.
TEST(MatCli, IdentifyRoundTripsTheChirpMatLogs) {
  const std::string dir = testing::MakeTempDir("matfile_cli");
  const std::vector<std::string> chirp = {"chirp",  "--rig",      "sim", "--dof",
                                          "plunge", "--duration", "1"};
  std::vector<Json> models;
  for (const std::string out : {"c.csv", "c5.mat", "c73.mat"}) {
    std::vector<std::string> args = chirp;
    args.insert(args.end(), {"--out", dir + "/" + out});
    if (out == "c73.mat") args.insert(args.end(), {"--mat-version", "7.3"});
    const auto r = testing::RunVsds(args);
    ASSERT_EQ(r.exit_status, 0) << r.err;
    const auto id = testing::RunVsds(
        {"identify", "--log", dir + "/" + out, "--order", "2", "--out", dir + "/" + out + ".json"});
    ASSERT_EQ(id.exit_status, 0) << id.err;
    models.push_back(ReadJsonFile(dir + "/" + out + ".json"));
  }
  EXPECT_EQ(models[1]["identification"]["data"]["estimation"][0]["format"], "mat-v5");
  EXPECT_EQ(models[2]["identification"]["data"]["estimation"][0]["format"], "mat-v7.3");
  for (const char* m : {"A", "B", "C", "D"}) {
    EXPECT_EQ(models[1][m], models[2][m]) << m;
    const Eigen::MatrixXd csv = MatrixFromJson(models[0][m], m);
    const Eigen::MatrixXd mat = MatrixFromJson(models[1][m], m);
    // 10 significant digits in the CSV perturb the data by ~1e-10 relative; the fitted matrices
    // move by far less than 1e-6 relative (the fit is well conditioned at 94 % fit).
    EXPECT_LE((csv - mat).norm(), 1e-6 * (1.0 + mat.norm())) << m;
  }
}

}  // namespace
}  // namespace vsds::matfile
