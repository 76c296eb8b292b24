// The firmware's reaction to each kind of bad input, with the default configuration: no corrupted,
// repeated, stale or implausible value is ever applied, each detection has its flag, EMCY code and
// counter, and a fault clears only on the host's reset.
#include <gtest/gtest.h>

#include <cmath>

#include "app/firmware_node.hpp"
#include "app/firmware_node_test_support.hpp"

namespace trunk::fw {
namespace {

using testing::FakeRobot;
using testing::FirmwareOutputs;

constexpr double kKp_Nm_per_rad = 1000.0;  // the default hip PD
constexpr double kKd_Nms_per_rad = 5.0;

class FirmwareFaultTest : public ::testing::Test {
 protected:
  FirmwareFaultTest() : node(FirmwareConfig{}, bus.port(0)) {}
  FirmwareOutputs cycle() {
    robot.send_cycle();
    node.poll();
    node.step();
    return robot.read_outputs();
  }
  void idle() {
    ASSERT_TRUE(node.init(testing::kTestBootNonce));
    for (int i = 0; i < 5; ++i) cycle();
    ASSERT_EQ(node.state(), NodeState::Idle);
  }
  // The PD law on what the robot put on the wire.
  double pd_torque() const {
    return -kKp_Nm_per_rad * robot.decoded_angle() - kKd_Nms_per_rad * robot.decoded_velocity();
  }
  // The hip loop lost (fault_flags.hpp): the drive's quick stop, no torque from the firmware.
  void expect_quick_stop(const FirmwareOutputs& o) {
    EXPECT_EQ(node.state(), NodeState::Fault);
    EXPECT_EQ(node.telemetry().reaction, FaultReactionKind::DriveQuickStop);
    EXPECT_EQ(o.hip_enable, 0);
    EXPECT_EQ(o.hip_quick_stop, 1);
    EXPECT_EQ(o.hip_torque_Nm, 0.0f);
    EXPECT_NEAR(o.winch_tension_N, 2000.0, 0.05);  // K_high: the trunk stays stiff
    EXPECT_EQ(o.hb.fault, 1);
  }
  // The hip loop intact: the hip stays under the PD, toward the reaction's set-point.
  void expect_hip_kept(const FirmwareOutputs& o, FaultReactionKind kind) {
    EXPECT_EQ(node.state(), NodeState::Fault);
    EXPECT_EQ(node.telemetry().reaction, kind);
    EXPECT_EQ(o.hip_enable, 1);
    EXPECT_EQ(o.hip_quick_stop, 0);
    EXPECT_EQ(o.hb.fault, 1);
  }

  InMemoryBus bus{{2, 64, 0}};
  FakeRobot robot{bus.port(1)};
  FirmwareNode node;
};

TEST_F(FirmwareFaultTest, ARepeatedHipFeedbackIsRejectedAndTheLastCommandIsHeld) {
  idle();
  robot.hip_angle_rad = 0.01;
  const FirmwareOutputs before = cycle();
  EXPECT_NEAR(before.hip_torque_Nm, pd_torque(), 0.06);
  robot.repeat_hip_counter = true;  // a duplicate or replay: same alive counter, another value
  robot.hip_angle_rad = 0.011;
  const FirmwareOutputs o = cycle();
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 1u);
  EXPECT_FLOAT_EQ(o.hip_torque_Nm, before.hip_torque_Nm);  // held, not the PD on the repeated frame
  EXPECT_TRUE(node.telemetry().hip_held);
  EXPECT_EQ(node.state(), NodeState::Idle);  // one lost frame is ridden through
}

TEST_F(FirmwareFaultTest, ACorruptedWinchFeedbackIsRejectedByItsCrc) {
  idle();
  robot.ideal_winch = false;
  robot.tension_N = 2000.0;
  cycle();
  const float command_before = node.telemetry().tension_command_N;
  robot.tension_N = 2000.0;
  robot.flip_winch_bit = 20;  // inside the tension: would read 2000 ± 1.6 N
  cycle();
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 1u);
  EXPECT_FLOAT_EQ(node.sensors().tension_N, 2000.0f);  // the last accepted value
  EXPECT_FLOAT_EQ(node.telemetry().tension_command_N, command_before);  // held
}

TEST_F(FirmwareFaultTest, AnImplausibleJumpIsNeverAppliedAndThreeInARowFaultWithItsEmcy) {
  idle();
  robot.hip_angle_rad = 0.0;
  const FirmwareOutputs before = cycle();
  robot.hip_angle_rad = 0.5;  // 0.5 rad in 1 ms at zero velocity
  for (int j = 0; j < 2; ++j) {
    const FirmwareOutputs o = cycle();
    EXPECT_FLOAT_EQ(o.hip_torque_Nm, before.hip_torque_Nm) << j;  // held: the jump never reaches the PD
    EXPECT_EQ(node.state(), NodeState::Idle);
  }
  FirmwareOutputs o = cycle();
  expect_quick_stop(o);
  EXPECT_EQ(node.telemetry().fault_flags, kFaultHipImplausible);
  EXPECT_EQ(node.telemetry().monitor.hip_rejected, 3u);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcyHipImplausible);
  EXPECT_EQ(o.status.fault_flags, kFaultHipImplausible);
}

