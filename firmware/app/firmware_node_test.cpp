#include "app/firmware_node.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "app/firmware_node_test_support.hpp"

namespace trunk::fw {
namespace {

using testing::FakeRobot;
using testing::FirmwareOutputs;

constexpr double kPi = 3.14159265358979323846;
constexpr double kThetaMax = kPi / 2.0;
constexpr float kTorqueTol_Nm = 0.06f;  // HIP_CMD quantisation (0.1 N·m) + float rounding

// Closed forms of model.md, in double, independent of the firmware's controllers.
double theta_d(double t, double ts) {
  if (t < 0) return 0.0;
  if (t > ts) return kThetaMax;
  return kThetaMax / 2 - kThetaMax / 2 * std::cos(kPi * t / ts);
}
double stiffness(double t, double k_low, double k_high, double ts) {
  if (t < 0) return k_high;
  if (t < 5 * ts) return k_low;
  if (t <= 8 * ts) return k_low + (k_high - k_low) * (1 - std::cos(kPi * (t - 5 * ts) / (3 * ts))) / 2;
  return k_high;
}
// Inverse of the default calibration table (0 N -> 100, 2000 N -> 5000 N·m/rad).
double tension_for(double k) { return (k - 100.0) * 2000.0 / 4900.0; }

class FirmwareNodeTest : public ::testing::Test {
 protected:
  explicit FirmwareNodeTest(const FirmwareConfig& cfg = testing::relaxed_config()) : node(cfg, bus.port(0)) {}

  // One real-time-style cycle: the robot's frames, then the firmware's poll and step.
  FirmwareOutputs cycle() {
    robot.send_cycle();
    node.poll();
    node.step();
    return robot.read_outputs();
  }
  FirmwareOutputs cycles(int n) {
    FirmwareOutputs last;
    for (int i = 0; i < n; ++i) last = cycle();
    return last;
  }
  // Idle with the robot heard for a few cycles (START needs live inputs).
  void settle() {
    ASSERT_TRUE(node.init(testing::kTestBootNonce));
    cycles(5);
    ASSERT_EQ(node.state(), NodeState::Idle);
  }

