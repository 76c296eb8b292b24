#include "nodes/robot_nodes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "trunk_can.h"
#include "trunk_can_meta.hpp"
#include "trunk_can_reflect.hpp"

namespace trunk::sim {
namespace {

namespace meta = can::meta;
namespace reflect = can::reflect;

// A sensor saturates at the ends of its signal's range (the DBC's), as a real one does; NaN reads 0.
// Keeping the value inside the range also keeps the generated float->int conversion defined.
double saturate(const char* message, const char* signal, double value) {
  const reflect::MessageInfo* m = reflect::find_message(message);
  const reflect::SignalInfo* s = m ? reflect::find_signal(*m, signal) : nullptr;
  if (s == nullptr || std::isnan(value)) return 0.0;
  return std::clamp(value, s->minimum, s->maximum);
}

constexpr uint8_t kNmtOperational = 5;

}  // namespace

RobotNodes::RobotNodes(const RobotNodesConfig& config, fw::CanPort& port)
    : config_(config),
      port_(&port),
      hip_cmd_rx_(meta::kHipCmd.e2e_data_id, meta::kHipCmd.dlc, meta::kHipCmd.e2e_max_delta),
      winch_cmd_rx_(meta::kWinchCmd.e2e_data_id, meta::kWinchCmd.dlc, meta::kWinchCmd.e2e_max_delta),
      tension_cmd_N_(config.initial_tension_command_N) {}

void RobotNodes::send(uint32_t id, const uint8_t* data, uint8_t dlc) {
  fw::CanFrame f{};
  f.id = id;
  f.dlc = dlc;
  std::memcpy(f.data, data, dlc);
  if (port_->send(f) != fw::CanStatus::Ok) ++counters_.send_failures;
}

void RobotNodes::send_cycle_frames(const RobotMeasurement& m) {
  // Commands of the cycle that just ended: their absence ages the drive's and the winch's timeouts.
  if (cycle_ > 0) {
    if (hip_cmd_this_cycle_) {
      hip_silent_cycles_ = 0;
    } else {
      ++hip_silent_cycles_;
      ++counters_.cycles_without_hip_cmd;
    }
    if (winch_cmd_this_cycle_) {
      winch_silent_cycles_ = 0;
    } else {
      ++winch_silent_cycles_;
      ++counters_.cycles_without_winch_cmd;
    }
  }
  hip_cmd_this_cycle_ = winch_cmd_this_cycle_ = false;

  uint8_t buf[8];
  trunk_can_sync_t sync{};
  sync.sync_counter = sync_counter_++;
  send(meta::kSync.frame_id, buf, static_cast<uint8_t>(trunk_can_sync_pack(buf, &sync, sizeof buf)));

  trunk_can_hip_fb_t hip{};
  hip.angle = trunk_can_hip_fb_angle_encode(static_cast<float>(saturate("HIP_FB", "Angle", m.hip_angle_rad)));
  hip.velocity =
      trunk_can_hip_fb_velocity_encode(static_cast<float>(saturate("HIP_FB", "Velocity", m.hip_velocity_rad_s)));
  hip.torque = trunk_can_hip_fb_torque_encode(static_cast<float>(saturate("HIP_FB", "Torque", m.hip_torque_Nm)));
  hip.drive_state = static_cast<uint8_t>(hip_state());
  hip.alive_counter = hip_fb_counter_;
  hip_fb_counter_ = static_cast<uint8_t>((hip_fb_counter_ + 1u) & 0x0Fu);
  send(meta::kHipFb.frame_id, buf, static_cast<uint8_t>(trunk_can_hip_fb_pack(buf, &hip, sizeof buf)));

  trunk_can_winch_fb_t winch{};
  winch.tension = trunk_can_winch_fb_tension_encode(static_cast<float>(saturate("WINCH_FB", "Tension", m.tension_N)));
  winch.winch_state = static_cast<uint8_t>(winch_state());
  winch.alive_counter = winch_fb_counter_;
  winch_fb_counter_ = static_cast<uint8_t>((winch_fb_counter_ + 1u) & 0x0Fu);
  const auto winch_dlc = static_cast<uint8_t>(trunk_can_winch_fb_pack(buf, &winch, sizeof buf));
  can::e2e_protect(meta::kWinchFb.e2e_data_id, buf, winch_dlc, winch.alive_counter);
  send(meta::kWinchFb.frame_id, buf, winch_dlc);

  if (config_.posture_period_cycles > 0 && cycle_ % config_.posture_period_cycles == 0 && m.link_pitch_rad) {
    auto pitch = [&](size_t i, const char* msg, const char* sig) {
      return static_cast<float>(i < config_.trunk_links ? saturate(msg, sig, m.link_pitch_rad[i]) : 0.0);
    };
    trunk_can_posture_1_t p1{};
    p1.link1_pitch = trunk_can_posture_1_link1_pitch_encode(pitch(0, "POSTURE_1", "Link1Pitch"));
    p1.link2_pitch = trunk_can_posture_1_link2_pitch_encode(pitch(1, "POSTURE_1", "Link2Pitch"));
    p1.link3_pitch = trunk_can_posture_1_link3_pitch_encode(pitch(2, "POSTURE_1", "Link3Pitch"));
    p1.link4_pitch = trunk_can_posture_1_link4_pitch_encode(pitch(3, "POSTURE_1", "Link4Pitch"));
    send(meta::kPosture1.frame_id, buf, static_cast<uint8_t>(trunk_can_posture_1_pack(buf, &p1, sizeof buf)));
    if (config_.trunk_links > 4) {
      trunk_can_posture_2_t p2{};
      p2.link5_pitch = trunk_can_posture_2_link5_pitch_encode(pitch(4, "POSTURE_2", "Link5Pitch"));
      p2.link6_pitch = trunk_can_posture_2_link6_pitch_encode(pitch(5, "POSTURE_2", "Link6Pitch"));
      p2.link7_pitch = trunk_can_posture_2_link7_pitch_encode(pitch(6, "POSTURE_2", "Link7Pitch"));
      p2.link8_pitch = trunk_can_posture_2_link8_pitch_encode(pitch(7, "POSTURE_2", "Link8Pitch"));
      send(meta::kPosture2.frame_id, buf, static_cast<uint8_t>(trunk_can_posture_2_pack(buf, &p2, sizeof buf)));
    }
  }

  if (config_.heartbeat_period_cycles > 0 && cycle_ % config_.heartbeat_period_cycles == 0) {
    trunk_can_hb_hip_t hb{};
    hb.nmt_state = kNmtOperational;
    hb.fault = hip_state() == DriveState::Fault ? 1 : 0;
    send(meta::kHbHip.frame_id, buf, static_cast<uint8_t>(trunk_can_hb_hip_pack(buf, &hb, sizeof buf)));
    trunk_can_hb_winch_t hbw{};
    hbw.nmt_state = kNmtOperational;
    hbw.fault = winch_state() == DriveState::Fault ? 1 : 0;
    send(meta::kHbWinch.frame_id, buf, static_cast<uint8_t>(trunk_can_hb_winch_pack(buf, &hbw, sizeof buf)));
    trunk_can_hb_posture_t hbp{};
    hbp.nmt_state = kNmtOperational;
    send(meta::kHbPosture.frame_id, buf, static_cast<uint8_t>(trunk_can_hb_posture_pack(buf, &hbp, sizeof buf)));
  }
  ++cycle_;
  ++counters_.cycles;
}

void RobotNodes::poll() {
  fw::CanFrame f{};
  while (port_->receive(f) == fw::CanStatus::Ok) on_frame(f);
}

void RobotNodes::on_frame(const fw::CanFrame& f) {
  if (f.id == meta::kHipCmd.frame_id) {
    if (f.dlc != meta::kHipCmd.dlc) {
      ++counters_.rejected_dlc;
      return;
    }
    if (!can::e2e_accepted(hip_cmd_rx_.check(f.data, f.dlc))) {
      ++counters_.rejected_e2e;
      return;
    }
    trunk_can_hip_cmd_t cmd{};
    trunk_can_hip_cmd_unpack(&cmd, f.data, f.dlc);
    hip_enabled_ = cmd.enable != 0;
    hip_torque_cmd_Nm_ = static_cast<double>(trunk_can_hip_cmd_torque_cmd_decode(cmd.torque_cmd));
    hip_cmd_this_cycle_ = hip_ever_ = true;
    hip_silent_cycles_ = 0;
    ++counters_.hip_cmd_accepted;
  } else if (f.id == meta::kWinchCmd.frame_id) {
    if (f.dlc != meta::kWinchCmd.dlc) {
      ++counters_.rejected_dlc;
      return;
    }
    if (!can::e2e_accepted(winch_cmd_rx_.check(f.data, f.dlc))) {
      ++counters_.rejected_e2e;
      return;
    }
    trunk_can_winch_cmd_t cmd{};
    trunk_can_winch_cmd_unpack(&cmd, f.data, f.dlc);
    // Enable = 0: the winch holds its tension (brake), it does not slacken the string.
    if (cmd.enable != 0) tension_cmd_N_ = static_cast<double>(trunk_can_winch_cmd_tension_cmd_decode(cmd.tension_cmd));
    winch_cmd_this_cycle_ = winch_ever_ = true;
    winch_silent_cycles_ = 0;
    ++counters_.winch_cmd_accepted;
  } else {
    ++counters_.other_frames;
  }
}

DriveState RobotNodes::hip_state() const {
  if (!hip_ever_) return DriveState::Disabled;
  if (hip_silent_cycles_ >= config_.command_timeout_cycles) return DriveState::CommandTimeout;
  return hip_enabled_ ? DriveState::Enabled : DriveState::Disabled;
}

DriveState RobotNodes::winch_state() const {
  if (!winch_ever_) return DriveState::Disabled;
  if (winch_silent_cycles_ >= config_.command_timeout_cycles) return DriveState::CommandTimeout;
  return DriveState::Enabled;
}

RobotCommands RobotNodes::inputs() const {
  RobotCommands c;
  c.hip_torque_Nm = hip_state() == DriveState::Enabled ? hip_torque_cmd_Nm_ : 0.0;
  c.tension_command_N = tension_cmd_N_;
  return c;
}

}  // namespace trunk::sim
