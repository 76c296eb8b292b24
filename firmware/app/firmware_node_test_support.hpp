// Test support for FirmwareNode tests: the robot's and the host's side of the bus, written with the
// generated codec (the protocol's, not the node's code) so the tests check the node from outside.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "app/command_authenticator.hpp"
#include "app/firmware_config.hpp"
#include "e2e/e2e.hpp"
#include "hal/in_memory_bus.hpp"
#include "testing/protocol_frames.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::fw::testing {

namespace meta = can::meta;

// The boot nonce the tests give FirmwareNode::init() (the FakeRobot's host signs under it).
inline constexpr uint32_t kTestBootNonce = 0x5EED0001u;

// The default configuration with the hip reading's plausibility checks opened up (no bound, no jump
// limit, no stuck check), the torque check off and no minimum interval between host commands: for tests of the
// control law and the protocol that set readings and send commands freely. The checks themselves are
// tested with the default configuration (fault_monitor_test.cpp, firmware_node_fault_test.cpp).
inline FirmwareConfig relaxed_config() {
  FirmwareConfig c;
  const float inf = std::numeric_limits<float>::infinity();
  c.monitor.hip_angle_bound_rad = inf;
  c.monitor.hip_velocity_bound_rad_s = inf;
  c.monitor.hip_jump_tolerance_rad = inf;
  c.monitor.torque_fault_cycles = 0;
  c.monitor.stuck_travel_rad = 0.0f;
  c.host_cmd_min_interval_cycles = 0;
  return c;
}

// The firmware's frames of one cycle, decoded.
struct FirmwareOutputs {
  bool have_hip = false, have_winch = false, have_hb = false, have_status = false, have_emcy = false;
  float hip_torque_Nm = 0.0f;
  uint8_t hip_enable = 0;
  uint8_t hip_quick_stop = 0;
  uint8_t hip_counter = 0;
  can::E2EStatus hip_e2e = can::E2EStatus::Initial;
  float winch_tension_N = 0.0f;
  uint8_t winch_enable = 0;
  uint8_t winch_counter = 0;
  can::E2EStatus winch_e2e = can::E2EStatus::Initial;
  trunk_can_hb_fw_t hb{};
  trunk_can_fw_status_t status{};
  trunk_can_emcy_fw_t emcy{};
  bool have_auth = false;
  trunk_can_fw_auth_t auth{};
  std::vector<uint32_t> ids;  // in arrival order
};

// Plays the hip drive, the winch and the posture sensors (and the host, for commands).
class FakeRobot {
 public:
  explicit FakeRobot(InMemoryBus::Port& port) : port_(port) {}

  // What the robot will report at the next SYNC.
  double hip_angle_rad = 0.0;
  double hip_velocity_rad_s = 0.0;
  uint8_t drive_state = TRUNK_CAN_HIP_FB_DRIVE_STATE_ENABLED_CHOICE;
  uint8_t winch_state = TRUNK_CAN_WINCH_FB_WINCH_STATE_ENABLED_CHOICE;
  bool ideal_winch = true;        // reports the last tension command as measured
  bool ideal_drive = true;        // reports the last torque command as its measured torque
  double tension_N = 0.0;         // reported when !ideal_winch
  bool send_sync = true, send_hip = true, send_winch = true, send_posture = true;
  // Faults the fake can play: HIP_FB with the previous alive counter again, the angle's "no valid
  // reading" marker, one bit of WINCH_FB flipped after its CRC (-1: none).
  bool repeat_hip_counter = false;
  bool hip_angle_invalid = false;
  int flip_winch_bit = -1;

  // Raw values last put on the wire (what the firmware decodes).
  int32_t last_angle_raw = 0;
  int16_t last_velocity_raw = 0;

