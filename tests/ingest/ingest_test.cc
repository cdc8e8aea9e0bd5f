// Log ingestion: every format of interfaces.md "Logs", every defect with its message (file and
// line or signal), and the preprocessing. The .mat fixtures are written with libmatio itself.
#include <gtest/gtest.h>
#include <matio.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "common/error.h"
#include "common/log_metadata.h"
#include "ingest/log.h"
#include "ingest/mat_fixtures.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::ingest {
namespace {

using testing::WriteTextFile;

std::string Csv(int n, double ts = 1e-3) {
  std::string s = "# rate_hz: 1000\n# rig: sim\nt,u,y,h_m\n";
  for (int k = 0; k < n; ++k) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%.9f,%.6f,%.6f,%d\n", k * ts, std::sin(0.1 * k) + 1.0,
                  2.0 * std::cos(0.1 * k) + 3.0, k);
    s += buf;
  }
  return s;
}

// Asserts LoadLog throws InputError whose message contains every `parts`.
void ExpectInputError(const std::string& path, const LogSelection& sel,
                      const std::vector<std::string>& parts) {
  try {
    LoadLog(path, sel);
    ADD_FAILURE() << "no error for " << path;
  } catch (const InputError& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(IngestCsv, ReadsColumnsByNameWithMetadata) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string path = dir + "/log.csv";
  WriteTextFile(path, Csv(100));
  LogSelection sel;
  sel.detrend = Detrend::kNone;
  const Log log = LoadLog(path, sel);
  EXPECT_EQ(log.num_samples(), 100);
  EXPECT_NEAR(log.sample_time_s, 1e-3, 1e-12);
  EXPECT_EQ(log.metadata.at("rate_hz"), "1000");
  EXPECT_NEAR(log.u[10], std::sin(1.0) + 1.0, 1e-6);
  EXPECT_NEAR(log.y[10], 2.0 * std::cos(1.0) + 3.0, 1e-6);
  EXPECT_LT(log.worst_sampling_deviation, 1e-4);
  // Mean detrend (the default) removes the offsets and records them.
  const Log d = LoadLog(path, LogSelection());
  EXPECT_NEAR(d.u.mean(), 0.0, 1e-12);
  EXPECT_NEAR(d.input_offset, log.u.mean(), 1e-12);
  // Another column as output, by name.
  sel.output = "h_m";
  EXPECT_NEAR(LoadLog(path, sel).y[7], 7.0, 1e-12);
}

TEST(IngestCsv, DefectsNameFileAndLine) {
  const std::string dir = testing::MakeTempDir("ingest");
  const LogSelection sel;
  auto with_line = [&](int data_row, const std::string& replacement) {
    std::string text = Csv(50);
    // Header is line 3; data row k is line 4 + k.
    size_t pos = 0;
    for (int i = 0; i < 3 + data_row; ++i) pos = text.find('\n', pos) + 1;
    const size_t end = text.find('\n', pos);
    text.replace(pos, end - pos, replacement);
    const std::string path =
        dir + "/bad" + std::to_string(data_row) + std::to_string(replacement.size()) + ".csv";
    WriteTextFile(path, text);
    return path;
  };
  ExpectInputError(with_line(5, "0.005,nan,1,5"), sel, {":9:", "column 'u'", "NaN"});
  ExpectInputError(with_line(6, "0.006,1,inf,6"), sel, {":10:", "column 'y'", "Inf"});
  ExpectInputError(with_line(7, "0.007,abc,1,7"), sel,
                   {":11:", "column 'u'", "non-numeric cell 'abc'"});
  ExpectInputError(with_line(8, "0.008,1,2"), sel,
                   {":12:", "ragged row", "expected 4 fields", "got 3"});
  ExpectInputError(with_line(9, "0.002,1,2,9"), sel, {":13:", "not increasing"});
  ExpectInputError(with_line(10, "0.0104,1,2,10"), sel, {":14:", "non-uniform sampling"});
  LogSelection unknown;
  unknown.output = "force";
  const std::string good = dir + "/good.csv";
  WriteTextFile(good, Csv(50));
  ExpectInputError(good, unknown, {"good.csv:3:", "unknown output column 'force'", "t, u, y, h_m"});
  const std::string shortf = dir + "/short.csv";
  WriteTextFile(shortf, Csv(5));
  ExpectInputError(shortf, LogSelection(), {"short.csv", "too short", "5 samples"});
  ExpectInputError(dir + "/missing.csv", LogSelection(), {"missing.csv", "cannot open"});
  // --sample-time that contradicts the time column.
  LogSelection wrong_ts;
  wrong_ts.sample_time_s = 2e-3;
  ExpectInputError(good, wrong_ts, {"good.csv", "disagrees with the time column"});
}

// A run log's trailer (metadata after the rows: the final state, one line per live change) comes
// back in order with its repeated keys, and optional columns are loaded only when present.
TEST(IngestColumns, TrailerInOrderAndOptionalColumns) {
  const std::string dir = testing::MakeTempDir("ingest_columns");
  const std::string path = dir + "/log.csv";
  WriteTextFile(path, Csv(40) + "# final_state: SAFE\n# live_change: {\"id\": 1}\n" +
                          "# live_change: {\"id\": 2}\n");
  const LogTable t = LoadLogColumns(path, {"u"}, LogSelection(), {"h_m", "step_ns"});
  ASSERT_EQ(t.trailer.size(), 3u);
  EXPECT_EQ(t.trailer[0], std::make_pair(std::string("final_state"), std::string("SAFE")));
  EXPECT_EQ(t.trailer[2].second, "{\"id\": 2}");
  EXPECT_EQ(t.metadata.count("final_state"), 0u);  // the header's metadata only
  EXPECT_TRUE(t.has("h_m"));
  EXPECT_EQ(t.at("h_m").size(), 40u);
  EXPECT_FALSE(t.has("step_ns"));
}

// LoadLogColumns: the named columns in one pass, the same values LoadLog gives pair by pair, NaN
// cells kept (a run log's truth on a real rig), and LoadLog's defects with their file and line.
TEST(IngestColumns, ReadsNamedColumnsInOnePassWithLoadLogsChecks) {
  const std::string dir = testing::MakeTempDir("ingest_columns");
  const std::string path = dir + "/log.csv";
  WriteTextFile(path, Csv(100));
  const LogTable t = LoadLogColumns(path, {"y", "h_m", "u"});
  LogSelection sel;
  sel.detrend = Detrend::kNone;
  const Log pair = LoadLog(path, sel);
  ASSERT_EQ(t.at("u").size(), 100u);
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(t.at("u")[k], pair.u[k]);
    EXPECT_EQ(t.at("y")[k], pair.y[k]);
    EXPECT_EQ(t.at("h_m")[k], double(k));
  }
  EXPECT_EQ(t.sample_time_s, pair.sample_time_s);
  EXPECT_EQ(t.metadata.at("rig"), "sim");
  EXPECT_EQ(t.format, "csv");
  EXPECT_THROW(t.at("t"), InputError);  // not asked for
  // A NaN cell is a value here (LoadLog refuses it in its input and output).
  std::string text = Csv(50);
  const size_t row = text.find("\n", text.find("t,u,y,h_m")) + 1;
  text.replace(row, text.find('\n', row) - row, "0.000000000,nan,1,0");
  WriteTextFile(dir + "/nan.csv", text);
  EXPECT_TRUE(std::isnan(LoadLogColumns(dir + "/nan.csv", {"u"}).at("u")[0]));
  auto expect_error = [](const std::string& p, const std::vector<std::string>& names,
                         const std::vector<std::string>& parts) {
    try {
      LoadLogColumns(p, names);
      ADD_FAILURE() << "no error for " << p;
    } catch (const InputError& e) {
      for (const auto& part : parts)
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(path, {"u", "force"}, {"log.csv:3:", "unknown log column 'force'", "t, u, y, h_m"});
  text = Csv(50);
  text += "0.050,1,2\n";
  WriteTextFile(dir + "/ragged.csv", text);
  expect_error(dir + "/ragged.csv", {"u"}, {"ragged.csv:54:", "expected 4 fields", "got 3"});
  text = Csv(50);
  text += "0.0504,1,2,50\n";
  WriteTextFile(dir + "/jitter.csv", text);
  expect_error(dir + "/jitter.csv", {"u"}, {"jitter.csv:", "non-uniform sampling"});
  expect_error(path, {}, {"no columns"});
}

TEST(IngestText, HeaderlessByIndexNeedsSampleTime) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string path = dir + "/data.dat";
  std::string text;
  for (int k = 0; k < 40; ++k)
    text += "  " + std::to_string(k) + "   " + std::to_string(2 * k) + "  " +
            std::to_string(3 * k) + "\n";
  WriteTextFile(path, text);
  ExpectInputError(path, LogSelection(), {"data.dat", "no time column", "--sample-time"});
  LogSelection sel;
  sel.sample_time_s = 0.5;
  sel.detrend = Detrend::kNone;
  Log log = LoadLog(path, sel);  // defaults u, y = columns 1, 2
  EXPECT_EQ(log.num_samples(), 40);
  EXPECT_DOUBLE_EQ(log.y[3], 6.0);
  sel.input = "3";
  sel.output = "1";
  log = LoadLog(path, sel);
  EXPECT_DOUBLE_EQ(log.u[3], 9.0);
  sel.output = "4";
  ExpectInputError(path, sel, {"data.dat:1:", "output column 4 does not exist", "3 columns"});
  sel.output = "force";
  ExpectInputError(path, sel, {"data.dat", "1-based index", "'force'"});
  WriteTextFile(path, text + "1 2\n");
  sel.output = "2";
  ExpectInputError(path, sel, {"data.dat:41:", "ragged row"});
  WriteTextFile(path, text + "1 x 2\n");
  ExpectInputError(path, sel, {"data.dat:41:", "non-numeric cell 'x'"});
}

// Number syntax: the fast parser (std::from_chars) and its strtod fallback accept exactly what
// strtod accepts, with strtod's values (both correctly rounded), tabs and CRLF included.
TEST(IngestText, NumberSyntaxIsStrtods) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string path = dir + "/numbers.csv";
  const std::vector<std::string> cells = {"0.1",    "+1.5",    "-2.5e-3", "0x1p-2",
                                          "1e-400", "+4e-320", "4e-320",  "  7.25\t",
                                          "1E+2",   ".5",      "3."};
  std::string text = "t,u,y\r\n";
  for (size_t k = 0; k < 22; ++k) {
    text += std::to_string(k) + "," + cells[k % cells.size()] + ",1\r\n";
  }
  WriteTextFile(path, text);
  LogSelection sel;
  sel.detrend = Detrend::kNone;
  const Log log = LoadLog(path, sel);
  ASSERT_EQ(log.num_samples(), 22);
  for (size_t k = 0; k < 22; ++k) {
    const std::string c = cells[k % cells.size()];
    const size_t b = c.find_first_not_of(" \t"), e = c.find_last_not_of(" \t");
    const double expected = std::strtod(c.substr(b, e - b + 1).c_str(), nullptr);
    EXPECT_EQ(log.u[k], expected) << "cell '" << c << "'";
  }
  // Overflow parses as Inf and is refused as such, with its line.
  WriteTextFile(path, "t,u,y\n0,1,1\n1,1e400,1\n" + std::string("2,1,1\n") + "3,1,1\n");
  sel.min_samples = 2;
  ExpectInputError(path, sel, {"numbers.csv:3:", "Inf value"});
  // Not numbers: a trailing unit, two signs, an empty cell.
  for (const std::string bad : {"1.5V", "+-1", ""}) {
    WriteTextFile(path, "t,u,y\n0,1,1\n1," + bad + ",1\n");
    ExpectInputError(path, sel, {"numbers.csv:3:", "non-numeric cell '" + bad + "'"});
  }
}

