// The CLI contract of interfaces.md: --help everywhere, --version, exit status 2 for bad usage.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/json_io.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

using testing::RunVsds;

const char* const kPlanned[] = {"identify", "riccati", "synthesize", "meso",      "flutter",
                                "chirp",    "run",     "demo",       "rig-server"};

TEST(Cli, HelpListsEveryPlannedSubcommand) {
  const auto r = RunVsds({"--help"});
  EXPECT_EQ(r.exit_status, 0);
  for (const char* c : kPlanned) EXPECT_NE(r.out.find(c), std::string::npos) << c;
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* c : kPlanned) {
    const auto r = RunVsds({c, "--help"});
    EXPECT_EQ(r.exit_status, 0) << c << ": " << r.err;
    EXPECT_NE(r.out.find(c), std::string::npos) << c << ": " << r.out;
  }
}

TEST(Cli, VersionPrintsVersion) {
  const auto r = RunVsds({"--version"});
  EXPECT_EQ(r.exit_status, 0);
  EXPECT_NE(r.out.find("vsds 0."), std::string::npos) << r.out;
}

TEST(Cli, BadUsageIsExitTwo) {
  EXPECT_EQ(RunVsds({}).exit_status, 2);
  EXPECT_EQ(RunVsds({"no-such-command"}).exit_status, 2);
  EXPECT_EQ(RunVsds({"--no-such-flag"}).exit_status, 2);
}

// ---- Issue 19: hostile input reaches the user as exit 2 and one line naming the file ----

std::string DataFile(const std::string& rel) { return testing::SourceDir() + "/data/" + rel; }