TEST_F(FirmwareFaultTest, NoValidReadingOnTheWireFaultsAsNonFinite) {
  idle();
  robot.hip_angle_invalid = true;
  FirmwareOutputs o;
  for (int j = 0; j < 3; ++j) o = cycle();
  expect_quick_stop(o);
  EXPECT_EQ(node.telemetry().fault_flags, kFaultSensorNonFinite);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcySensor);
}

TEST_F(FirmwareFaultTest, MissingHipFeedbackHoldsTheLastCommandThenTheWatchdogFaults) {
  idle();
  robot.hip_angle_rad = 0.02;
  const FirmwareOutputs before = cycle();
  robot.send_hip = false;
  for (int k = 1; k < 10; ++k) {
    const FirmwareOutputs o = cycle();
    EXPECT_FLOAT_EQ(o.hip_torque_Nm, before.hip_torque_Nm) << k;  // degrade: hold, at most 9 cycles
    EXPECT_EQ(node.state(), NodeState::Idle) << k;
  }
  expect_quick_stop(cycle());
  EXPECT_EQ(node.telemetry().fault_flags, kFaultHipFbTimeout);
  EXPECT_EQ(node.telemetry().hip_held_cycles, 9u);
}

TEST_F(FirmwareFaultTest, ADriveThatLostItsCommandsFaultsTheFirmwareAtOnce) {
  idle();
  robot.drive_state = TRUNK_CAN_HIP_FB_DRIVE_STATE_COMMAND_TIMEOUT_CHOICE;
  const FirmwareOutputs o = cycle();
  expect_quick_stop(o);
  EXPECT_EQ(node.telemetry().fault_flags, kFaultCommandLink);
  EXPECT_EQ(o.emcy.error_code, kEmcyRpdoTimeout);
}

TEST_F(FirmwareFaultTest, ADriveWhoseTorqueDoesNotFollowFaultsAfter20Cycles) {
  robot.hip_angle_rad = 0.1;  // the PD commands -100 N·m
  idle();
  robot.ideal_drive = false;  // measures 0 N·m whatever it is told
  for (int k = 1; k < 20; ++k) {
    cycle();
    ASSERT_EQ(node.state(), NodeState::Idle) << k;
  }
  expect_quick_stop(cycle());
  EXPECT_EQ(node.telemetry().fault_flags, kFaultHipTorqueTracking);
}

TEST_F(FirmwareFaultTest, TheStringLosingItsTensionFaultsAfter100Cycles) {
  idle();
  robot.ideal_winch = false;
  robot.tension_N = 0.0;  // snapped (the set-point is 2000 N)
  for (int k = 1; k < 100; ++k) {
    cycle();
    ASSERT_EQ(node.state(), NodeState::Idle) << k;
  }
  robot.hip_angle_rad = 0.01;
  const FirmwareOutputs o = cycle();
  expect_hip_kept(o, FaultReactionKind::HoldFourLegs);
  EXPECT_EQ(node.telemetry().fault_flags, kFaultTensionTracking);
  EXPECT_NEAR(o.hip_torque_Nm, pd_torque(), 0.06);  // still the PD toward theta_d = 0
  EXPECT_NEAR(o.winch_tension_N, 2000.0, 0.05);     // open loop: the tension sensor may be what failed
}

TEST_F(FirmwareFaultTest, HostCommandsFasterThanTheirMinimumIntervalAreNotAppliedButAbortAlwaysIs) {
  idle();
  robot.arm();
  for (int k = 0; k < 100; ++k) cycle();  // the Start may follow its Arm after the minimum interval
  robot.start(200.0, 0.15, 5000.0, /*arm_first=*/false);
  cycle();
  ASSERT_EQ(node.state(), NodeState::Running);
  robot.signed_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);  // 1 ms later
  FirmwareOutputs o = cycle();
  EXPECT_EQ(node.telemetry().last_cmd_result, CmdResult::TooFast);
  EXPECT_EQ(node.telemetry().rx.host_cmd_too_fast, 1u);
  EXPECT_EQ(node.state(), NodeState::Running);  // a warning, not a fault
  EXPECT_EQ(o.status.fault_flags, kWarningHostCmdRate);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcyProtocol);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  o = cycle();
  expect_hip_kept(o, FaultReactionKind::ReturnToFourLegs);  // an abort in the swing: back to four legs
  // After the interval the host's arming and reset are applied and clear the fault and the warning.
  for (int k = 0; k < 100; ++k) cycle();
  robot.arm();
  for (int k = 0; k < 100; ++k) cycle();
  robot.signed_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  o = cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);
  EXPECT_EQ(node.telemetry().fault_flags, 0u);
}

TEST_F(FirmwareFaultTest, AFaultStaysLatchedWhenTheInputsRecoverUntilTheHostResets) {
  idle();
  robot.hip_angle_invalid = true;
  for (int j = 0; j < 3; ++j) cycle();
  ASSERT_EQ(node.state(), NodeState::Fault);
  robot.hip_angle_invalid = false;
  for (int k = 0; k < 500; ++k) expect_quick_stop(cycle());
  robot.arm();
  for (int k = 0; k < 100; ++k) expect_quick_stop(cycle());  // armed: still latched
  robot.signed_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);
}

}  // namespace
}  // namespace trunk::fw