TEST(IngestPreprocess, LinearDetrendWindowAndDecimation) {
  const int n = 4000;
  const double ts = 1e-3;
  Eigen::VectorXd u(n), y(n);
  for (int k = 0; k < n; ++k) {
    const double t = k * ts;
    u[k] = 2.0 + 0.5 * t;                                              // a pure trend
    y[k] = std::sin(2 * M_PI * 5 * t) + std::sin(2 * M_PI * 200 * t);  // 200 Hz: above new Nyquist
  }
  LogSelection sel;
  sel.detrend = Detrend::kLinear;
  Log log = MakeLog("mem", u, y, ts, sel);
  EXPECT_NEAR(log.input_slope, 0.5, 1e-12);
  EXPECT_NEAR(log.input_offset, 2.0, 1e-12);
  EXPECT_LT(log.u.cwiseAbs().maxCoeff(), 1e-12);
  sel.detrend = Detrend::kNone;
  sel.window_start_s = 1.0;
  sel.window_end_s = 2.0;
  log = MakeLog("mem", u, y, ts, sel);
  EXPECT_EQ(log.num_samples(), 1001);
  EXPECT_NEAR(log.start_time_s, 1.0, 1e-12);
  // Decimation by 10 (new Nyquist 50 Hz): the 5 Hz sine passes unchanged (zero phase), the 200
  // Hz one is removed by the anti-aliasing filter (~70 dB stop band).
  LogSelection dec;
  dec.detrend = Detrend::kNone;
  dec.decimation = 10;
  log = MakeLog("mem", u, y, ts, dec);
  EXPECT_EQ(log.num_samples(), 400);
  EXPECT_NEAR(log.sample_time_s, 1e-2, 1e-15);
  double worst = 0;
  for (int j = 40; j < 360; ++j) {  // away from the ends
    worst = std::max(worst, std::abs(log.y[j] - std::sin(2 * M_PI * 5 * j * 1e-2)));
  }
  EXPECT_LT(worst, 2e-3);
}

