// Nothing starts the robot unless its operator meant it: the node's authenticated commands and arming
// (can_protocol/README.md, "Authenticated commands and arming"), attacked from the bus as issue 20 lists:
// a Start without Arm, a recorded Arm/Start replayed (the same boot later, another boot), a forged MAC, a
// Start after the arming window, a second host with the wrong key, a burst of failures. In each the command is
// refused with its CmdResult and the robot stays in Idle, its hip held at four legs.
#include <gtest/gtest.h>

#include <vector>

#include "app/firmware_node.hpp"
#include "app/firmware_node_test_support.hpp"

namespace trunk::fw {
namespace {

using testing::FakeRobot;
using testing::FirmwareOutputs;

FirmwareConfig config_with_arm_window(uint32_t cycles) {
  FirmwareConfig c = testing::relaxed_config();
  c.arm_window_cycles = cycles;
  return c;
}

class FirmwareAuthTest : public ::testing::Test {
 protected:
  explicit FirmwareAuthTest(const FirmwareConfig& c = testing::relaxed_config()) : node(c, bus.port(0)) {}
  FirmwareOutputs cycle() {
    robot.send_cycle();
    node.poll();
    node.step();
    return robot.read_outputs();
  }
  void settle(uint32_t nonce = testing::kTestBootNonce) {
    ASSERT_TRUE(node.init(nonce));
    for (int i = 0; i < 5; ++i) cycle();
    ASSERT_EQ(node.state(), NodeState::Idle);
  }
  // The command had no effect: Idle, the PD toward four legs, nothing armed.
  void expect_refused(CmdResult result, const FirmwareOutputs& o) {
    EXPECT_EQ(node.telemetry().last_cmd_result, result) << to_string(node.telemetry().last_cmd_result);
    EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(result));
    EXPECT_EQ(node.state(), NodeState::Idle);
    EXPECT_EQ(node.telemetry().theta_d_rad, 0.0f);
    EXPECT_EQ(node.telemetry().t_us, 0);
  }
  void start_frames(uint16_t k_low_raw = 2000, uint16_t ts_raw = 150, uint16_t k_high_raw = 50000) {
    robot.signed_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, k_low_raw, ts_raw, k_high_raw);
  }

  InMemoryBus bus{{2, 64, 0}};
  FakeRobot robot{bus.port(1)};
  FirmwareNode node;
};

TEST_F(FirmwareAuthTest, AnArmedSignedStartStartsAndFwAuthTellsTheFreshness) {
  settle();
  FirmwareOutputs o = cycle();
  ASSERT_TRUE(o.have_auth || node.telemetry().cycle > 0);
  robot.arm();
  o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  ASSERT_TRUE(o.have_auth);  // sent at once after an authenticated command
  EXPECT_EQ(o.auth.boot_nonce, testing::kTestBootNonce);
  EXPECT_EQ(o.auth.freshness, 1u);
  EXPECT_EQ(o.auth.armed, 1u);
  EXPECT_EQ(o.auth.test_key, 1u);
  EXPECT_EQ(o.auth.locked_out, 0u);
  start_frames();
  o = cycle();
  EXPECT_EQ(node.state(), NodeState::Running);
  ASSERT_TRUE(o.have_auth);
  EXPECT_EQ(o.auth.freshness, 2u);
  EXPECT_EQ(o.auth.armed, 0u);  // one arming, one run
  EXPECT_EQ(node.telemetry().auth.verified, 2u);
  EXPECT_EQ(node.telemetry().auth.rejected, 0u);
}

TEST_F(FirmwareAuthTest, AStartWithoutArmIsNotArmed) {
  settle();
  start_frames();
  expect_refused(CmdResult::NotArmed, cycle());
}

TEST_F(FirmwareAuthTest, AStartWithoutItsAuthenticatorIsRefusedWhenItsWindowEnds) {
  settle();
  robot.arm();
  cycle();
  robot.authenticate = false;
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, 2000, 150, 50000);  // the bare HOST_CMD
  for (uint32_t k = 0; k < node.config().auth_pair_window_cycles; ++k) {  // HOST_AUTH may come up to here
    cycle();
    ASSERT_EQ(node.state(), NodeState::Idle);
  }
  expect_refused(CmdResult::AuthMissing, cycle());
  EXPECT_EQ(node.telemetry().auth.missing, 1u);
  // A HOST_AUTH with no command waiting: the same.
  robot.authenticate = true;
  CanFrame lone = robot.host_auth_frame(robot.host_frame(1, 2000, 150, 50000), 99);
  ASSERT_EQ(bus.port(1).send(lone), CanStatus::Ok);
  expect_refused(CmdResult::AuthMissing, cycle());
}