  InMemoryBus bus{{2, 64, 0}};
  FakeRobot robot{bus.port(1)};
  FirmwareNode node;
};

TEST_F(FirmwareNodeTest, InitWithTheDefaultConfigIsIdleAndOperational) {
  EXPECT_EQ(node.state(), NodeState::Boot);
  EXPECT_TRUE(node.init(testing::kTestBootNonce));
  EXPECT_EQ(node.state(), NodeState::Idle);
  EXPECT_TRUE(node.init(testing::kTestBootNonce));  // idempotent
  const FirmwareOutputs o = cycle();
  ASSERT_TRUE(o.have_hb);
  EXPECT_EQ(o.hb.nmt_state, TRUNK_CAN_HB_FW_NMT_STATE_OPERATIONAL_CHOICE);
  EXPECT_EQ(o.hb.fault, 0);
  ASSERT_TRUE(o.have_status);  // cycle 0 is a status cycle
  EXPECT_EQ(o.status.state, static_cast<uint8_t>(NodeState::Idle));
  EXPECT_EQ(o.status.fault_flags, 0);
}

TEST_F(FirmwareNodeTest, BeforeInitTheNodeIsInBootAndSafe) {
  const FirmwareOutputs o = cycle();
  ASSERT_TRUE(o.have_hb && o.have_hip && o.have_winch);
  EXPECT_EQ(o.hb.nmt_state, TRUNK_CAN_HB_FW_NMT_STATE_BOOT_UP_CHOICE);
  EXPECT_EQ(o.hip_enable, 0);
  EXPECT_EQ(o.hip_torque_Nm, 0.0f);
}

TEST_F(FirmwareNodeTest, IdleHoldsThetaZeroUnderThePdWithTheTrunkStiff) {
  settle();
  robot.hip_angle_rad = 0.1234;
  robot.hip_velocity_rad_s = -0.5;
  const FirmwareOutputs o = cycle();
  ASSERT_TRUE(o.have_hip && o.have_winch);
  const double expected = -1000.0 * (robot.decoded_angle() - 0.0) - 5.0 * robot.decoded_velocity();
  EXPECT_NEAR(o.hip_torque_Nm, expected, kTorqueTol_Nm);
  EXPECT_EQ(o.hip_enable, 1);
  EXPECT_NEAR(o.winch_tension_N, tension_for(5000.0), 0.05);  // K_high -> 2000 N
  EXPECT_EQ(o.winch_enable, 1);
  EXPECT_FLOAT_EQ(node.telemetry().stiffness_setpoint_Nm_per_rad, 5000.0f);
  EXPECT_FLOAT_EQ(node.telemetry().theta_d_rad, 0.0f);
}

TEST_F(FirmwareNodeTest, TensionLoopBringsAWinchStartingSlackToTheSetPoint) {
  robot.ideal_winch = false;
  robot.tension_N = 0.0;  // the string is slack at switch-on
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.read_outputs();
  // An ideal but slack winch: it reaches each command one cycle later.
  for (int k = 0; k < 1000; ++k) {
    const FirmwareOutputs o = cycle();
    robot.tension_N = o.winch_tension_N;
  }
  EXPECT_NEAR(robot.tension_N, tension_for(5000.0), 0.5);
  EXPECT_NEAR(node.telemetry().tension_command_N, node.telemetry().tension_setpoint_N, 0.5);
}

TEST_F(FirmwareNodeTest, HeartbeatEveryCycleStatusEveryHundredAndCommandsInIdOrder) {
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  int status_count = 0;
  for (int k = 0; k < 301; ++k) {
    const FirmwareOutputs o = cycle();
    ASSERT_TRUE(o.have_hb) << k;
    ASSERT_TRUE(o.have_hip && o.have_winch) << k;
    EXPECT_EQ(o.have_status, k % 100 == 0) << k;
    status_count += o.have_status ? 1 : 0;
    for (size_t i = 1; i < o.ids.size(); ++i) EXPECT_LT(o.ids[i - 1], o.ids[i]) << "arbitration order";
    EXPECT_EQ(o.hip_counter, k % 16);
    EXPECT_EQ(o.winch_counter, k % 16);
    if (k > 0) {  // the robot's receivers tolerate no loss: every frame is the next in sequence
      EXPECT_EQ(o.hip_e2e, can::E2EStatus::Ok) << k;
      EXPECT_EQ(o.winch_e2e, can::E2EStatus::Ok) << k;
    }
  }
  EXPECT_EQ(status_count, 4);
}

TEST_F(FirmwareNodeTest, StartReceivedBeforeTheSyncOfCycleKMakesCycleKTimeZero) {
  settle();
  robot.start(200.0, 0.15, 5000.0);  // on the bus before this cycle's SYNC
  FirmwareOutputs o = cycle();
  EXPECT_EQ(node.state(), NodeState::Running);
  EXPECT_EQ(node.telemetry().t_us, 0);
  EXPECT_FLOAT_EQ(node.telemetry().stiffness_setpoint_Nm_per_rad, 200.0f);  // K_low from t = 0
  ASSERT_TRUE(o.have_status);  // the result at once
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  EXPECT_EQ(o.status.state, static_cast<uint8_t>(NodeState::Running));
  o = cycle();
  EXPECT_EQ(node.telemetry().t_us, 1000);
  EXPECT_NEAR(node.telemetry().theta_d_rad, theta_d(0.001, 0.15), 1e-6);
}

TEST_F(FirmwareNodeTest, StartReceivedAfterTheSyncOfCycleKStartsAtCycleKPlusOne) {
  settle();
  robot.send_cycle();                // SYNC and feedback of cycle k ...
  robot.start(200.0, 0.15, 5000.0);  // ... then the START
  node.poll();
  node.step();
  EXPECT_EQ(node.state(), NodeState::Idle);
  FirmwareOutputs o = robot.read_outputs();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  cycle();
  EXPECT_EQ(node.state(), NodeState::Running);
  EXPECT_EQ(node.telemetry().t_us, 0);
}

TEST_F(FirmwareNodeTest, WholeTransitionFollowsTheClosedFormsAndItsPhases) {
  settle();
  const double k_low = 300.0, k_high = 4500.0, ts = 0.2;  // 8·Ts = 1.6 s, + 2 s hold
  robot.start(k_low, ts, k_high);
  int first_hold = -1, first_done = -1;
  for (int k = 0; k <= 3700; ++k) {
    // A hip that lags the trajectory a little, so the PD's both terms are exercised.
    const double t = k * 1e-3;
    robot.hip_angle_rad = theta_d(t - 0.01, ts);
    robot.hip_velocity_rad_s = 0.3 * std::sin(10 * t);
    const FirmwareOutputs o = cycle();
    const FirmwareTelemetry& tm = node.telemetry();
    ASSERT_EQ(tm.t_us, int64_t{1000} * k);
    if (first_hold < 0 && tm.state == NodeState::Hold) first_hold = k;
    if (first_done < 0 && tm.state == NodeState::Done) first_done = k;
    const double th = tm.state == NodeState::Done ? kThetaMax : theta_d(t, ts);
    const double kp = tm.state == NodeState::Done ? k_high : stiffness(t, k_low, k_high, ts);
    ASSERT_NEAR(tm.theta_d_rad, th, 2e-6) << k;
    ASSERT_NEAR(tm.stiffness_setpoint_Nm_per_rad, kp, 2e-3 * k_high / 1000) << k;
    ASSERT_NEAR(tm.tension_setpoint_N, tension_for(kp), 2e-3) << k;
    ASSERT_NEAR(o.winch_tension_N, tension_for(kp), 0.5) << k;  // PI on a quantised ideal winch
    const double tau = -1000.0 * (robot.decoded_angle() - th) - 5.0 * robot.decoded_velocity();
    ASSERT_NEAR(o.hip_torque_Nm, tau, kTorqueTol_Nm) << k;
    ASSERT_EQ(o.hip_enable, 1);
  }
  EXPECT_EQ(first_hold, 1600);
  EXPECT_EQ(first_done, 3600);
}

TEST_F(FirmwareNodeTest, RefusedStartsReportTheirCodeAndChangeNothing) {
  settle();
  struct Case {
    uint16_t k_low_raw, ts_raw, k_high_raw;
    CmdResult expected;
  };
  const Case cases[] = {
      {2000, 9, 50000, CmdResult::TsOutOfRange},     // Ts 0.009 s
      {2000, 60001, 50000, CmdResult::TsOutOfRange},  // Ts 60.001 s
      {999, 150, 50000, CmdResult::KLowOutOfRange},   // 99.9 N·m/rad: below the table
      {50001, 150, 50000, CmdResult::KLowOutOfRange},
      {2000, 150, 50001, CmdResult::KHighOutOfRange},
      {2000, 150, 999, CmdResult::KHighOutOfRange},
  };
  for (const Case& c : cases) {
    robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, c.k_low_raw, c.ts_raw, c.k_high_raw);
    const FirmwareOutputs o = cycle();
    ASSERT_TRUE(o.have_status);
    EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(c.expected)) << c.k_low_raw << " " << c.ts_raw;
    EXPECT_EQ(o.status.state, static_cast<uint8_t>(NodeState::Idle));
    EXPECT_EQ(node.telemetry().last_cmd_result, c.expected);
    for (int i = 0; i < 3; ++i) cycle();
    EXPECT_EQ(node.state(), NodeState::Idle);
    EXPECT_FLOAT_EQ(node.telemetry().stiffness_setpoint_Nm_per_rad, 5000.0f);
    EXPECT_FLOAT_EQ(node.telemetry().theta_d_rad, 0.0f);
  }
  // The limits themselves are accepted.
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, 1000, 10, 50000);
  EXPECT_EQ(cycle().status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
}