// ---- MATLAB files, written with libmatio ----

TEST(IngestMat, FlatAndDspaceLayoutsInV5AndV73) {
  const std::string dir = testing::MakeTempDir("ingest");
  const MatFixture f;
  LogSelection sel;
  sel.detrend = Detrend::kNone;
  for (auto [version, tag] : {std::pair<mat_ft, const char*>{MAT_FT_MAT5, "v5"},
                              std::pair<mat_ft, const char*>{MAT_FT_MAT73, "v7.3"}}) {
    SCOPED_TRACE(tag);
    const Log flat = LoadLog(WriteFlatMat(dir + "/flat_" + tag + ".mat", version, f), sel);
    EXPECT_EQ(flat.format, std::string("mat-") + tag);
    EXPECT_EQ(flat.num_samples(), 200);
    EXPECT_NEAR(flat.sample_time_s, 1e-4, 1e-12);
    EXPECT_NEAR(flat.start_time_s, 0.5, 1e-12);
    EXPECT_DOUBLE_EQ(flat.y[17], f.y[17]);
    LogSelection ds = sel;
    ds.output = "F";  // matched against the last component of the dSPACE signal path
    const Log d = LoadLog(WriteDspaceMat(dir + "/dspace_" + tag + ".mat", version, f), ds);
    EXPECT_NE(d.format.find("dSPACE"), std::string::npos) << d.format;
    EXPECT_DOUBLE_EQ(d.u[33], f.u[33]);
    EXPECT_DOUBLE_EQ(d.y[33], f.y[33]);
    ds.output = "force";
    ExpectInputError(dir + "/dspace_" + tag + ".mat", ds,
                     {"dspace_", "struct 'chirp_run'", "unknown signal 'force'", "Sensors/F"});
    LogSelection bad = sel;
    bad.output = "z";
    ExpectInputError(dir + "/flat_" + tag + ".mat", bad,
                     {"flat_", "unknown signal 'z'", "t, u, y"});
  }
}

