// Bad-frame sweeps: every id of the DBC and unknown ones, every DLC, random payloads (fixed
// seeds). The expected verdict of each frame is worked out here from the DBC (through the
// generated meta table) and the rules of firmware_node.hpp, independently of the node's code.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "app/alive_counter_check.hpp"
#include "app/firmware_node.hpp"
#include "app/firmware_node_test_support.hpp"

namespace trunk::fw {
namespace {

namespace meta = can::meta;

class NullPort final : public CanPort {
 public:
  CanStatus send(const CanFrame& f) override {
    last_valid = is_valid_frame(f);
    ++sent;
    return CanStatus::Ok;
  }
  CanStatus receive(CanFrame&) override { return CanStatus::WouldBlock; }
  uint32_t sent = 0;
  bool last_valid = true;
};

// Frames the DBC says the firmware (node FW) sends.
bool sent_by_fw(const char* name) {
  const char* fw[] = {"EMCY_FW", "FW_STATUS", "HIP_CMD", "WINCH_CMD", "FW_AUTH", "HB_FW"};
  for (const char* n : fw) {
    if (std::strcmp(n, name) == 0) return true;
  }
  return false;
}

struct Expected {
  uint32_t frames = 0, accepted = 0, rejected_dlc = 0, rejected_e2e = 0, unknown = 0, ignored = 0;
};

void expect_counters(const FirmwareTelemetry& t, const Expected& e, const char* where) {
  ASSERT_EQ(t.rx.frames, e.frames) << where;
  ASSERT_EQ(t.rx.accepted, e.accepted) << where;
  ASSERT_EQ(t.rx.rejected_dlc, e.rejected_dlc) << where;
  ASSERT_EQ(t.rx.rejected_e2e, e.rejected_e2e) << where;
  ASSERT_EQ(t.rx.unknown, e.unknown) << where;
  ASSERT_EQ(t.rx.ignored, e.ignored) << where;
  ASSERT_EQ(t.rx.rejected, t.rx.rejected_dlc + t.rx.rejected_e2e + t.rx.rejected_invalid) << where;
  ASSERT_EQ(t.rx.frames, t.rx.accepted + t.rx.rejected + t.rx.unknown + t.rx.ignored) << where;
}

void expect_sane(const FirmwareNode& node) {
  const FirmwareTelemetry& t = node.telemetry();
  const SensorSnapshot& s = node.sensors();
  ASSERT_LE(static_cast<int>(t.state), 5);
  ASSERT_TRUE(std::isfinite(s.hip_angle_rad) && std::isfinite(s.hip_velocity_rad_s));
  ASSERT_TRUE(std::isfinite(s.tension_N) && std::isfinite(t.hip_torque_cmd_Nm));
  ASSERT_TRUE(std::isfinite(t.tension_command_N) && std::isfinite(t.theta_d_rad));
  ASSERT_GE(t.tension_command_N, 0.0f);
  ASSERT_LE(std::fabs(t.hip_torque_cmd_Nm), 3276.8f);
}

TEST(FirmwareNodeFuzz, EveryIdEveryDlcRandomPayloadsAreJudgedAsSpecifiedAndCountedConsistently) {
  NullPort port;
  FirmwareNode node(FirmwareConfig{}, port);
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  // Every E2E-protected frame the firmware receives, with its own receiver as the oracle.
  can::E2EReceiver host_oracle(meta::kHostCmd.e2e_data_id, meta::kHostCmd.dlc, meta::kHostCmd.e2e_max_delta);
  can::E2EReceiver winch_oracle(meta::kWinchFb.e2e_data_id, meta::kWinchFb.dlc, meta::kWinchFb.e2e_max_delta);
  AliveCounterCheck hip_sequence(2);  // HIP_FB: alive counter only
  auto oracle_for = [&](uint32_t id) -> can::E2EReceiver* {
    if (id == meta::kHostCmd.frame_id) return &host_oracle;
    if (id == meta::kWinchFb.frame_id) return &winch_oracle;
    return nullptr;
  };

  std::vector<uint32_t> ids;
  for (const can::MessageMeta& m : meta::kAll) ids.push_back(m.frame_id);
  const uint32_t unknown_ids[] = {0x000, 0x001, 0x07F, 0x085, 0x0A2, 0x180, 0x185, 0x201, 0x204,
                                  0x285, 0x555, 0x700, 0x705, 0x7FF, 0x800, 0x1FFFFFFF, 0xFFFFFFFF};
  for (uint32_t id : unknown_ids) {
    ASSERT_EQ(meta::find(id), nullptr) << std::hex << id;  // really not in the DBC
    ids.push_back(id);
  }
  const uint8_t dlcs[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 15, 64, 255};
  constexpr int kPayloadsPerCase = 60;

  std::mt19937 rng(0x7121C0DEu);
  std::uniform_int_distribution<int> byte(0, 255);
  Expected e;
  uint32_t n = 0;
  for (uint32_t id : ids) {
    const can::MessageMeta* m = meta::find(id);
    for (uint8_t dlc : dlcs) {
      for (int i = 0; i < kPayloadsPerCase; ++i) {
        CanFrame f;
        f.id = id;
        f.dlc = dlc;
        for (uint8_t& b : f.data) b = static_cast<uint8_t>(byte(rng));
        ++e.frames;
        if (m == nullptr) {
          ++e.unknown;
        } else if (sent_by_fw(m->name)) {
          ++e.ignored;
        } else if (dlc != m->dlc) {
          ++e.rejected_dlc;
        } else if ((oracle_for(id) != nullptr && !can::e2e_accepted(oracle_for(id)->check(f.data, dlc))) ||
                   (id == meta::kHipFb.frame_id && !hip_sequence.accept(static_cast<uint8_t>(f.data[7] >> 4)))) {
          ++e.rejected_e2e;
        } else {
          ++e.accepted;
        }
        node.on_frame(f);
        expect_counters(node.telemetry(), e, m ? m->name : "unknown id");
        if (++n % 7 == 0) {  // the control loop runs meanwhile, on whatever the frames left
          node.step();
          ASSERT_TRUE(port.last_valid);
          expect_sane(node);
        }
      }
    }
  }
  EXPECT_GT(e.accepted, 0u);
  EXPECT_GT(e.rejected_dlc, 0u);
  EXPECT_GT(e.rejected_e2e, 0u);
  for (int i = 0; i < 200; ++i) {
    node.step();
    expect_sane(node);
  }
}

// Host commands with valid E2E but random content: the CmdResult follows the rules, worked out
// from the raw wire values (Ts raw in ms: 10..60000; K raw in 0.1 N·m/rad: 1000..50000 for the
// default table).
TEST(FirmwareNodeFuzz, RandomHostCommandsGetTheResultTheRulesGive) {
  InMemoryBus bus({2, 64, 0});
  testing::FakeRobot robot(bus.port(1));
  FirmwareNode node(testing::relaxed_config(), bus.port(0));
  ASSERT_TRUE(node.init(testing::kTestBootNonce));
  robot.send_cycle();
  node.poll();
  node.step();  // the robot has been heard: START is possible

  std::mt19937 rng(424242u);
  std::uniform_int_distribution<int> raw16(0, 0xFFFF);
  std::uniform_int_distribution<int> pct(0, 99);
  const uint16_t ts_edges[] = {0, 9, 10, 11, 150, 59999, 60000, 60001, 0xFFFF};
  const uint16_t k_edges[] = {0, 999, 1000, 1001, 2000, 49999, 50000, 50001, 0xFFFF};
  auto pick = [&](const uint16_t* edges) {
    return pct(rng) < 40 ? edges[static_cast<size_t>(pct(rng)) % 9] : static_cast<uint16_t>(raw16(rng));
  };
  CmdResult last = CmdResult::Accepted;
  int accepted_starts = 0;
  for (int i = 0; i < 4000; ++i) {
    const int c = pct(rng);
    const uint8_t command = static_cast<uint8_t>(c < 60 ? 1 : c < 70 ? 0 : c < 80 ? 3 : 4 + c % 12);
    const uint16_t k_low = pick(k_edges), ts = pick(ts_edges), k_high = pick(k_edges);
    CmdResult expected = last;
    if (command == 1) {
      if (ts < 10 || ts > 60000) {
        expected = CmdResult::TsOutOfRange;
      } else if (k_low < 1000 || k_low > 50000) {
        expected = CmdResult::KLowOutOfRange;
      } else if (k_high < 1000 || k_high > 50000) {
        expected = CmdResult::KHighOutOfRange;
      } else {
        expected = CmdResult::Accepted;
      }
    } else if (command == 3) {
      expected = CmdResult::NotArmed;  // Idle: an Arm arms a Start, not a reset
    } else if (command == 4) {
      expected = CmdResult::Accepted;  // Arm in Idle
    } else if (command >= 5) {
      expected = CmdResult::UnknownCommand;
    }
    robot.host_command(command, k_low, ts, k_high);
    node.poll();
    ASSERT_EQ(node.telemetry().last_cmd_result, expected)
        << "cmd " << int(command) << " k_low " << k_low << " ts " << ts << " k_high " << k_high;
    if (command == 1 && expected == CmdResult::Accepted) {
      ++accepted_starts;
      ASSERT_TRUE(node.telemetry().state == NodeState::Idle);
      robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE);  // back to Idle, no cycle run
      robot.host_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE);
      node.poll();
      ASSERT_EQ(node.state(), NodeState::Idle);
      expected = CmdResult::Accepted;
    }
    last = expected;
    robot.read_outputs();
  }
  EXPECT_GT(accepted_starts, 100);
  EXPECT_EQ(node.telemetry().rx.rejected, 0u);
}

}  // namespace
}  // namespace trunk::fw
