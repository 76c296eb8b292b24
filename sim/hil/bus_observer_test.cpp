#include "hil/bus_observer.hpp"

#include <gtest/gtest.h>

#include "e2e/e2e.hpp"
#include "hil/twin_session.hpp"
#include "sil/host_command.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {
namespace {

namespace meta = can::meta;

fw::CanFrame command_frame(uint32_t id) {
  fw::CanFrame f{};
  f.id = id;
  f.dlc = 4;
  return f;
}

fw::CanFrame fw_status(uint8_t state, uint8_t result) {
  trunk_can_fw_status_t s{};
  s.state = state;
  s.cmd_result = result;
  fw::CanFrame f{};
  f.id = meta::kFwStatus.frame_id;
  f.dlc = meta::kFwStatus.dlc;
  trunk_can_fw_status_pack(f.data, &s, sizeof f.data);
  return f;
}

fw::CanFrame host_auth() {
  fw::CanFrame f{};
  f.id = meta::kHostAuth.frame_id;
  f.dlc = meta::kHostAuth.dlc;
  return f;
}

TEST(BusObserver, AStartWithoutItsAuthenticatorOrWithAnotherCommandBetweenIsNoStart) {
  BusObserver o;
  fw::CanFrame start{}, none{};
  ASSERT_TRUE(make_host_command({HostCommand::Start, 200.0, 0.15, 5000.0}, 0, start));
  ASSERT_TRUE(make_host_command({HostCommand::None}, 1, none));
  o.on_frame(start, 0);
  o.on_frame(none, 0);
  o.on_frame(host_auth(), 0);  // the None's place: not the START's authenticator
  EXPECT_FALSE(o.start_seen());
}

TEST(BusObserver, DecodesTheHostStartAndIgnoresACorruptedOne) {
  BusObserver o;
  fw::CanFrame f{};
  ASSERT_TRUE(make_host_command({HostCommand::Start, 200.0, 0.15, 5000.0}, 3, f));
  fw::CanFrame bad = f;
  bad.data[3] ^= 0x01;  // payload changed, CRC not: must not count as a START
  o.on_frame(bad, 0);
  EXPECT_FALSE(o.start_seen());
  EXPECT_EQ(o.host_cmd_bad_crc(), 1u);
  o.on_frame(f, 0);
  EXPECT_FALSE(o.start_seen());  // not before its HOST_AUTH: the firmware applies it only then
  o.on_frame(host_auth(), 0);
  ASSERT_TRUE(o.start_seen());
  EXPECT_NEAR(o.start().k_low_Nm_rad, 200.0, 1e-3);
  EXPECT_NEAR(o.start().ts_s, 0.15, 1e-6);
  EXPECT_NEAR(o.start().k_high_Nm_rad, 5000.0, 1e-3);
}

TEST(BusObserver, AbortIsNotAStart) {
  BusObserver o;
  fw::CanFrame f{};
  ASSERT_TRUE(make_host_command({HostCommand::Abort}, 0, f));
  o.on_frame(f, 0);
  EXPECT_FALSE(o.start_seen());
  EXPECT_EQ(o.host_cmd_frames(), 1u);
}

TEST(BusObserver, StatusCountsAsAnswerOnlyAfterTheStart) {
  BusObserver o;
  o.on_frame(fw_status(TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE, 0), 0);
  fw::CanFrame start{};
  ASSERT_TRUE(make_host_command({HostCommand::Start, 200.0, 0.15, 5000.0}, 0, start));
  o.on_frame(start, 1);
  o.on_frame(host_auth(), 1);
  EXPECT_FALSE(o.status_after_start());
  o.on_frame(fw_status(TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE, TRUNK_CAN_FW_STATUS_CMD_RESULT_ACCEPTED_CHOICE), 2);
  EXPECT_TRUE(o.status_after_start());
  EXPECT_EQ(o.fw_state(), TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE);
}

TEST(BusObserver, CountsMissingAndLateCommandsPerCycle) {
  BusObserver o;
  // Cycle 1: both commands, 300 and 450 us after the SYNC.
  o.begin_cycle(1000);
  o.on_frame(command_frame(meta::kHipCmd.frame_id), 1300);
  o.on_frame(command_frame(meta::kWinchCmd.frame_id), 1450);
  o.end_cycle();
  // Cycle 2: nothing.
  o.begin_cycle(2000);
  o.end_cycle();
  // Cycle 3: the late pair of cycle 2 and the pair of cycle 3.
  o.begin_cycle(3000);
  for (int i = 0; i < 2; ++i) {
    o.on_frame(command_frame(meta::kHipCmd.frame_id), 3100);
    o.on_frame(command_frame(meta::kWinchCmd.frame_id), 3200);
  }
  o.end_cycle();
  EXPECT_EQ(o.missing_frames(), 2u);
  EXPECT_EQ(o.late_frames(), 2u);
  ASSERT_EQ(o.response_us().size(), 2u);
  EXPECT_DOUBLE_EQ(o.response_us()[0], 450.0);
  EXPECT_DOUBLE_EQ(o.response_us()[1], 200.0);
}

TEST(Percentiles, NearestRank) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  const Percentiles p = percentiles(v);
  EXPECT_EQ(p.p50, 50.0);
  EXPECT_EQ(p.p99, 99.0);
  EXPECT_EQ(p.max, 100.0);
  EXPECT_EQ(p.count, 100u);
  EXPECT_EQ(percentiles({}).max, 0.0);
}

}  // namespace
}  // namespace trunk::sim