TEST(IngestMat, DefectsNameTheSignal) {
  const std::string dir = testing::MakeTempDir("ingest");
  MatFixture f;
  f.y[42] = std::nan("");
  ExpectInputError(WriteFlatMat(dir + "/nan.mat", MAT_FT_MAT5, f), LogSelection(),
                   {"nan.mat", "signal 'y' sample 43", "NaN"});
  MatFixture g;
  g.t[100] = g.t[99];
  ExpectInputError(WriteFlatMat(dir + "/time.mat", MAT_FT_MAT5, g), LogSelection(),
                   {"time.mat", "signal 't' sample 101", "not increasing"});
  MatFixture h;
  mat_t* mat = Mat_CreateVer((dir + "/ragged.mat").c_str(), nullptr, MAT_FT_MAT5);
  WriteVector(mat, "u", h.u);
  WriteVector(mat, "y", h.y.head(150));
  Mat_Close(mat);
  ExpectInputError(dir + "/ragged.mat", LogSelection(),
                   {"ragged.mat", "'y' has 150 samples", "'u' has 200"});
  WriteTextFile(dir + "/garbage.mat", "this is not a mat file");
  ExpectInputError(dir + "/garbage.mat", LogSelection(),
                   {"garbage.mat", "cannot open as a MATLAB"});
}

// ---- Issue 19: hostile and damaged inputs ----

std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Loads `path`; a damaged file may load (a byte in the data changed a sample) or be refused with
// an InputError naming the file, and nothing else (no crash, no other exception type).
void ExpectLoadsOrInputError(const std::string& path, const LogSelection& sel,
                             const std::string& what) {
  try {
    LoadLog(path, sel);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << what << ": " << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << what << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": not an InputError: " << e.what();
  }
}