TEST_F(FirmwareNodeTest, StartBeforeTheRobotIsHeardIsWrongStateAndOutsideIdleNotArmed) {
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.start(200, 0.15, 5000);  // nothing heard from the robot yet
  node.poll();
  EXPECT_EQ(node.telemetry().last_cmd_result, CmdResult::WrongState);
  cycles(3);
  robot.start(200, 0.15, 5000);
  cycle();
  ASSERT_EQ(node.state(), NodeState::Running);
  robot.arm();  // no arming while running ...
  node.poll();
  EXPECT_EQ(node.telemetry().last_cmd_result, CmdResult::WrongState);
  robot.start(200, 0.15, 5000, /*arm_first=*/false);  // ... so a second Start is not armed
  const FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::NotArmed));
  EXPECT_EQ(node.state(), NodeState::Running);
}

TEST_F(FirmwareNodeTest, UnknownCommandAndNoneCommand) {
  settle();
  robot.host_command(9);
  FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::UnknownCommand));
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE);  // asks for a status frame only
  o = cycle();
  ASSERT_TRUE(o.have_status);
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::UnknownCommand));
  EXPECT_EQ(node.state(), NodeState::Idle);
}

TEST_F(FirmwareNodeTest, HostCommandsFailingE2EAreRejectedCountedAndIgnored) {
  settle();
  CanFrame bad_crc = robot.host_frame(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE, 0, 0, 0);
  bad_crc.data[0] = static_cast<uint8_t>(bad_crc.data[0] ^ 0x01);
  ASSERT_EQ(bus.port(1).send(bad_crc), CanStatus::Ok);
  cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 1u);

  const CanFrame good = robot.host_frame(TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE, 0, 0, 0);
  ASSERT_EQ(bus.port(1).send(good), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(good), CanStatus::Ok);  // the same frame again: Repeated
  cycle();
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 2u);
  EXPECT_EQ(node.telemetry().host_commands, 1u);

  robot.host_frame(0, 0, 0, 0);  // three frames the firmware never sees: counter jumps by 4
  robot.host_frame(0, 0, 0, 0);
  robot.host_frame(0, 0, 0, 0);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);  // WrongSequence: rejected (and resynchronised)
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 3u);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  const FirmwareOutputs o = cycle();
  EXPECT_EQ(node.state(), NodeState::Fault);
  EXPECT_EQ(o.status.rx_rejected, 3);
}

