// The CLI contract of interfaces.md: --help everywhere, --version, exit status 2 for bad usage.
#include <gtest/gtest.h>

#include "testing/cli_runner.h"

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

}  // namespace
}  // namespace vsds