// The reproducer was one byte-mutated dSPACE-layout v5 file (SIGSEGV on a null field-name
// pointer). Every single-byte change of such a file, to 0xFF and with its top bit flipped, and
// every seventh truncation, is either read or refused with an InputError: a deterministic sweep
// over the whole file.
TEST(IngestMat, EveryByteMutationOfADspaceFileIsSafe) {
  const std::string dir = testing::MakeTempDir("ingest");
  const MatFixture f(20);
  const std::string original = ReadBytes(WriteDspaceMat(dir + "/ds.mat", MAT_FT_MAT5, f));
  ASSERT_GT(original.size(), 128u);
  LogSelection sel;
  sel.output = "F";
  sel.min_samples = 2;
  const std::string path = dir + "/mutant.mat";
  for (size_t i = 128; i < original.size(); ++i) {  // bytes 0..127 are the text header
    for (int v : {0xFF, (static_cast<unsigned char>(original[i]) ^ 0x80)}) {
      std::string m = original;
      m[i] = static_cast<char>(v);
      WriteBytes(path, m);
      ExpectLoadsOrInputError(path, sel, "byte " + std::to_string(i) + " = " + std::to_string(v));
    }
  }
  for (size_t n = 0; n < original.size(); n += 7) {
    WriteBytes(path, original.substr(0, n));
    ExpectLoadsOrInputError(path, sel, "truncated to " + std::to_string(n));
  }
}

// HDF5 printed its multi-line error stack on a damaged v7.3 file; now only the one-line error.
TEST(IngestMat, DamagedV73FileGivesOneLineAndNoHdf5Stack) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string good = WriteFlatMat(dir + "/v73.mat", MAT_FT_MAT73, MatFixture());
  std::string bytes = ReadBytes(good);
  ASSERT_GT(bytes.size(), 1024u);
  bytes.resize(bytes.size() / 2);
  WriteBytes(dir + "/half.mat", bytes);
  ::testing::internal::CaptureStderr();
  ExpectLoadsOrInputError(dir + "/half.mat", LogSelection(), "half a v7.3 file");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "") << "diagnostics printed by a library";
}

// Issue 19: libhdf5 loops for minutes inside H5HG_read on this corrupt v7.3 file (found by
// fuzz_mat_log; it is in that target's corpus). The read now ends at its deadline with a one-line
// InputError naming the file; healthy v7.3 files go through the same isolated reader
// (FlatAndDspaceLayoutsInV5AndV73 above).
TEST(IngestMat, AV73FileOnWhichLibhdf5LoopsEndsAtTheDeadline) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string path = dir + "/loop.mat";
  WriteBytes(path, ReadBytes(testing::SourceDir() +
                             "/tests/fuzz/corpus/fuzz_mat_log/hdf5_loop_on_corrupt_v73"));
  LogSelection sel;
  sel.mat73_time_limit_s = 1;
  try {
    LoadLog(path, sel);
    ADD_FAILURE() << "loaded";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg, path +
                       ": the MATLAB v7.3 (HDF5) reader did not finish within 1 s on this file: it "
                       "is damaged or not a MAT file");
  }
  sel.mat73_time_limit_s = -1;
  ExpectInputError(path, sel, {"read deadline"});
}

TEST(IngestCsv, Utf8ByteOrderMarkIsStripped) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string csv = Csv(40);
  WriteTextFile(dir + "/bom.csv", "\xEF\xBB\xBF" + csv.substr(csv.find("t,u,y")));
  const Log log = LoadLog(dir + "/bom.csv", LogSelection());
  EXPECT_EQ(log.num_samples(), 40);
  WriteTextFile(dir + "/bom_meta.csv", "\xEF\xBB\xBF" + Csv(40));
  EXPECT_EQ(LoadLog(dir + "/bom_meta.csv", LogSelection()).metadata.at("rate_hz"), "1000");
}

TEST(IngestCsv, DuplicateColumnsAreReported) {
  const std::string dir = testing::MakeTempDir("ingest");
  std::string text = Csv(40);
  text.replace(text.find("t,u,y,h_m"), 9, "t,u,y,u");
  WriteTextFile(dir + "/dup.csv", text);
  ExpectInputError(dir + "/dup.csv", LogSelection(),
                   {"dup.csv:3: duplicate column 'u' (columns 2 and 4)"});
}