TEST_F(FirmwareNodeTest, UnknownIdsAndWrongDlcAreCountedAndReported) {
  settle();
  CanFrame unknown;
  unknown.id = 0x555;
  unknown.dlc = 8;
  ASSERT_EQ(bus.port(1).send(unknown), CanStatus::Ok);
  CanFrame short_hip = testing::frame_of(can::meta::kHipFb);
  short_hip.dlc = 7;
  ASSERT_EQ(bus.port(1).send(short_hip), CanStatus::Ok);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE);  // for a status frame
  const FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.rx_unknown, 1);
  EXPECT_EQ(o.status.rx_rejected, 1);
  EXPECT_EQ(node.telemetry().rx.rejected_dlc, 1u);
  EXPECT_EQ(node.state(), NodeState::Idle);
}

// The fault reactions as seen on the bus (fault_reaction.hpp): heartbeats go on with the fault bit, the trunk
// stiff at K_high. The hip loop lost: the drive's quick stop, no torque.
void expect_common_fault_outputs(const FirmwareOutputs& o) {
  ASSERT_TRUE(o.have_hip && o.have_winch && o.have_hb);
  EXPECT_NEAR(o.winch_tension_N, tension_for(5000.0), 0.05);  // K_high
  EXPECT_EQ(o.winch_enable, 1);
  EXPECT_EQ(o.hb.fault, 1);
  EXPECT_EQ(o.hb.nmt_state, TRUNK_CAN_HB_FW_NMT_STATE_OPERATIONAL_CHOICE);  // heartbeats go on
}
void expect_quick_stop_outputs(const FirmwareOutputs& o) {
  expect_common_fault_outputs(o);
  EXPECT_EQ(o.hip_torque_Nm, 0.0f);
  EXPECT_EQ(o.hip_enable, 0);
  EXPECT_EQ(o.hip_quick_stop, 1);
}
// The hip loop intact: the hip is kept (enabled, under the PD), never dropped.
void expect_hip_kept_outputs(const FirmwareOutputs& o) {
  expect_common_fault_outputs(o);
  EXPECT_EQ(o.hip_enable, 1);
  EXPECT_EQ(o.hip_quick_stop, 0);
}