TEST_F(FirmwareAuthTest, ARecordedArmAndStartReplayedLaterInTheSameBootAreStale) {
  settle();
  std::vector<CanFrame> recording;
  robot.host_log = &recording;
  robot.arm();
  cycle();
  start_frames();
  cycle();
  ASSERT_EQ(node.state(), NodeState::Running);
  robot.host_log = nullptr;
  ASSERT_EQ(recording.size(), 4u);  // HOST_CMD Arm, HOST_AUTH, HOST_CMD Start, HOST_AUTH
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  cycle();
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);  // the operator: Arm + ResetFaults
  cycle();
  ASSERT_EQ(node.state(), NodeState::Idle);
  // The attacker lets the E2E counter come round to the recording's (E2E alone would then pass it).
  for (int i = 0; i < 10; ++i) robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE);
  cycle();
  for (const CanFrame& f : recording) ASSERT_EQ(bus.port(1).send(f), CanStatus::Ok);
  const FirmwareOutputs o = cycle();
  expect_refused(CmdResult::AuthStale, o);
  EXPECT_EQ(node.telemetry().rx.rejected_e2e, 0u);  // refused by the freshness, not by E2E
  EXPECT_EQ(node.telemetry().auth.stale, 2u);
  EXPECT_EQ(o.auth.armed, 0u);
}

TEST_F(FirmwareAuthTest, ARecordingOfAnotherBootFailsItsMac) {
  // The operator's session on the boot with nonce 1, recorded ...
  std::vector<CanFrame> recording;
  {
    InMemoryBus bus1{{2, 64, 0}};
    FirmwareNode earlier(testing::relaxed_config(), bus1.port(0));
    ASSERT_TRUE(earlier.init(1u));
    FakeRobot robot1(bus1.port(1));
    robot1.boot_nonce = 1u;
    robot1.host_log = &recording;
    for (int i = 0; i < 3; ++i) { robot1.send_cycle(); earlier.poll(); earlier.step(); robot1.read_outputs(); }
    robot1.start(200, 0.15, 5000);  // Arm + Start, signed under nonce 1
    robot1.send_cycle();
    earlier.poll();
    earlier.step();
    ASSERT_EQ(earlier.state(), NodeState::Running);
  }
  // ... replayed onto this boot (nonce kTestBootNonce): a freshly booted firmware accepts the first E2E
  // counter it sees, but not the MAC.
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.send_cycle();  // the robot heard (no host command yet: the replay's counters are the first)
  node.poll();
  node.step();
  robot.read_outputs();
  for (const CanFrame& f : recording) ASSERT_EQ(bus.port(1).send(f), CanStatus::Ok);
  const FirmwareOutputs o = cycle();
  expect_refused(CmdResult::AuthFailed, o);
  EXPECT_EQ(node.telemetry().auth.failed, 2u);
  EXPECT_EQ(o.auth.armed, 0u);
}

TEST_F(FirmwareAuthTest, AForgedMacAndASecondHostWithTheWrongKeyAreRefused) {
  settle();
  robot.arm();
  cycle();
  CanFrame start = robot.host_frame(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, 2000, 150, 50000);
  CanFrame auth = robot.host_auth_frame(start, 1000);
  auth.data[7] ^= 0x01;  // one bit of the MAC
  ASSERT_EQ(bus.port(1).send(start), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(auth), CanStatus::Ok);
  expect_refused(CmdResult::AuthFailed, cycle());

  FakeRobot stray(bus.port(1));  // a second host: its own E2E stream, a key of its own
  stray.key[3] ^= 0x40;
  stray.boot_nonce = node.telemetry().auth.boot_nonce;  // it heard FW_AUTH like anyone
  stray.start(200, 0.15, 5000);
  expect_refused(CmdResult::AuthFailed, cycle());
}

TEST_F(FirmwareAuthTest, AStartAfterTheArmingWindowIsNotArmed) {
  FirmwareNode short_window(config_with_arm_window(50), bus.port(0));
  ASSERT_TRUE(short_window.init(testing::kTestBootNonce));
  auto step = [&] { robot.send_cycle(); short_window.poll(); short_window.step(); return robot.read_outputs(); };
  for (int i = 0; i < 5; ++i) step();
  robot.arm();
  step();
  for (int i = 0; i < 49; ++i) step();
  const FirmwareOutputs lapsed = step();
  EXPECT_EQ(short_window.telemetry().auth.armed, false);
  EXPECT_EQ(lapsed.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));  // the Arm's, still
  robot.start(200, 0.15, 5000, /*arm_first=*/false);
  const FirmwareOutputs o = step();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::NotArmed));
  EXPECT_EQ(short_window.state(), NodeState::Idle);
}

