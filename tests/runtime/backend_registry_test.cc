// The backend registry with a fake backend (the toy rig of doubles.h): no simulator is linked.
#include "runtime/backend_registry.h"

#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>

#include "common/error.h"
#include "doubles.h"
#include "runtime/test_key.h"
#include "runtime/udp_rig.h"

namespace vsds::runtime {
namespace {

BackendEntry ToyEntry(double* seen_rate_hz) {
  return {"toy", "toy", "the toy rig of the tests",
          [seen_rate_hz](const BackendRequest& r) -> std::unique_ptr<RigBackend> {
            *seen_rate_hz = r.rate_hz;
            testing::ToyRig::Params p;
            p.rate_hz = r.rate_hz;
            return std::make_unique<testing::ToyRig>(p);
          }};
}

TEST(BackendRegistry, FindsByNameAndPrefixAndBuildsFromTheRequest) {
  double seen = 0;
  BackendRegistry r;
  r.Add(ToyEntry(&seen));
  r.Add(UdpBackendEntry());
  ASSERT_NE(r.Find("toy"), nullptr);
  EXPECT_EQ(r.Find("toy")->name, "toy");
  EXPECT_EQ(r.Find("toyx"), nullptr);  // exact names match exactly
  ASSERT_NE(r.Find("udp://127.0.0.1:5555"), nullptr);
  EXPECT_EQ(r.Find("udp://127.0.0.1:5555")->name, "udp://");
  EXPECT_EQ(r.Find("tcp://x:1"), nullptr);
  BackendRequest req;
  req.spec = "toy";
  req.rate_hz = 2500;
  const std::unique_ptr<RigBackend> b = r.Create(req);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->Describe(), "toy");
  EXPECT_EQ(seen, 2500);
  // A UDP backend is built from its URL and key file (no socket traffic until Start()); without a
  // key it is refused (both ends sign every datagram).
  req.spec = "udp://127.0.0.1:5555?key=" + testing::WriteTestKeyFile();
  EXPECT_EQ(r.Create(req)->Describe(), "udp://127.0.0.1:5555");
  req.spec = "udp://127.0.0.1:5555";
  EXPECT_THROW(r.Create(req), InputError);
}

TEST(BackendRegistry, UnknownSpecsNameEveryBackend) {
  double seen = 0;
  BackendRegistry r;
  r.Add(ToyEntry(&seen));
  r.Add(UdpBackendEntry());
  EXPECT_EQ(r.UsageList(), "toy or udp://HOST:PORT?key=FILE");
  EXPECT_EQ(r.Check("toy"), "");
  EXPECT_EQ(r.Check("tcp://x:1"), "--rig 'tcp://x:1': expected toy or udp://HOST:PORT?key=FILE");
  BackendRequest req;
  req.spec = "tcp://x:1";
  EXPECT_THROW(r.Create(req), InputError);
  // The help and the README table list every entry with its usage and help.
  EXPECT_NE(r.HelpText().find("toy  the toy rig of the tests"), std::string::npos);
  EXPECT_NE(r.MarkdownTable().find("| `udp://HOST:PORT?key=FILE` |"), std::string::npos);
}

TEST(BackendRegistry, RefusesDuplicatesAndEntriesWithoutFactory) {
  double seen = 0;
  BackendRegistry r;
  r.Add(ToyEntry(&seen));
  EXPECT_THROW(r.Add(ToyEntry(&seen)), std::logic_error);
  EXPECT_THROW(r.Add(BackendEntry{"x", "x", "no factory", nullptr}), std::logic_error);
}

}  // namespace
}  // namespace vsds::runtime