TEST_F(FirmwareNodeTest, MissingSyncFaultsAfterTheTimeoutIntoTheDrivesQuickStop) {
  settle();
  robot.start(200, 0.15, 5000);
  cycles(100);
  ASSERT_EQ(node.state(), NodeState::Running);
  robot.send_sync = false;
  for (int k = 1; k < 10; ++k) {
    cycle();
    ASSERT_EQ(node.state(), NodeState::Running) << k;
  }
  FirmwareOutputs o = cycle();  // the 10th cycle without SYNC
  EXPECT_EQ(node.state(), NodeState::Fault);
  expect_quick_stop_outputs(o);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcyHeartbeatTimeout);
  EXPECT_EQ(o.emcy.fault_flags, kFaultSyncTimeout);
  EXPECT_EQ(o.emcy.detail, kFaultSyncTimeout);
  EXPECT_NE(o.emcy.error_register & kErrorRegisterCommunication, 0);
  ASSERT_TRUE(o.have_status);  // a new fault is reported at once
  EXPECT_EQ(o.status.state, static_cast<uint8_t>(NodeState::Fault));
  EXPECT_EQ(o.status.fault_flags, kFaultSyncTimeout);
  for (int k = 0; k < 50; ++k) {
    o = cycle();
    expect_quick_stop_outputs(o);
    EXPECT_FALSE(o.have_emcy);  // nothing new
  }
}

TEST_F(FirmwareNodeTest, EachMissingSensorFaultsWithItsFlag) {
  struct Case {
    bool FakeRobot::*field;
    FaultFlags flag;
    int timeout;
  };
  const Case cases[] = {{&FakeRobot::send_hip, kFaultHipFbTimeout, 10},
                        {&FakeRobot::send_winch, kFaultWinchFbTimeout, 10},
                        {&FakeRobot::send_posture, kFaultPostureTimeout, 50}};
  for (const Case& c : cases) {
    InMemoryBus b({2, 64, 0});
    FakeRobot r(b.port(1));
    FirmwareNode n(testing::relaxed_config(), b.port(0));
    ASSERT_TRUE(n.init(testing::kTestBootNonce));
    auto one = [&] {
      r.send_cycle();
      n.poll();
      n.step();
      return r.read_outputs();
    };
    for (int i = 0; i < 20; ++i) one();
    r.*(c.field) = false;
    // POSTURE_1 comes every 10th cycle; its last one was at cycle 10 of 0..19.
    const int faults_at = c.flag == kFaultPostureTimeout ? c.timeout - 9 : c.timeout;
    for (int k = 1; k < faults_at; ++k) {
      one();
      ASSERT_EQ(n.state(), NodeState::Idle) << c.flag << " " << k;
    }
    const FirmwareOutputs o = one();
    EXPECT_EQ(n.state(), NodeState::Fault) << c.flag;
    EXPECT_EQ(n.telemetry().fault_flags, c.flag);
    if (hip_loop_lost(c.flag)) {
      expect_quick_stop_outputs(o);
      EXPECT_EQ(n.telemetry().reaction, FaultReactionKind::DriveQuickStop) << c.flag;
    } else {  // the winch's or the posture's feedback: the hip holds the four-legged posture
      expect_hip_kept_outputs(o);
      EXPECT_EQ(n.telemetry().reaction, FaultReactionKind::HoldFourLegs) << c.flag;
    }
    EXPECT_EQ(o.status.fault_flags, c.flag);
    EXPECT_EQ(o.emcy.error_code, kEmcyHeartbeatTimeout);
  }
}

TEST_F(FirmwareNodeTest, FaultsResetOnceTheRobotIsBackAndReturnIfItIsNot) {
  settle();
  robot.send_sync = false;
  cycles(10);
  ASSERT_EQ(node.state(), NodeState::Fault);
  // Reset while SYNC is still missing: Idle, then the watchdog fires again after its timeout.
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  EXPECT_EQ(node.state(), NodeState::Idle);
  cycles(8);
  EXPECT_EQ(node.state(), NodeState::Idle);
  cycles(1);
  EXPECT_EQ(node.state(), NodeState::Fault);
  // The robot is back: a reset sticks, the EMCY says "error reset", the status shows no fault.
  robot.send_sync = true;
  cycles(250);  // past the EMCY inhibit time of the second fault's EMCY (sent at cycle ~110)
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  o = cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcyErrorReset);
  EXPECT_EQ(o.emcy.fault_flags, 0);
  EXPECT_EQ(o.emcy.error_register, 0);
  EXPECT_EQ(o.status.fault_flags, 0);
  EXPECT_EQ(o.hb.fault, 0);
  cycles(100);
  EXPECT_EQ(node.state(), NodeState::Idle);
}