std::string ReplaceFirst(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

void ExpectOneLineInputError(const testing::CliResult& r, const std::string& fragment) {
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
  EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
}

// The table's rows without a test of their own until now: a negative seed (CLI11 read "-1" into
// the unsigned seed as 2^64 - 1 and ran) and `nan` or an absurd rate for --rate-hz: each exits
// with status 2, naming the flag.
TEST(CliHostileInput, NegativeSeedsNanAndAbsurdRatesAreRefusedByFlag) {
  const std::string dir = testing::MakeTempDir("cli_flags");
  for (const char* cmd : {"chirp", "run", "sweep", "demo", "rig-server"}) {
    const auto r = RunVsds({cmd, "--seed", "-1"});
    EXPECT_EQ(r.exit_status, 2) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("--seed"), std::string::npos) << cmd << ": " << r.err;
  }
  const auto m = RunVsds({"meso", "tune", "--seed", "-1"});
  EXPECT_EQ(m.exit_status, 2) << m.err;
  EXPECT_NE(m.err.find("--seed"), std::string::npos) << m.err;
  // A mode name is checked by its enum's table (common/enum_names.h), naming the choices.
  const auto g = RunVsds({"meso", "tune", "--global-algorithm", "foo", "--out", "/dev/null"});
  EXPECT_EQ(g.exit_status, 2) << g.err;
  EXPECT_NE(g.err.find("--global-algorithm: expected crs2 or direct, got 'foo'"), std::string::npos)
      << g.err;
  for (const char* rate : {"nan", "1e9", "-10"}) {
    const auto r =
        RunVsds({"chirp", "--dof", "plunge", "--rate-hz", rate, "--out", dir + "/c.csv"});
    EXPECT_EQ(r.exit_status, 2) << rate << ": " << r.err;
    EXPECT_NE(r.err.find("rate"), std::string::npos) << rate << ": " << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/c.csv"));
  // The README's rig table once showed `vsds chirp --rig udp://`: a chirp over the link is refused
  // with the way to do it instead (the row "README step 1 shows vsds chirp --rig udp://").
  const auto u = RunVsds({"chirp", "--dof", "plunge", "--rig", "udp://127.0.0.1:9", "--out",
                          dir + "/u.csv", "--duration", "1"});
  EXPECT_EQ(u.exit_status, 2) << u.err;
  EXPECT_NE(u.err.find("run the chirp on the rig server's machine"), std::string::npos) << u.err;
}

// The table's SIGPIPE row: a reader that quit (`vsds flutter ... | head -1` once head exits) or a
// full disk behind the standard output is exit status 1 with one line naming the standard output,
// neither a silent exit 0 with the report lost nor a death by SIGPIPE.
TEST(CliHostileInput, AnUnwritableStandardOutputIsAnErrorNamingIt) {
  const std::vector<std::string> flutter = {"flutter", "--scenario",
                                            DataFile("scenarios/case1.json")};
  const auto captured = RunVsds(flutter);
  ASSERT_EQ(captured.exit_status, 0) << captured.err;
  ASSERT_FALSE(captured.out.empty());  // the command prints, so the cases below write to stdout
  const auto piped = RunVsds(flutter, testing::StandardOutput::kClosedPipe);
  EXPECT_EQ(piped.exit_status, 1) << piped.err;
  EXPECT_EQ(piped.err, "vsds: error: cannot write the standard output: Broken pipe\n");
  const auto full = RunVsds(flutter, testing::StandardOutput::kFullDevice);
  EXPECT_EQ(full.exit_status, 1) << full.err;
  EXPECT_EQ(full.err, "vsds: error: cannot write the standard output: No space left on device\n");
  // A command that already failed keeps its own status and message.
  const auto failed =
      RunVsds({"flutter", "--scenario", "/nonexistent.json"}, testing::StandardOutput::kClosedPipe);
  EXPECT_EQ(failed.exit_status, 2) << failed.err;
  EXPECT_NE(failed.err.find("/nonexistent.json"), std::string::npos) << failed.err;
}

TEST(CliHostileInput, NumberOverflowInAScenarioNamesFileLineAndKey) {
  const std::string dir = testing::MakeTempDir("cli_hostile");
  const std::string scenario = testing::ReadTextFile(DataFile("scenarios/case1.json"));
  const std::string path = dir + "/overflow.json";
  testing::WriteTextFile(path, ReplaceFirst(scenario, "14.8", "1e400"));
  ExpectOneLineInputError(testing::RunVsds({"flutter", "--scenario", path}),
                          "key 'airspeed_mps': number '1e400' is outside the range");
}

TEST(CliHostileInput, DeepNestingIsRefusedNotACrash) {
  const std::string dir = testing::MakeTempDir("cli_hostile");
  const std::string path = dir + "/deep.json";
  testing::WriteTextFile(path, "{\"format\": \"vsds.controller/1\", \"dofs\": " +
                                   std::string(100000, '[') + std::string(100000, ']') + "}");
  ExpectOneLineInputError(
      testing::RunVsds({"run", "--config", path, "--scenario", DataFile("scenarios/case1.json")}),
      path + ": nesting deeper than 64 levels at key 'dofs[0]");
}

TEST(CliHostileInput, DuplicateKeysAndLooseVersionsAreRefused) {
  const std::string dir = testing::MakeTempDir("cli_hostile");
  const std::string scenario = testing::ReadTextFile(DataFile("scenarios/case1.json"));
  testing::WriteTextFile(dir + "/dup.json", ReplaceFirst(scenario, "\"airspeed_mps\"",
                                                         "\"name\": \"x\", \"airspeed_mps\""));
  ExpectOneLineInputError(testing::RunVsds({"flutter", "--scenario", dir + "/dup.json"}),
                          "key 'name' appears twice");
  testing::WriteTextFile(dir + "/ver.json",
                         ReplaceFirst(scenario, "vsds.scenario/1", "vsds.scenario/ 1"));
  ExpectOneLineInputError(testing::RunVsds({"flutter", "--scenario", dir + "/ver.json"}),
                          "key 'format': unsupported version");
}

TEST(CliHostileInput, DirectoryAsLogAndDeviceAsOutput) {
  const std::string dir = testing::MakeTempDir("cli_hostile");
  ExpectOneLineInputError(testing::RunVsds({"identify", "--log", dir, "--out", dir + "/m.json"}),
                          dir + ": is a directory, expected a log file");
  ExpectOneLineInputError(
      testing::RunVsds(
          {"synthesize", "--design", DataFile("designs/default.json"), "--out", "/dev/null"}),
      "/dev/null: is a character device, expected a regular file");
}

TEST(CliHostileInput, NonUtf8InAMessageIsEscaped) {
  const std::string dir = testing::MakeTempDir("cli_hostile");
  const auto r =
      testing::RunVsds({"identify", "--log", dir + "/n\xff\x1b[2Jo.csv", "--out", dir + "/m.json"});
  ExpectOneLineInputError(r, "n\\xFF\\x1B[2Jo.csv: cannot open log file");
}

// The workflow is reproducible to the hash: identifying the same chirp record twice and
// synthesizing from each model gives the same model hash and the same controller content hash.
// Before, the model files carried the identification's wall-clock timings inside the hashed
// content, so every run of the same workflow gave a new controller hash.
TEST(Workflow, TheSameRecordsGiveTheSameModelAndControllerHashes) {
  const std::string dir = testing::MakeTempDir("reproducible");
  const std::string logs = testing::SourceDir() + "/data/logs/";
  const std::string model = dir + "/pitch.json", design_path = dir + "/design.json";
  Json design = ReadJsonFile(testing::SourceDir() + "/data/designs/default.json");
  design["dofs"]["pitch"]["model"] = model;
  design["dofs"]["plunge"]["model"] = testing::SourceDir() + "/data/models/plunge.json";
  WriteJsonFileAtomically(design_path, design);
  std::string hashes[2], models[2], timings[2];
  for (int i = 0; i < 2; ++i) {  // the same paths both times: a path is part of the content
    const auto id = RunVsds({"identify", "--log", logs + "pitch_chirp_est.csv", "--validate",
                             logs + "pitch_chirp_val.csv", "--name", "pitch", "--out", model});
    ASSERT_EQ(id.exit_status, 0) << id.err;
    timings[i] = ReadJsonFile(model)["identification"]["seconds"].dump();
    const std::string config = dir + "/c" + std::to_string(i) + ".json";
    const auto sy = RunVsds({"synthesize", "--design", design_path, "--out", config});
    ASSERT_EQ(sy.exit_status, 0) << sy.err;
    const Json c = ReadJsonFile(config);
    hashes[i] = c["content_hash"];
    models[i] = c["dofs"]["pitch"]["model"]["hash"];
  }
  EXPECT_NE(timings[0], timings[1]);  // the files do differ, in their diagnostics
  EXPECT_EQ(models[0], models[1]);
  EXPECT_EQ(hashes[0], hashes[1]);
}

}  // namespace
}  // namespace vsds
