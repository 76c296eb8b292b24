// The twin's CAN nodes against a hand-made firmware on the in-memory bus: frame contents on the way
// out (decoded with the generated codec), E2E checks on the way in, the drive's command timeout.
#include "nodes/robot_nodes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "e2e/e2e.hpp"
#include "hal/in_memory_bus.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {
namespace {

namespace meta = can::meta;

class RobotNodesTest : public ::testing::Test {
 protected:
  RobotNodesTest() : bus_(fw::InMemoryBus::Config{2, 64, 0}), nodes_(config(), bus_.port(0)) {}
  static RobotNodesConfig config() {
    RobotNodesConfig c;
    c.trunk_links = 4;
    c.command_timeout_cycles = 3;
    c.initial_tension_command_N = 1000.0;
    return c;
  }
  std::vector<fw::CanFrame> drain() {
    std::vector<fw::CanFrame> out;
    fw::CanFrame f{};
    while (fw_port().receive(f) == fw::CanStatus::Ok) out.push_back(f);
    return out;
  }
  fw::InMemoryBus::Port& fw_port() { return bus_.port(1); }
  void send_hip_cmd(double torque_Nm, bool enable, uint8_t counter, bool corrupt = false) {
    trunk_can_hip_cmd_t m{};
    m.enable = enable ? 1 : 0;
    m.torque_cmd = trunk_can_hip_cmd_torque_cmd_encode(static_cast<float>(torque_Nm));
    fw::CanFrame f{};
    f.id = meta::kHipCmd.frame_id;
    f.dlc = meta::kHipCmd.dlc;
    trunk_can_hip_cmd_pack(f.data, &m, 8);
    can::e2e_protect(meta::kHipCmd.e2e_data_id, f.data, f.dlc, counter);
    if (corrupt) f.data[2] ^= 0x01;
    fw_port().send(f);
  }
  void send_winch_cmd(double tension_N, uint8_t counter) {
    trunk_can_winch_cmd_t m{};
    m.enable = 1;
    m.tension_cmd = trunk_can_winch_cmd_tension_cmd_encode(static_cast<float>(tension_N));
    fw::CanFrame f{};
    f.id = meta::kWinchCmd.frame_id;
    f.dlc = meta::kWinchCmd.dlc;
    trunk_can_winch_cmd_pack(f.data, &m, 8);
    can::e2e_protect(meta::kWinchCmd.e2e_data_id, f.data, f.dlc, counter);
    fw_port().send(f);
  }
  RobotMeasurement measurement() {
    RobotMeasurement m;
    m.hip_angle_rad = 1.2345;
    m.hip_velocity_rad_s = -3.21;
    m.hip_torque_Nm = 250.0;
    m.tension_N = 1234.5;
    m.link_pitch_rad = pitch_;
    return m;
  }
  double pitch_[4] = {0.1, -0.2, 3.0, -3.1};
  fw::InMemoryBus bus_;
  RobotNodes nodes_;
};

TEST_F(RobotNodesTest, CycleFramesCarryTheMeasurementAtTheDbcResolution) {
  nodes_.send_cycle_frames(measurement());
  const auto frames = drain();
  ASSERT_GE(frames.size(), 4u);
  EXPECT_EQ(frames[0].id, meta::kSync.frame_id);  // SYNC first: it opens the cycle
  bool hip = false, winch = false, posture = false;
  for (const auto& f : frames) {
    if (f.id == meta::kHipFb.frame_id) {
      trunk_can_hip_fb_t m{};
      ASSERT_EQ(trunk_can_hip_fb_unpack(&m, f.data, f.dlc), 0);
      EXPECT_NEAR(trunk_can_hip_fb_angle_decode(m.angle), 1.2345, 0.5e-5 + 1e-6);
      EXPECT_NEAR(trunk_can_hip_fb_velocity_decode(m.velocity), -3.21, 0.001 + 1e-6);
      EXPECT_NEAR(trunk_can_hip_fb_torque_decode(m.torque), 250.0, 0.05 + 1e-4);
      hip = true;
    } else if (f.id == meta::kWinchFb.frame_id) {
      trunk_can_winch_fb_t m{};
      ASSERT_EQ(trunk_can_winch_fb_unpack(&m, f.data, f.dlc), 0);
      EXPECT_NEAR(trunk_can_winch_fb_tension_decode(m.tension), 1234.5, 0.05 + 1e-3);
      winch = true;
    } else if (f.id == meta::kPosture1.frame_id) {
      trunk_can_posture_1_t m{};
      ASSERT_EQ(trunk_can_posture_1_unpack(&m, f.data, f.dlc), 0);
      EXPECT_NEAR(trunk_can_posture_1_link3_pitch_decode(m.link3_pitch), 3.0, 0.5e-4 + 1e-6);
      EXPECT_NEAR(trunk_can_posture_1_link4_pitch_decode(m.link4_pitch), -3.1, 0.5e-4 + 1e-6);
      posture = true;
    }
  }
  EXPECT_TRUE(hip && winch && posture);
}

TEST_F(RobotNodesTest, SensorBeyondItsRangeSaturatesInsteadOfWrapping) {
  auto m = measurement();
  m.hip_velocity_rad_s = 1000.0;  // the field carries +-65.5 rad/s
  nodes_.send_cycle_frames(m);
  for (const auto& f : drain()) {
    if (f.id != meta::kHipFb.frame_id) continue;
    trunk_can_hip_fb_t d{};
    trunk_can_hip_fb_unpack(&d, f.data, f.dlc);
    EXPECT_GT(trunk_can_hip_fb_velocity_decode(d.velocity), 65.0f);
  }
}

TEST_F(RobotNodesTest, AppliesValidCommandsAndHoldsThemOverTheCycle) {
  nodes_.send_cycle_frames(measurement());
  send_hip_cmd(123.4, true, 0);
  send_winch_cmd(2000.0, 0);
  nodes_.poll();
  EXPECT_TRUE(nodes_.commands_complete());
  EXPECT_NEAR(nodes_.inputs().hip_torque_Nm, 123.4, 1e-4);
  EXPECT_NEAR(nodes_.inputs().tension_command_N, 2000.0, 1e-3);
  EXPECT_EQ(nodes_.hip_state(), DriveState::Enabled);
}

TEST_F(RobotNodesTest, CorruptedOrRepeatedCommandIsRejectedAndThePreviousOneStays) {
  nodes_.send_cycle_frames(measurement());
  send_hip_cmd(100.0, true, 0);
  nodes_.poll();
  send_hip_cmd(900.0, true, 1, /*corrupt=*/true);  // bad CRC
  send_hip_cmd(800.0, true, 0);                     // repeated counter
  nodes_.poll();
  EXPECT_NEAR(nodes_.inputs().hip_torque_Nm, 100.0, 1e-4);
  EXPECT_EQ(nodes_.counters().rejected_e2e, 2u);
  fw::CanFrame short_frame{};
  short_frame.id = meta::kHipCmd.frame_id;
  short_frame.dlc = 3;
  fw_port().send(short_frame);
  nodes_.poll();
  EXPECT_EQ(nodes_.counters().rejected_dlc, 1u);
  EXPECT_NEAR(nodes_.inputs().hip_torque_Nm, 100.0, 1e-4);
}

TEST_F(RobotNodesTest, DriveGoesToZeroTorqueAfterItsCommandTimeoutAndBackWhenCommandsReturn) {
  nodes_.send_cycle_frames(measurement());
  send_hip_cmd(300.0, true, 0);
  send_winch_cmd(1500.0, 0);
  nodes_.poll();
  // Three cycles with no command: the timeout (3) is reached at the third SYNC.
  for (int k = 0; k < 2; ++k) {
    nodes_.send_cycle_frames(measurement());
    EXPECT_NEAR(nodes_.inputs().hip_torque_Nm, 300.0, 1e-4) << "cycle " << k;
  }
  nodes_.send_cycle_frames(measurement());
  nodes_.send_cycle_frames(measurement());
  EXPECT_EQ(nodes_.hip_state(), DriveState::CommandTimeout);
  EXPECT_EQ(nodes_.inputs().hip_torque_Nm, 0.0);
  EXPECT_NEAR(nodes_.inputs().tension_command_N, 1500.0, 1e-3);  // the winch holds its string
  send_hip_cmd(50.0, true, 1);
  nodes_.poll();
  EXPECT_EQ(nodes_.hip_state(), DriveState::Enabled);
  EXPECT_NEAR(nodes_.inputs().hip_torque_Nm, 50.0, 1e-4);
}

TEST_F(RobotNodesTest, DisabledDriveAppliesNoTorque) {
  nodes_.send_cycle_frames(measurement());
  send_hip_cmd(300.0, false, 0);
  nodes_.poll();
  EXPECT_EQ(nodes_.hip_state(), DriveState::Disabled);
  EXPECT_EQ(nodes_.inputs().hip_torque_Nm, 0.0);
}

TEST_F(RobotNodesTest, BeforeAnyCommandTheDriveIsOffAndTheWinchHoldsItsInitialTension) {
  EXPECT_EQ(nodes_.inputs().hip_torque_Nm, 0.0);
  EXPECT_EQ(nodes_.inputs().tension_command_N, 1000.0);
}

// What the firmware decodes of HIP_FB / WINCH_FB in one cycle's frames.
struct Decoded {
  int32_t angle_raw = 0;
  double velocity = 0.0, tension = 0.0;
  uint8_t drive_state = 0;
  bool emcy_hip = false;
};
Decoded decode(const std::vector<fw::CanFrame>& frames) {
  Decoded d;
  for (const fw::CanFrame& f : frames) {
    if (f.id == meta::kHipFb.frame_id) {
      trunk_can_hip_fb_t m{};
      trunk_can_hip_fb_unpack(&m, f.data, f.dlc);
      d.angle_raw = m.angle;
      d.velocity = trunk_can_hip_fb_velocity_decode(m.velocity);
      d.drive_state = m.drive_state;
    } else if (f.id == meta::kWinchFb.frame_id) {
      trunk_can_winch_fb_t m{};
      trunk_can_winch_fb_unpack(&m, f.data, f.dlc);
      d.tension = trunk_can_winch_fb_tension_decode(m.tension);
    } else if (f.id == meta::kEmcyHip.frame_id) {
      d.emcy_hip = true;
    }
  }
  return d;
}

TEST_F(RobotNodesTest, PlantFaultsChangeWhatTheSensorsReportInsideTheirWindowOnly) {
  nodes_.set_plant_faults({faults::parse_fault_spec("stuck:hip_encoder@0.001+0.002"),
                           faults::parse_fault_spec("drift:tension:N_per_s=1000@0.002")});
  RobotMeasurement m = measurement();
  std::vector<Decoded> seen;
  for (int k = 0; k < 5; ++k) {
    m.t_s = k * 0.001;
    m.hip_angle_rad = 0.1 * k;
    m.hip_velocity_rad_s = 1.0 + k;
    nodes_.send_cycle_frames(m);
    seen.push_back(decode(drain()));
  }
  auto angle = [](const Decoded& d) { return trunk_can_hip_fb_angle_decode(d.angle_raw); };
  EXPECT_NEAR(angle(seen[0]), 0.0, 1e-5);
  EXPECT_NEAR(angle(seen[1]), 0.1, 1e-5);  // onset: the value of that instant, then frozen
  EXPECT_NEAR(angle(seen[2]), 0.1, 1e-5);
  EXPECT_NEAR(seen[2].velocity, 3.0, 0.002);  // the motor-side velocity stays live
  EXPECT_NEAR(angle(seen[3]), 0.3, 1e-5);  // the window [1 ms, 3 ms) is over
  EXPECT_NEAR(seen[1].tension, 1234.5, 0.05);
  EXPECT_NEAR(seen[3].tension, 1234.5 + 1.0, 0.05);  // 1000 N/s for 1 ms
  EXPECT_NEAR(seen[4].tension, 1234.5 + 2.0, 0.05);
}

TEST_F(RobotNodesTest, NanOnTheWireIsTheAngleRawMinimum) {
  nodes_.set_plant_faults({faults::parse_fault_spec("nan:hip_encoder@0")});
  nodes_.send_cycle_frames(measurement());
  EXPECT_EQ(decode(drain()).angle_raw, -(1 << 23));
}

TEST_F(RobotNodesTest, DriveSaturationAndDriveFaultActOnTheAppliedTorque) {
  nodes_.set_plant_faults({faults::parse_fault_spec("saturate:hip_drive:Nm=100@0+0.002"),
                           faults::parse_fault_spec("fault:hip_drive@0.002")});
  RobotMeasurement m = measurement();
  m.t_s = 0.0;
  nodes_.send_cycle_frames(m);
  drain();
  send_hip_cmd(-400.0, true, 0);
  nodes_.poll();
  EXPECT_DOUBLE_EQ(nodes_.inputs().hip_torque_Nm, -100.0);
  m.t_s = 0.002;
  nodes_.send_cycle_frames(m);
  const Decoded d = decode(drain());
  EXPECT_EQ(d.drive_state, static_cast<uint8_t>(DriveState::Fault));
  EXPECT_TRUE(d.emcy_hip);
  send_hip_cmd(-400.0, true, 1);
  nodes_.poll();
  EXPECT_EQ(nodes_.inputs().hip_torque_Nm, 0.0);
}

TEST_F(RobotNodesTest, JammedWinchHoldsTheOnsetTensionAndASnappedStringCarriesNone) {
  nodes_.set_plant_faults({faults::parse_fault_spec("jam:winch@0+0.002"), faults::parse_fault_spec("snap:string@0.002")});
  RobotMeasurement m = measurement();
  m.t_s = 0.0;
  nodes_.send_cycle_frames(m);
  drain();
  send_winch_cmd(3000.0, 0);
  nodes_.poll();
  EXPECT_DOUBLE_EQ(nodes_.inputs().tension_command_N, 1234.5);  // not 3000: it cannot move
  m.t_s = 0.002;
  nodes_.send_cycle_frames(m);
  EXPECT_EQ(decode(drain()).tension, 0.0);
  EXPECT_EQ(nodes_.inputs().tension_command_N, 0.0);
  const auto records = nodes_.plant_fault_records();
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].kind, "jam");
  EXPECT_DOUBLE_EQ(records[1].first_applied_t_s, 0.002);
}

}  // namespace
}  // namespace trunk::sim