TEST_F(FirmwareNodeTest, AbortDuringTheSwingReturnsToFourLegsAtOnce) {
  settle();
  robot.start(200, 0.15, 5000);
  cycles(50);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  const FirmwareOutputs o = cycle();
  EXPECT_EQ(node.state(), NodeState::Fault);
  expect_hip_kept_outputs(o);  // an abort leaves the hip's loop intact: in the swing, back to four legs
  EXPECT_EQ(node.telemetry().reaction, FaultReactionKind::ReturnToFourLegs);
  EXPECT_EQ(o.emcy.error_code, kEmcyDeviceSpecificAbort);
  EXPECT_EQ(o.status.fault_flags, kFaultHostAbort);
}

TEST_F(FirmwareNodeTest, DriveAndWinchFaultsFromFeedbackOrEmergencyFrames) {
  settle();
  robot.drive_state = TRUNK_CAN_HIP_FB_DRIVE_STATE_FAULT_CHOICE;
  FirmwareOutputs o = cycle();
  EXPECT_EQ(node.state(), NodeState::Fault);
  EXPECT_EQ(node.telemetry().fault_flags, kFaultHipDrive);
  EXPECT_EQ(o.emcy.error_code, kEmcyExternalError);
  expect_quick_stop_outputs(o);

  InMemoryBus b({2, 64, 0});
  FakeRobot r(b.port(1));
  FirmwareNode n(testing::relaxed_config(), b.port(0));
  ASSERT_TRUE(n.init(testing::kTestBootNonce));
  trunk_can_emcy_winch_t e{};
  e.error_code = 0x2310;  // e.g. winch motor over-current
  CanFrame f = testing::frame_of(can::meta::kEmcyWinch);
  trunk_can_emcy_winch_pack(f.data, &e, 8);
  ASSERT_EQ(b.port(1).send(f), CanStatus::Ok);
  n.poll();
  EXPECT_EQ(n.state(), NodeState::Fault);
  EXPECT_EQ(n.telemetry().fault_flags, kFaultWinch);
}

TEST_F(FirmwareNodeTest, EmergencyFramesRespectTheInhibitTimeWithoutLosingNews) {
  settle();
  robot.drive_state = TRUNK_CAN_HIP_FB_DRIVE_STATE_FAULT_CHOICE;
  FirmwareOutputs o = cycle();
  ASSERT_TRUE(o.have_emcy);
  robot.send_winch = false;  // a second, different fault 10 cycles later
  int second_at = -1;
  for (int k = 1; k <= 150; ++k) {
    o = cycle();
    if (o.have_emcy) {
      EXPECT_EQ(second_at, -1) << "one EMCY for the second fault";
      second_at = k;
      EXPECT_EQ(o.emcy.error_code, kEmcyHeartbeatTimeout);
      EXPECT_EQ(o.emcy.detail, kFaultWinchFbTimeout);
      EXPECT_EQ(o.emcy.fault_flags, kFaultHipDrive | kFaultWinchFbTimeout);
    }
  }
  EXPECT_EQ(second_at, 100);  // the fault came at cycle 10, the inhibit time ended at 100
}

TEST(FirmwareNodeConfig, AnInvalidCalibrationFaultsAtInitAndCannotBeReset) {
  FirmwareConfig cfg = testing::relaxed_config();
  cfg.calibration_stiffness_Nm_per_rad[1] = 50.0f;  // decreasing: not monotonic
  InMemoryBus bus({2, 64, 0});
  FakeRobot robot(bus.port(1));
  FirmwareNode node(cfg, bus.port(0));
  EXPECT_FALSE(node.init(testing::kTestBootNonce));
  EXPECT_EQ(node.state(), NodeState::Fault);
  EXPECT_EQ(node.telemetry().config_error, ConfigError::Calibration);
  EXPECT_EQ(node.telemetry().calibration_status, CalibrationStatus::NotMonotonic);
  robot.send_cycle();
  node.poll();
  node.step();
  FirmwareOutputs o = robot.read_outputs();
  expect_quick_stop_outputs(o);
  ASSERT_TRUE(o.have_emcy);
  EXPECT_EQ(o.emcy.error_code, kEmcySoftwareConfig);
  EXPECT_EQ(o.status.fault_flags, kFaultConfigInvalid);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  robot.send_cycle();
  node.poll();
  node.step();
  o = robot.read_outputs();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::WrongState));
  EXPECT_EQ(node.state(), NodeState::Fault);
}