  void send_cycle() {
    if (send_sync) {
      trunk_can_sync_t s{sync_counter_++};
      ASSERT_EQ(port_.send(sync_frame(s)), CanStatus::Ok);
    }
    if (send_hip) {
      trunk_can_hip_fb_t h{};
      h.angle = trunk_can_hip_fb_angle_encode(static_cast<float>(hip_angle_rad));
      h.velocity = trunk_can_hip_fb_velocity_encode(static_cast<float>(hip_velocity_rad_s));
      h.drive_state = drive_state;
      // An ideal drive measures the torque it applied: the last command (zero when disabled).
      h.torque = trunk_can_hip_fb_torque_encode(static_cast<float>(ideal_drive ? last_hip_torque_cmd_Nm_ : 0.0));
      if (repeat_hip_counter) --hip_alive_;
      h.alive_counter = static_cast<uint8_t>(hip_alive_++ & 0xF);
      if (hip_angle_invalid) h.angle = -(1 << 23);
      last_angle_raw = h.angle;
      last_velocity_raw = h.velocity;
      ASSERT_EQ(port_.send(hip_fb_frame(h)), CanStatus::Ok);
    }
    if (send_winch) {
      trunk_can_winch_fb_t w{};
      const double t = ideal_winch ? last_tension_cmd_N_ : tension_N;
      w.tension = trunk_can_winch_fb_tension_encode(static_cast<float>(t));
      w.winch_state = winch_state;
      w.alive_counter = static_cast<uint8_t>(winch_alive_++ & 0xF);
      CanFrame f = winch_fb_frame(w);
      if (flip_winch_bit >= 0) f.data[flip_winch_bit / 8] = static_cast<uint8_t>(f.data[flip_winch_bit / 8] ^ (1u << (flip_winch_bit % 8)));
      ASSERT_EQ(port_.send(f), CanStatus::Ok);
    }
    if (send_posture && cycle_ % 10 == 0) {
      ASSERT_EQ(port_.send(posture_1_frame(trunk_can_posture_1_t{})), CanStatus::Ok);
    }
    ++cycle_;
  }

  // The hip angle/velocity as the firmware decodes them.
  float decoded_angle() const { return trunk_can_hip_fb_angle_decode(last_angle_raw); }
  float decoded_velocity() const { return trunk_can_hip_fb_velocity_decode(last_velocity_raw); }

  // The host plays an operator who means it: a Start or ResetFaults goes out after an Arm, and every
  // Arm, Start and ResetFaults with its HOST_AUTH (signed with `key` under `boot_nonce`), back to back
  // (a configuration with a minimum interval between commands refuses the second as TooFast).
  // `authenticate = false` sends the bare HOST_CMD, as a host without the key would.
  bool authenticate = true;
  uint32_t boot_nonce = kTestBootNonce;
  crypto::AesKey key = kTestKey;
  std::vector<CanFrame>* host_log = nullptr;  // when set, every host frame sent (a recording of the session)

