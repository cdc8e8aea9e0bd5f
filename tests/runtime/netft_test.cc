#include "runtime/netft.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>

#include "fake_netft.h"

namespace vsds::runtime {
namespace {

constexpr double kCpf = 1000000.0;  // counts per N of the fake sensor's configuration
constexpr double kCpt = 1000000.0;

NetFtOptions ClientOptions(int port) {
  NetFtOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.counts_per_force = kCpf;
  o.counts_per_torque = kCpt;
  o.start_retry_s = 0.02;
  return o;
}

TEST(NetFtProtocol, RequestIsEightBytesBigEndianWithFullSampleCount) {
  netft::Request r;
  r.command = netft::kCommandStartRealtime;
  r.sample_count = 0x00012345;  // > 16 bits: one public driver truncates this
  uint8_t b[8];
  netft::EncodeRequest(r, b);
  const uint8_t expected[8] = {0x12, 0x34, 0x00, 0x02, 0x00, 0x01, 0x23, 0x45};
  EXPECT_EQ(std::memcmp(b, expected, 8), 0);
  netft::Request back;
  ASSERT_TRUE(netft::DecodeRequest(b, 8, &back));
  EXPECT_EQ(back.sample_count, 0x00012345u);
  EXPECT_FALSE(netft::DecodeRequest(b, 7, &back));
}

TEST(NetFtProtocol, RecordIs36BytesBigEndianSigned) {
  netft::RawRecord r;
  r.rdt_sequence = 0x01020304;
  r.counts[0] = -2;  // 0xFFFFFFFE
  uint8_t b[36];
  netft::EncodeRecord(r, b);
  EXPECT_EQ(b[0], 0x01);
  EXPECT_EQ(b[3], 0x04);
  EXPECT_EQ(b[12], 0xFF);
  EXPECT_EQ(b[15], 0xFE);
  netft::RawRecord back;
  ASSERT_TRUE(netft::DecodeRecord(b, 36, &back));
  EXPECT_EQ(back.counts[0], -2);
  EXPECT_FALSE(netft::DecodeRecord(b, 35, &back));
}

TEST(NetFtProtocol, SignedSequenceDifferenceSurvivesWraparound) {
  EXPECT_EQ(netft::SequenceDifference(0xFFFFFFFFu, 0u), 1);
  EXPECT_EQ(netft::SequenceDifference(0xFFFFFFF0u, 5u), 21);
  EXPECT_EQ(netft::SequenceDifference(5u, 0xFFFFFFF0u), -21);  // older, not 4 billion ahead
  EXPECT_EQ(netft::SequenceDifference(10u, 10u), 0);
}

TEST(NetFtClient, RetriesALostStartAndScalesByCountsPerUnit) {
  testing::FakeNetFtSensor::Options fo;
  fo.ignore_first_starts = 3;
  testing::FakeNetFtSensor fake(fo);
  NetFtClient client(ClientOptions(fake.port()));
  std::string e;
  ASSERT_TRUE(client.Start(&e)) << e;
  EXPECT_GE(fake.start_requests(), 4);
  fake.SendRecords(1);
  usleep(20000);
  NetFtSample s;
  ASSERT_EQ(client.Poll(&s), ReadStatus::kNewSample);
  const int32_t jitter = int32_t(s.rdt_sequence % 7);
  EXPECT_DOUBLE_EQ(s.force_n[0], (1000000 + jitter) / kCpf);
  EXPECT_DOUBLE_EQ(s.force_n[1], (-2000000 + jitter) / kCpf);
  EXPECT_DOUBLE_EQ(s.torque_nm[1], (-50000 + jitter) / kCpt);
  client.Stop();
  usleep(20000);
  EXPECT_EQ(fake.stop_requests(), 1);
}

TEST(NetFtClient, DrainsToTheNewestRecordAndCountsLossAcrossWraparound) {
  testing::FakeNetFtSensor::Options fo;
  fo.first_sequence = 0xFFFFFFFDu;
  fo.sequence_step = 2;  // every other sequence number "lost"
  testing::FakeNetFtSensor fake(fo);
  NetFtClient client(ClientOptions(fake.port()));
  std::string e;
  ASSERT_TRUE(client.Start(&e)) << e;  // consumed record 0xFFFFFFFD
  fake.SendRecords(5);                 // 0xFFFFFFFF, 1, 3, 5, 7 (wraps)
  usleep(20000);
  NetFtSample s;
  ASSERT_EQ(client.Poll(&s), ReadStatus::kNewSample);
  EXPECT_EQ(s.rdt_sequence, 7u);  // the newest, not the oldest queued
  EXPECT_EQ(client.counters().records, 6u);
  EXPECT_EQ(client.counters().lost, 5u);  // one skipped before each of the 5
  EXPECT_EQ(client.counters().out_of_order, 0u);
  EXPECT_EQ(client.Poll(&s), ReadStatus::kNoNewSample);  // never blocks
}

TEST(NetFtClient, NonzeroStatusIsAFault) {
  testing::FakeNetFtSensor fake({});
  NetFtClient client(ClientOptions(fake.port()));
  std::string e;
  ASSERT_TRUE(client.Start(&e)) << e;
  fake.set_status(0x80000001u);
  fake.SendRecords(1);
  usleep(20000);
  NetFtSample s;
  EXPECT_EQ(client.Poll(&s), ReadStatus::kIoError);
  EXPECT_EQ(client.counters().status_faults, 1u);
}

// Records from any address or port but the sensor's never reach the client (its socket is
// connected to the sensor, so the kernel drops them): another loopback address, and the sensor's
// own address from another port. The genuine stream continues unaffected.
TEST(NetFtClient, AcceptsRecordsOnlyFromTheSensorsAddressAndPort) {
  testing::FakeNetFtSensor fake({});
  NetFtClient client(ClientOptions(fake.port()));
  std::string e;
  ASSERT_TRUE(client.Start(&e)) << e;
  NetFtSample s;
  EXPECT_EQ(client.Poll(&s), ReadStatus::kNoNewSample);  // the start record was consumed
  fake.set_status(0x80000001u);  // impostor records would also carry a fault...
  fake.SendRecordsFrom("127.0.0.2", 3);
  fake.SendRecordsFrom("127.0.0.1", 3);
  usleep(20000);
  EXPECT_EQ(client.Poll(&s), ReadStatus::kNoNewSample);  // ...but none arrived
  EXPECT_EQ(client.counters().records, 1u);
  EXPECT_EQ(client.counters().status_faults, 0u);
  fake.set_status(0);
  fake.SendRecords(1);  // the sensor itself: sequence 8 after the six impostor records
  usleep(20000);
  ASSERT_EQ(client.Poll(&s), ReadStatus::kNewSample);
  EXPECT_EQ(s.rdt_sequence, 8u);
  EXPECT_EQ(client.counters().records, 2u);
}

TEST(NetFtClient, RequiresCountsPerUnit) {
  NetFtOptions o = ClientOptions(49152);
  o.counts_per_force = 0;
  std::string e;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("cfgcpf"), std::string::npos);
}

}  // namespace
}  // namespace vsds::runtime