TEST(IngestCsv, DirectoryOrFifoAsLogIsAClearError) {
  const std::string dir = testing::MakeTempDir("ingest");
  ExpectInputError(dir, LogSelection(), {dir + ": is a directory, expected a log file"});
  ::mkdir((dir + "/d.csv").c_str(), 0755);
  ExpectInputError(dir + "/d.csv", LogSelection(), {"d.csv: is a directory"});
  ::mkdir((dir + "/d.mat").c_str(), 0755);
  ExpectInputError(dir + "/d.mat", LogSelection(), {"d.mat: is a directory"});
  ASSERT_EQ(::mkfifo((dir + "/f.csv").c_str(), 0644), 0);
  ExpectInputError(dir + "/f.csv", LogSelection(), {"f.csv: is a FIFO"});  // and does not block
}

// A metadata value with a newline and a fake header, written through FormatMetadataLine, reads
// back as the same value and the log stays readable.
TEST(IngestCsv, EscapedMetadataRoundTripsAndCannotInject) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string evil = "case1\nt,u,y\n1,2,3\n# rate_hz: 1";
  std::string text = Csv(40);
  text.insert(0, FormatMetadataLine("scenario", evil));
  WriteTextFile(dir + "/meta.csv", text);
  const Log log = LoadLog(dir + "/meta.csv", LogSelection());
  EXPECT_EQ(log.num_samples(), 40);
  EXPECT_EQ(log.metadata.at("scenario"), evil);
  EXPECT_EQ(log.metadata.at("rate_hz"), "1000");
}

TEST(IngestCsv, MalformedMetadataIsRefusedWithLine) {
  const std::string dir = testing::MakeTempDir("ingest");
  WriteTextFile(dir + "/esc.csv", "# rig: sim\n# config: C:\\x\n" + Csv(40));
  ExpectInputError(dir + "/esc.csv", LogSelection(),
                   {"esc.csv:2: metadata 'config': malformed value"});
  WriteTextFile(dir + "/twice.csv", "# rig: udp\n" + Csv(40));
  ExpectInputError(dir + "/twice.csv", LogSelection(),
                   {"twice.csv:3: metadata 'rig' given twice (first at line 1)"});
  WriteTextFile(dir + "/ctl.csv", std::string("# rig: s\x1bim\n") + Csv(40).substr(25));
  ExpectInputError(dir + "/ctl.csv", LogSelection(), {"ctl.csv:1: metadata 'rig'"});
  // Free-form comments (no key before a colon) stay comments.
  WriteTextFile(dir + "/comment.csv", "# vsds chirp log\n# a note: C:\\x\n" + Csv(40));
  EXPECT_EQ(LoadLog(dir + "/comment.csv", LogSelection()).num_samples(), 40);
}

// ---- The CLI: bad input → exit 2 with the one-line reason ----

TEST(IngestCli, BadLogsExitTwoWithFileAndLine) {
  const std::string dir = testing::MakeTempDir("ingest");
  const std::string out = dir + "/m.json";
  std::string text = Csv(60);
  {
    const size_t a = text.find("0.010000000,") + 12, b = text.find(',', a);
    text.replace(a, b - a, "oops");  // the u cell of data row 10 (line 14)
  }
  WriteTextFile(dir + "/bad.csv", text);
  auto r = testing::RunVsds({"identify", "--log", dir + "/bad.csv", "--out", out});
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("bad.csv:14: column 'u': non-numeric cell"), std::string::npos) << r.err;
  WriteTextFile(dir + "/good.csv", Csv(60));
  r = testing::RunVsds({"identify", "--log", dir + "/good.csv", "--output", "F", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("good.csv:3: unknown output column 'F'"), std::string::npos) << r.err;
  r = testing::RunVsds({"identify", "--log", dir + "/good.csv", "--order", "x", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--order"), std::string::npos) << r.err;
  r = testing::RunVsds(
      {"identify", "--log", dir + "/good.csv", "--time-domain", "z", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--time-domain"), std::string::npos) << r.err;
  r = testing::RunVsds({"identify", "--log", dir + "/none.csv", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("none.csv: cannot open"), std::string::npos) << r.err;
  r = testing::RunVsds({"identify", "--out", out});
  EXPECT_EQ(r.exit_status, 2);  // --log is required
  EXPECT_FALSE(std::ifstream(out).good()) << "nothing may be written on bad input";
}

}  // namespace
}  // namespace vsds::ingest