  // A host command with valid E2E protection (counter of the host's own stream); a Start or ResetFaults
  // after an Arm, both signed (see above).
  void host_command(uint8_t command, uint16_t k_low_raw = 0, uint16_t ts_raw = 0, uint16_t k_high_raw = 0) {
    const bool needs_arm = command == TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE ||
                           command == TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE;
    if (authenticate && needs_arm) arm();
    if (authenticate && (needs_arm || command == TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE)) {
      signed_command(command, k_low_raw, ts_raw, k_high_raw);
    } else {
      send_host(host_frame(command, k_low_raw, ts_raw, k_high_raw));
    }
  }
  void arm() { signed_command(TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE); }
  // The HOST_CMD and its HOST_AUTH, without an Arm before it.
  void signed_command(uint8_t command, uint16_t k_low_raw = 0, uint16_t ts_raw = 0, uint16_t k_high_raw = 0) {
    const CanFrame cmd = host_frame(command, k_low_raw, ts_raw, k_high_raw);
    send_host(cmd);
    send_host(host_auth_frame(cmd, ++freshness_));
  }
  void send_host(const CanFrame& f) {
    if (host_log != nullptr) host_log->push_back(f);
    ASSERT_EQ(port_.send(f), CanStatus::Ok);
  }
  // A host that (re)starts, or shares the robot with another, continues from the firmware's counter.
  void resync(const trunk_can_fw_auth_t& auth) {
    boot_nonce = auth.boot_nonce;
    if (auth.freshness > freshness_) freshness_ = auth.freshness;
  }
  // HOST_AUTH for `cmd` with the given counter, as the host makes it.
  CanFrame host_auth_frame(const CanFrame& cmd, uint32_t freshness) const {
    return testing::host_auth_frame(cmd, key, boot_nonce, freshness);
  }
  uint32_t freshness() const { return freshness_; }
  CanFrame host_frame(uint8_t command, uint16_t k_low_raw, uint16_t ts_raw, uint16_t k_high_raw) {
    trunk_can_host_cmd_t c{};
    c.command = command;
    c.k_low = k_low_raw;
    c.ts = ts_raw;
    c.k_high = k_high_raw;
    c.alive_counter = host_counter_;
    host_counter_ = static_cast<uint8_t>((host_counter_ + 1) & 0xF);
    return host_cmd_frame(c);
  }
  // A Start after an Arm (arm_first), or the signed Start alone (the Arm sent earlier, as a configuration
  // with a minimum interval between commands needs).
  void start(double k_low, double ts_s, double k_high, bool arm_first = true) {
    const auto k_low_raw = static_cast<uint16_t>(std::lround(k_low * 10));
    const auto ts_raw = static_cast<uint16_t>(std::lround(ts_s * 1000));
    const auto k_high_raw = static_cast<uint16_t>(std::lround(k_high * 10));
    if (arm_first) {
      host_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, k_low_raw, ts_raw, k_high_raw);
    } else {
      signed_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, k_low_raw, ts_raw, k_high_raw);
    }
  }

  // Reads everything the firmware sent since the last call.
  FirmwareOutputs read_outputs() {
    FirmwareOutputs o;
    CanFrame f;
    while (port_.receive(f) == CanStatus::Ok) {
      o.ids.push_back(f.id);
      if (f.id == meta::kHipCmd.frame_id) {
        trunk_can_hip_cmd_t h;
        EXPECT_EQ(f.dlc, meta::kHipCmd.dlc);
        trunk_can_hip_cmd_unpack(&h, f.data, f.dlc);
        o.have_hip = true;
        o.hip_torque_Nm = trunk_can_hip_cmd_torque_cmd_decode(h.torque_cmd);
        o.hip_enable = h.enable;
        o.hip_quick_stop = h.quick_stop;
        o.hip_counter = h.alive_counter;
        o.hip_e2e = hip_rx_.check(f.data, f.dlc);
        last_hip_torque_cmd_Nm_ = h.enable ? o.hip_torque_Nm : 0.0;
      } else if (f.id == meta::kWinchCmd.frame_id) {
        trunk_can_winch_cmd_t w;
        EXPECT_EQ(f.dlc, meta::kWinchCmd.dlc);
        trunk_can_winch_cmd_unpack(&w, f.data, f.dlc);
        o.have_winch = true;
        o.winch_tension_N = trunk_can_winch_cmd_tension_cmd_decode(w.tension_cmd);
        o.winch_enable = w.enable;
        o.winch_counter = w.alive_counter;
        o.winch_e2e = winch_rx_.check(f.data, f.dlc);
        last_tension_cmd_N_ = o.winch_tension_N;
      } else if (f.id == meta::kHbFw.frame_id) {
        EXPECT_EQ(f.dlc, meta::kHbFw.dlc);
        trunk_can_hb_fw_unpack(&o.hb, f.data, f.dlc);
        o.have_hb = true;
      } else if (f.id == meta::kFwStatus.frame_id) {
        EXPECT_EQ(f.dlc, meta::kFwStatus.dlc);
        trunk_can_fw_status_unpack(&o.status, f.data, f.dlc);
        o.have_status = true;
      } else if (f.id == meta::kEmcyFw.frame_id) {
        EXPECT_EQ(f.dlc, meta::kEmcyFw.dlc);
        trunk_can_emcy_fw_unpack(&o.emcy, f.data, f.dlc);
        o.have_emcy = true;
      } else if (f.id == meta::kFwAuth.frame_id) {
        EXPECT_EQ(f.dlc, meta::kFwAuth.dlc);
        trunk_can_fw_auth_unpack(&o.auth, f.data, f.dlc);
        o.have_auth = true;
      } else {
        ADD_FAILURE() << "unexpected frame id 0x" << std::hex << f.id;
      }
    }
    return o;
  }

  uint64_t cycle() const { return cycle_; }

 private:
  InMemoryBus::Port& port_;
  uint8_t sync_counter_ = 0;
  uint32_t hip_alive_ = 0;
  uint32_t winch_alive_ = 0;
  uint8_t host_counter_ = 0;
  uint32_t freshness_ = 0;
  uint64_t cycle_ = 0;
  double last_hip_torque_cmd_Nm_ = 0.0;
  double last_tension_cmd_N_ = 2000.0;  // the robot starts stiff (K_high), as the twin does
  can::E2EReceiver hip_rx_{meta::kHipCmd.e2e_data_id, meta::kHipCmd.dlc, 1};
  can::E2EReceiver winch_rx_{meta::kWinchCmd.e2e_data_id, meta::kWinchCmd.dlc, 1};
};

}  // namespace trunk::fw::testing