TEST_F(FirmwareAuthTest, ABurstOfFailuresLocksOutButAbortStillStops) {
  settle();
  const crypto::AesKey right = robot.key;
  robot.key.fill(0x11);  // a host with the wrong key (on the operator's E2E stream: E2E is no obstacle)
  for (int i = 0; i < 3; ++i) {
    robot.arm();
    expect_refused(CmdResult::AuthFailed, cycle());
  }
  robot.key = right;
  robot.arm();  // the right key now: refused unverified during the lockout
  FirmwareOutputs o = cycle();
  expect_refused(CmdResult::AuthLockedOut, o);
  EXPECT_EQ(o.auth.locked_out, 1u);
  EXPECT_EQ(o.auth.auth_rejected, 4u);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  cycle();
  EXPECT_EQ(node.state(), NodeState::Fault);
  EXPECT_EQ(node.telemetry().fault_flags & kFaultHostAbort, kFaultHostAbort);
  // The lockout ends after its time; the operator's next arming verifies.
  for (uint32_t k = 0; k < node.config().auth.lockout_cycles; ++k) cycle();
  robot.arm();
  o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  EXPECT_EQ(o.auth.locked_out, 0u);
}

TEST_F(FirmwareAuthTest, AnAbortOrAFaultDisarms) {
  settle();
  robot.arm();
  ASSERT_EQ(cycle().auth.armed, 1u);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  EXPECT_EQ(cycle().auth.armed, 0u);
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);  // Arm (in Fault) + ResetFaults
  cycle();
  ASSERT_EQ(node.state(), NodeState::Idle);
  robot.arm();
  ASSERT_EQ(cycle().auth.armed, 1u);
  robot.hip_angle_invalid = true;  // a fault while armed
  FirmwareOutputs o;
  for (int i = 0; i < 3; ++i) o = cycle();
  ASSERT_EQ(node.state(), NodeState::Fault);
  EXPECT_EQ(o.auth.armed, 0u);
}

TEST_F(FirmwareAuthTest, AResetNeedsAnArmingOfItsOwnAndAHostResynchronisesFromFwAuth) {
  settle();
  robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);
  cycle();
  robot.signed_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
  cycle();
  EXPECT_EQ(node.telemetry().last_cmd_result, CmdResult::NotArmed);
  EXPECT_EQ(node.state(), NodeState::Fault);
  // The host restarts and has forgotten its counter: it starts from what FW_AUTH says.
  const FirmwareOutputs heard = cycle();
  FakeRobot restarted(bus.port(1));
  for (int i = 0; i < 2; ++i) restarted.host_frame(0, 0, 0, 0);  // its E2E counter in step (E2E resyncs on its own)
  uint32_t counter = heard.have_auth ? heard.auth.freshness : node.telemetry().auth.freshness;
  CanFrame arm = restarted.host_frame(TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE, 0, 0, 0);
  ASSERT_EQ(bus.port(1).send(arm), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(restarted.host_auth_frame(arm, counter + 1)), CanStatus::Ok);
  FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::Accepted));
  CanFrame reset = restarted.host_frame(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE, 0, 0, 0);
  ASSERT_EQ(bus.port(1).send(reset), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(restarted.host_auth_frame(reset, counter + 2)), CanStatus::Ok);
  cycle();
  EXPECT_EQ(node.state(), NodeState::Idle);
}

class FirmwareAuthDefaultConfigTest : public FirmwareAuthTest {
 protected:
  FirmwareAuthDefaultConfigTest() : FirmwareAuthTest(FirmwareConfig{}) {}
};

TEST_F(FirmwareAuthDefaultConfigTest, AStartTooSoonAfterItsArmIsTooFastAndItsAuthenticatorIsDroppedQuietly) {
  settle();
  robot.arm();
  cycle();
  start_frames();
  FirmwareOutputs o = cycle();
  EXPECT_EQ(o.status.cmd_result, static_cast<uint8_t>(CmdResult::TooFast));
  EXPECT_EQ(node.telemetry().auth.missing, 0u);
  EXPECT_EQ(node.state(), NodeState::Idle);
  for (int k = 0; k < 100; ++k) cycle();
  start_frames();
  cycle();
  EXPECT_EQ(node.state(), NodeState::Running);  // still armed, later: accepted
}

TEST(FirmwareAuthConfig, AnErasedKeyIsAConfigurationFault) {
  InMemoryBus bus{{2, 64, 0}};
  FirmwareConfig c;
  c.auth.key.fill(0xFF);
  FirmwareNode node(c, bus.port(0));
  EXPECT_FALSE(node.init(1u));
  EXPECT_EQ(node.telemetry().config_error, ConfigError::Auth);
  EXPECT_EQ(node.state(), NodeState::Fault);
}

}  // namespace
}  // namespace trunk::fw
