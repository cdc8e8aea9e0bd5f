#include "runtime/comedi_config.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"
#ifdef VSDS_HAVE_COMEDI
#include "runtime/comedi_backend.h"
#endif

namespace vsds::runtime {
namespace {

const char* kGood = R"({"format": "vsds.comedi/1", "device": "/dev/comedi0",
  "analog_out": {"subdevice": 1, "channels": [0, 1], "range": 0},
  "encoders": {"subdevice": 4, "channels": [0, 1], "plunge_m_per_count": 4.1e-6,
               "pitch_rad_per_count": 6.28e-4},
  "force": {"source": "analog_in", "subdevice": 0, "channels": [2, 3], "aref": "diff",
            "per_volt": [40, 2], "offset_v": [0.01, -0.02]}})";

TEST(ComediConfig, LoadsAnalogInForce) {
  const std::string path = vsds::testing::MakeTempDir("comedi") + "/c.json";
  vsds::testing::WriteTextFile(path, kGood);
  const ComediBackendOptions o = LoadComediConfig(path);
  EXPECT_EQ(o.analog_in.channels[1], 3);
  EXPECT_EQ(o.analog_in.aref, 2);
  EXPECT_DOUBLE_EQ(o.per_volt[0], 40);
  EXPECT_FALSE(o.force_from_netft);
}

// The brake / tunnel interlock outputs and the airspeed input (issue 20), and their bad keys.
TEST(ComediConfig, LoadsSafetyOutputsAndAirspeed) {
  const std::string dir = vsds::testing::MakeTempDir("comedi_safety");
  std::string j = kGood;
  j = j.substr(0, j.rfind('}')) +
      R"(, "safety_outputs": {"subdevice": 2, "brake_channel": 3, "tunnel_stop_channel": 4,
                              "active_high": false},
         "airspeed": {"subdevice": 0, "channel": 5, "mps_per_volt": 10, "offset_v": 0.1}})";
  vsds::testing::WriteTextFile(dir + "/s.json", j);
  const ComediBackendOptions o = LoadComediConfig(dir + "/s.json");
  EXPECT_EQ(o.safety_outputs.subdevice, 2);
  EXPECT_EQ(o.safety_outputs.brake_channel, 3);
  EXPECT_EQ(o.safety_outputs.tunnel_stop_channel, 4);
  EXPECT_FALSE(o.safety_outputs.active_high);
  EXPECT_EQ(o.airspeed.channel, 5);
  EXPECT_DOUBLE_EQ(o.airspeed.per_volt, 10);
  EXPECT_DOUBLE_EQ(o.airspeed.offset_v, 0.1);
  // Absent blocks: nothing configured (the backend warns).
  vsds::testing::WriteTextFile(dir + "/g.json", kGood);
  EXPECT_EQ(LoadComediConfig(dir + "/g.json").safety_outputs.subdevice, -1);
  for (
      const std::string& bad :
      {std::string(
           R"("safety_outputs": {"subdevice": 2, "brake_channel": 1, "tunnel_stop_channel": 1})"),
       std::string(
           R"("safety_outputs": {"subdevice": 2, "brake_channel": 1, "tunnel_stop_channel": 2, "polarity": 1})"),
       std::string(R"("airspeed": {"subdevice": 0, "channel": 5, "mps_per_volt": 0})")}) {
    const std::string k = kGood;
    vsds::testing::WriteTextFile(dir + "/b.json", k.substr(0, k.rfind('}')) + ", " + bad + "}");
    EXPECT_THROW(LoadComediConfig(dir + "/b.json"), InputError) << bad;
  }
}

TEST(ComediConfig, LoadsNetFtForceAndNamesBadKeys) {
  const std::string dir = vsds::testing::MakeTempDir("comedi_netft");
  std::string j = kGood;
  const size_t f = j.find("\"force\"");
  j = j.substr(0, f) +
      R"("force": {"source": "netft", "host": "192.168.1.1", "counts_per_force": 1000000,
                   "counts_per_torque": 1000000, "pitch_axis": "Tz"}})";
  vsds::testing::WriteTextFile(dir + "/n.json", j);
  const ComediBackendOptions o = LoadComediConfig(dir + "/n.json");
  EXPECT_TRUE(o.force_from_netft);
  EXPECT_EQ(o.netft_axis[1], 5);
  const std::string bad = j.substr(0, j.find("\"pitch_axis\"")) + R"("pitch_axis": "Tw"}})";
  vsds::testing::WriteTextFile(dir + "/bad.json", bad);
  try {
    LoadComediConfig(dir + "/bad.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pitch_axis"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
  }
}

#ifdef VSDS_HAVE_COMEDI
TEST(ComediBackend, MissingDeviceFailsToStartWithAReason) {
  const std::string path = vsds::testing::MakeTempDir("comedi_dev") + "/c.json";
  std::string j = kGood;
  j.replace(j.find("/dev/comedi0"), 12, "/dev/comedi-vsds-none");
  vsds::testing::WriteTextFile(path, j);
  ComediBackend b(LoadComediConfig(path));
  std::string e;
  EXPECT_FALSE(b.Start(&e));
  EXPECT_NE(e.find("/dev/comedi-vsds-none"), std::string::npos);
  DriveCommand c;
  EXPECT_EQ(b.Write(c), WriteStatus::kIoError);  // not started
}
#endif

}  // namespace
}  // namespace vsds::runtime
