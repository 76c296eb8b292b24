#include "faults/fault_gateway.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "hal/in_memory_bus.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {
namespace {

using fw::CanFrame;
using fw::CanStatus;

CanFrame frame(uint32_t id, uint8_t tag, uint8_t dlc = 8) {
  CanFrame f{};
  f.id = id;
  f.dlc = dlc;
  f.data[0] = tag;
  return f;
}

CanFrame host_start() {
  trunk_can_host_cmd_t c{};
  c.command = TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE;
  CanFrame f{};
  f.id = can::meta::kHostCmd.frame_id;
  f.dlc = can::meta::kHostCmd.dlc;
  trunk_can_host_cmd_pack(f.data, &c, sizeof f.data);
  return f;
}

std::vector<CanFrame> take(fw::CanPort& port) {
  std::vector<CanFrame> out;
  CanFrame f{};
  while (port.receive(f) == CanStatus::Ok) out.push_back(f);
  return out;
}

// Two buses: the firmware's (port 0 the firmware, 1 the gateway) and the twin's (0 the gateway, 1 the twin).
struct Rig {
  fw::InMemoryBus fw_bus{{2, 64, 0}}, twin_bus{{2, 64, 0}};
  FaultGateway gw;
  explicit Rig(const std::vector<std::string>& specs, int64_t settle_cycles = 2)
      : gw(fw_bus.port(1), twin_bus.port(0), config(specs, settle_cycles)) {}
  static FaultGateway::Config config(const std::vector<std::string>& specs, int64_t settle_cycles) {
    FaultGateway::Config c;
    for (const auto& s : specs) c.faults.push_back(parse_fault_spec(s));
    c.control_period_s = 0.001;
    c.settle_cycles = settle_cycles;
    return c;
  }
};

TEST(FaultGateway, WithoutFaultsForwardsEveryFrameBothWaysInOrder) {
  Rig rig({});
  const uint32_t sync = can::meta::kSync.frame_id, hip_fb = can::meta::kHipFb.frame_id;
  for (uint8_t i = 0; i < 5; ++i) {
    rig.gw.from_twin(frame(sync, i, 1));
    rig.gw.from_twin(frame(hip_fb, i));
    rig.gw.from_firmware(frame(can::meta::kHipCmd.frame_id, i, 4));
  }
  const auto at_fw = take(rig.fw_bus.port(0));
  const auto at_twin = take(rig.twin_bus.port(1));
  ASSERT_EQ(at_fw.size(), 10u);
  ASSERT_EQ(at_twin.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(at_fw[2 * i].id, sync);
    EXPECT_EQ(at_fw[2 * i + 1].id, hip_fb);
    EXPECT_EQ(at_fw[2 * i + 1].data[0], i);
    EXPECT_EQ(at_twin[i].data[0], i);
  }
}

TEST(FaultGateway, PassesTurnsOnAfterTheCycleAndNeverFaultsThem) {
  Rig rig({"drop:all@-10"});
  rig.gw.from_twin(frame(can::meta::kSync.frame_id, 0, 1));
  CanFrame turn{};
  turn.id = FaultGateway::kTurnId;
  rig.gw.from_twin(turn);
  rig.gw.from_firmware(turn);
  const auto at_fw = take(rig.fw_bus.port(0));
  ASSERT_EQ(at_fw.size(), 1u);  // the SYNC is dropped, the turn is not
  EXPECT_EQ(at_fw[0].id, FaultGateway::kTurnId);
  ASSERT_EQ(take(rig.twin_bus.port(1)).size(), 1u);
}

TEST(FaultGateway, TimeFromSyncBeforeTheStartAndFromTheStartOn) {
  Rig rig({}, 3);
  const CanFrame sync = frame(can::meta::kSync.frame_id, 0, 1);
  rig.gw.from_twin(sync);
  EXPECT_DOUBLE_EQ(rig.gw.t_s(), -0.003);
  rig.gw.from_twin(sync);
  rig.gw.from_twin(sync);
  EXPECT_DOUBLE_EQ(rig.gw.t_s(), -0.001);
  rig.gw.from_twin(host_start());
  EXPECT_TRUE(rig.gw.started());
  EXPECT_DOUBLE_EQ(rig.gw.t_s(), 0.0);
  rig.gw.from_twin(sync);  // the SYNC of t = 0
  EXPECT_DOUBLE_EQ(rig.gw.t_s(), 0.0);
  rig.gw.from_twin(sync);
  EXPECT_DOUBLE_EQ(rig.gw.t_s(), 0.001);
}

TEST(FaultGateway, AFaultActsFromItsOnsetOnlyOnWhatTheFirmwareReceives) {
  Rig rig({"drop:HIP_FB@0"}, 1);
  const uint32_t hip_fb = can::meta::kHipFb.frame_id;
  rig.gw.from_twin(frame(can::meta::kSync.frame_id, 0, 1));  // t = -0.001
  rig.gw.from_twin(frame(hip_fb, 1));
  rig.gw.from_twin(host_start());
  rig.gw.from_twin(frame(can::meta::kSync.frame_id, 0, 1));
  rig.gw.from_twin(frame(hip_fb, 2));
  rig.gw.from_firmware(frame(can::meta::kHipCmd.frame_id, 3, 4));
  size_t hip_fb_at_fw = 0;
  for (const CanFrame& f : take(rig.fw_bus.port(0))) hip_fb_at_fw += f.id == hip_fb;
  EXPECT_EQ(hip_fb_at_fw, 1u);
  EXPECT_EQ(take(rig.twin_bus.port(1)).size(), 1u);  // the firmware's command is not dropped
  const auto records = rig.gw.records();
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].frames_affected, 1u);
  EXPECT_DOUBLE_EQ(records[0].first_applied_t_s, 0.0);
}

TEST(FaultGateway, RecordsTheFirmwaresNewFaultFlagsAtTheirCycle) {
  Rig rig({}, 0);
  rig.gw.from_twin(host_start());
  rig.gw.from_twin(frame(can::meta::kSync.frame_id, 0, 1));
  rig.gw.from_twin(frame(can::meta::kSync.frame_id, 0, 1));
  trunk_can_fw_status_t s{};
  s.state = TRUNK_CAN_FW_STATUS_STATE_FAULT_CHOICE;
  s.fault_flags = 0x0002;  // hip feedback timeout
  CanFrame f{};
  f.id = can::meta::kFwStatus.frame_id;
  f.dlc = can::meta::kFwStatus.dlc;
  trunk_can_fw_status_pack(f.data, &s, sizeof f.data);
  rig.gw.from_firmware(f);
  rig.gw.from_firmware(f);  // the same flags again: no new event
  ASSERT_EQ(rig.gw.firmware_events().size(), 1u);
  EXPECT_DOUBLE_EQ(rig.gw.firmware_events()[0].t_s, 0.001);
  EXPECT_EQ(rig.gw.firmware_events()[0].new_flags, 0x0002);
  EXPECT_EQ(rig.gw.firmware_events()[0].state, "Fault");
}

}  // namespace
}  // namespace trunk::sim::faults