TEST(FirmwareNodeConfig, StartRangeFollowsTheConfiguredCalibrationTable) {
  FirmwareConfig cfg = testing::relaxed_config();
  cfg.calibration_points = 3;
  const float t[] = {100.0f, 1000.0f, 3000.0f};
  const float k[] = {500.0f, 2000.0f, 6000.0f};
  for (int i = 0; i < 3; ++i) {
    cfg.calibration_tension_N[i] = t[i];
    cfg.calibration_stiffness_Nm_per_rad[i] = k[i];
  }
  InMemoryBus bus({2, 64, 0});
  FakeRobot robot(bus.port(1));
  FirmwareNode node(cfg, bus.port(0));
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  auto one = [&] {
    robot.send_cycle();
    node.poll();
    node.step();
    return robot.read_outputs();
  };
  one();
  // K_high default 5000 lies on the second segment: T = 1000 + (5000-2000)/(4000/2000) = 2500 N.
  EXPECT_NEAR(node.telemetry().tension_setpoint_N, 2500.0f, 1e-3f);
  robot.start(400, 0.1, 6000);  // 400 < 500: outside this table
  EXPECT_EQ(one().status.cmd_result, static_cast<uint8_t>(CmdResult::KLowOutOfRange));
  robot.start(500, 0.1, 6000);
  EXPECT_EQ(one().status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  EXPECT_NEAR(node.telemetry().tension_setpoint_N, 100.0f, 1e-3f);  // K_low 500 -> 100 N
}

TEST(FirmwareNodeConfig, TorqueLimitClipsTheHipCommand) {
  FirmwareConfig cfg = testing::relaxed_config();
  cfg.hip_pd.torque_limit_Nm = 50.0f;
  InMemoryBus bus({2, 64, 0});
  FakeRobot robot(bus.port(1));
  FirmwareNode node(cfg, bus.port(0));
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.hip_angle_rad = 0.2;  // PD: -200 N·m
  robot.send_cycle();
  node.poll();
  node.step();
  const FirmwareOutputs o = robot.read_outputs();
  EXPECT_NEAR(o.hip_torque_Nm, -50.0f, 0.05f);
  EXPECT_TRUE(node.telemetry().hip_torque_saturated);
}

TEST(FirmwareNodeConfig, TorqueBeyondWhatHipCmdCarriesIsClampedAndCounted) {
  InMemoryBus bus({2, 64, 0});
  FakeRobot robot(bus.port(1));
  FirmwareNode node(testing::relaxed_config(), bus.port(0));
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.hip_angle_rad = -80.0;  // PD: +80000 N·m, far beyond the ±3276.7 N·m of the frame
  robot.send_cycle();
  node.poll();
  node.step();
  FirmwareOutputs o = robot.read_outputs();
  EXPECT_NEAR(o.hip_torque_Nm, 3276.7f, 0.05f);
  EXPECT_EQ(node.telemetry().hip_torque_clamped, 1u);
  robot.hip_angle_rad = 80.0;
  robot.send_cycle();
  node.poll();
  node.step();
  o = robot.read_outputs();
  EXPECT_NEAR(o.hip_torque_Nm, -3276.8f, 0.05f);
  EXPECT_EQ(node.telemetry().hip_torque_clamped, 2u);
}

TEST_F(FirmwareNodeTest, CycleReadyNeedsSyncThenBothFeedbacksAfterIt) {
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  EXPECT_FALSE(node.cycle_ready());
  robot.send_sync = false;
  robot.send_cycle();  // feedback without SYNC
  node.poll();
  EXPECT_FALSE(node.cycle_ready());
  robot.send_sync = true;
  robot.send_hip = robot.send_winch = false;
  robot.send_cycle();  // SYNC alone
  node.poll();
  EXPECT_FALSE(node.cycle_ready());
  robot.send_sync = false;
  robot.send_hip = true;
  robot.send_cycle();
  node.poll();
  EXPECT_FALSE(node.cycle_ready());  // HIP_FB but no WINCH_FB yet
  robot.send_hip = false;
  robot.send_winch = true;
  robot.send_cycle();
  node.poll();
  EXPECT_TRUE(node.cycle_ready());
  node.step();
  EXPECT_FALSE(node.cycle_ready());  // consumed
}

TEST_F(FirmwareNodeTest, LockstepLoopAnswersEverySyncWithOneSetOfCommands) {
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.send_cycle();
  node.poll();
  ASSERT_TRUE(node.cycle_ready());
  node.step();
  robot.read_outputs();
  robot.start(500, 0.05, 5000);
  for (int k = 0; k < 2500; ++k) {  // 8·Ts + hold = 2.4 s
    robot.send_cycle();
    int steps = 0;
    for (int spins = 0; spins < 3; ++spins) {  // the trunk-fw loop: poll, step when ready
      node.poll();
      if (node.cycle_ready()) {
        node.step();
        ++steps;
      }
    }
    ASSERT_EQ(steps, 1) << k;
    const FirmwareOutputs o = robot.read_outputs();
    ASSERT_TRUE(o.have_hip && o.have_winch && o.have_hb) << k;
  }
  EXPECT_EQ(node.state(), NodeState::Done);
  EXPECT_EQ(node.telemetry().cycle, 2501u);
}

// A port that returns a scripted sequence of statuses.
class ScriptedPort final : public CanPort {
 public:
  CanStatus script[8] = {};
  int length = 0;
  int next = 0;
  int sends = 0;
  CanStatus send_status = CanStatus::Ok;
  CanStatus send(const CanFrame&) override {
    ++sends;
    return send_status;
  }
  CanStatus receive(CanFrame& out) override {
    if (next >= length) return CanStatus::WouldBlock;
    out = CanFrame{};
    out.id = 0x555;
    return script[next++];
  }
};

TEST(FirmwareNodePort, PollCountsBusErrorsAndInvalidFramesAndStopsWhenClosed) {
  ScriptedPort port;
  port.script[0] = CanStatus::BusError;
  port.script[1] = CanStatus::InvalidFrame;
  port.script[2] = CanStatus::Ok;  // an unknown id
  port.script[3] = CanStatus::Closed;
  port.script[4] = CanStatus::Ok;  // never reached
  port.length = 5;
  FirmwareNode node(testing::relaxed_config(), port);
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  EXPECT_EQ(node.poll(), 1u);
  EXPECT_EQ(node.telemetry().rx.bus_errors, 1u);
  EXPECT_EQ(node.telemetry().rx.rejected_invalid, 1u);
  EXPECT_EQ(node.telemetry().rx.rejected, 1u);
  EXPECT_EQ(node.telemetry().rx.unknown, 1u);
}

TEST(FirmwareNodePort, PollIsBoundedOnAPortThatNeverRunsDry) {
  struct Endless final : CanPort {
    int calls = 0;
    CanStatus send(const CanFrame&) override { return CanStatus::Ok; }
    CanStatus receive(CanFrame& out) override {
      ++calls;
      out = CanFrame{};
      out.id = 0x555;
      return CanStatus::Ok;
    }
  } endless;
  FirmwareNode node(testing::relaxed_config(), endless);
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  EXPECT_EQ(node.poll(), FirmwareNode::kMaxFramesPerPoll);
  EXPECT_EQ(endless.calls, static_cast<int>(FirmwareNode::kMaxFramesPerPoll));
}

TEST(FirmwareNodePort, SendFailuresAreCountedNotFatal) {
  ScriptedPort port;
  port.send_status = CanStatus::WouldBlock;
  FirmwareNode node(testing::relaxed_config(), port);
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  node.step();
  EXPECT_EQ(node.telemetry().tx.failed, 5u);  // FW_STATUS, HIP_CMD, WINCH_CMD, FW_AUTH, HB_FW
  EXPECT_EQ(node.telemetry().tx.last_failure, CanStatus::WouldBlock);
  EXPECT_EQ(node.telemetry().tx.frames, 0u);
}

}  // namespace
}  // namespace trunk::fw
