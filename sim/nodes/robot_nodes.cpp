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
// HIP_FB.Angle's raw minimum: "no valid reading" (the DBC's comment), what an encoder reporting NaN sends.
constexpr int32_t kHipAngleInvalidRaw = -(1 << 23);
constexpr uint16_t kEmcyDriveFault = 0x2310;  // CiA 402: continuous over-current (the drive's own fault)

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
  // The commanded quick stop's standstill, on the drive's own (motor-side) velocity.
  if (hip_quick_stop_cmd_ && hip_ever_ && std::fabs(m.hip_velocity_rad_s) < config_.standstill_speed_rad_s) {
    if (hip_still_cycles_ < config_.standstill_cycles) ++hip_still_cycles_;
  } else {
    hip_still_cycles_ = 0;
  }

  double angle = m.hip_angle_rad, velocity = m.hip_velocity_rad_s, tension = m.tension_N;
  double pitch_buf[8] = {};
  const double* link_pitch = m.link_pitch_rad;
  bool angle_nan = false;
  if (!plant_faults_.empty()) {
    for (size_t i = 0; i < 8 && m.link_pitch_rad != nullptr && i < config_.trunk_links; ++i) {
      pitch_buf[i] = m.link_pitch_rad[i];
    }
    apply_plant_faults(m, angle, velocity, tension, pitch_buf, angle_nan);
    if (m.link_pitch_rad != nullptr) link_pitch = pitch_buf;
  }

  stand_.on_cycle();
  uint8_t buf[8];
  trunk_can_sync_t sync{};
  sync.sync_counter = sync_counter_++;
  send(meta::kSync.frame_id, buf, static_cast<uint8_t>(trunk_can_sync_pack(buf, &sync, sizeof buf)));

  trunk_can_hip_fb_t hip{};
  hip.angle = angle_nan ? kHipAngleInvalidRaw
                        : trunk_can_hip_fb_angle_encode(static_cast<float>(saturate("HIP_FB", "Angle", angle)));
  hip.velocity = trunk_can_hip_fb_velocity_encode(static_cast<float>(saturate("HIP_FB", "Velocity", velocity)));
  hip.torque = trunk_can_hip_fb_torque_encode(static_cast<float>(saturate("HIP_FB", "Torque", m.hip_torque_Nm)));
  hip.drive_state = static_cast<uint8_t>(hip_state());
  hip.alive_counter = hip_fb_counter_;
  hip_fb_counter_ = static_cast<uint8_t>((hip_fb_counter_ + 1u) & 0x0Fu);
  send(meta::kHipFb.frame_id, buf, static_cast<uint8_t>(trunk_can_hip_fb_pack(buf, &hip, sizeof buf)));

  trunk_can_winch_fb_t winch{};
  winch.tension = trunk_can_winch_fb_tension_encode(static_cast<float>(saturate("WINCH_FB", "Tension", tension)));
  winch.winch_state = static_cast<uint8_t>(winch_state());
  winch.alive_counter = winch_fb_counter_;
  winch_fb_counter_ = static_cast<uint8_t>((winch_fb_counter_ + 1u) & 0x0Fu);
  const auto winch_dlc = static_cast<uint8_t>(trunk_can_winch_fb_pack(buf, &winch, sizeof buf));
  can::e2e_protect(meta::kWinchFb.e2e_data_id, buf, winch_dlc, winch.alive_counter);
  send(meta::kWinchFb.frame_id, buf, winch_dlc);

  if (config_.posture_period_cycles > 0 && cycle_ % config_.posture_period_cycles == 0 && link_pitch) {
    auto pitch = [&](size_t i, const char* msg, const char* sig) {
      return static_cast<float>(i < config_.trunk_links ? saturate(msg, sig, link_pitch[i]) : 0.0);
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
    hip_quick_stop_cmd_ = cmd.quick_stop != 0;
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
    stand_.on_frame(f);
  }
}

const char* drive_state_name(DriveState state) {
  switch (state) {
    case DriveState::Disabled: return "Disabled";
    case DriveState::Enabled: return "Enabled";
    case DriveState::CommandTimeout: return "CommandTimeout";
    case DriveState::Fault: return "Fault";
    case DriveState::QuickStop: return "QuickStop";
    case DriveState::Braked: return "Braked";
  }
  return "?";
}

DriveState RobotNodes::hip_state() const {
  if (drive_fault_) return DriveState::Fault;
  if (!hip_ever_) return DriveState::Disabled;
  if (hip_silent_cycles_ >= config_.command_timeout_cycles) return DriveState::CommandTimeout;
  if (hip_quick_stop_cmd_) {
    return hip_still_cycles_ >= config_.standstill_cycles ? DriveState::Braked : DriveState::QuickStop;
  }
  return hip_enabled_ ? DriveState::Enabled : DriveState::Disabled;
}

bool RobotNodes::hip_damping_active() const {
  const DriveState s = hip_state();
  return config_.quick_stop_damping_Nms_rad > 0.0 &&
         (s == DriveState::CommandTimeout || s == DriveState::Fault || s == DriveState::QuickStop ||
          s == DriveState::Braked);
}

DriveState RobotNodes::winch_state() const {
  if (!winch_ever_) return DriveState::Disabled;
  if (winch_silent_cycles_ >= config_.command_timeout_cycles) return DriveState::CommandTimeout;
  return DriveState::Enabled;
}

RobotCommands RobotNodes::inputs() const {
  RobotCommands c;
  c.hip_torque_Nm = hip_state() == DriveState::Enabled ? hip_torque_cmd_Nm_ : 0.0;
  if (hip_damping_active()) c.hip_damping_Nms_rad = config_.quick_stop_damping_Nms_rad;
  c.support_release = stand_.support_release();
  if (drive_limit_Nm_ >= 0.0) c.hip_torque_Nm = std::clamp(c.hip_torque_Nm, -drive_limit_Nm_, drive_limit_Nm_);
  c.tension_command_N = tension_cmd_N_;
  if (winch_jammed_) c.tension_command_N = jam_tension_N_;
  if (string_snapped_) c.tension_command_N = 0.0;
  return c;
}

void RobotNodes::set_plant_faults(const std::vector<faults::FaultSpec>& faults) {
  plant_faults_.clear();
  uint64_t index = 0;
  for (const faults::FaultSpec& f : faults) {
    ++index;
    if (f.is_bus() || f.is_attack()) continue;  // the bus's and the host's, not the plant's
    PlantFault p;
    p.spec = f;
    p.record.spec = f.text;
    p.record.kind = faults::kind_name(f.kind);
    p.record.target = f.target;
    p.record.start_s = f.start_s;
    p.record.duration_s = f.duration_s;
    p.rng.seed(f.seed * 0x9E3779B97F4A7C15ull + index);
    plant_faults_.push_back(std::move(p));
  }
}

std::vector<faults::InjectionRecord> RobotNodes::plant_fault_records() const {
  std::vector<faults::InjectionRecord> out;
  for (const PlantFault& p : plant_faults_) out.push_back(p.record);
  return out;
}

void RobotNodes::apply_plant_faults(const RobotMeasurement& m, double& angle, double& velocity, double& tension,
                                    double* pitch, bool& angle_nan) {
  using faults::FaultKind;
  (void)velocity;  // the drive's motor-side velocity: no plant fault acts on it
  bool drive_fault = false, jam = false, snap = false;
  double limit = -1.0;
  for (PlantFault& p : plant_faults_) {
    if (!p.spec.active_at(m.t_s)) {
      p.captured = false;
      continue;
    }
    const bool onset = !p.captured;
    p.captured = true;
    faults::note_applied(p.record, m.t_s);
    switch (p.spec.kind) {
      case FaultKind::EncoderStuck:  // the joint-side encoder; the drive's velocity is its motor's, live
        if (onset) p.hold[0] = angle;
        angle = p.hold[0];
        break;
      case FaultKind::EncoderOffset: angle += p.spec.value; break;
      case FaultKind::EncoderNoise: angle += std::normal_distribution<double>(0.0, p.spec.value)(p.rng); break;
      case FaultKind::EncoderNan: angle_nan = true; break;
      case FaultKind::DriveSaturation: limit = p.spec.value; break;
      case FaultKind::DriveFault: drive_fault = true; break;
      case FaultKind::TensionStuck:
        if (onset) p.hold[0] = tension;
        tension = p.hold[0];
        break;
      case FaultKind::TensionDrift: tension += p.spec.value * (m.t_s - p.spec.start_s); break;
      case FaultKind::TensionDropout: tension = 0.0; break;
      case FaultKind::WinchJam:
        if (onset) p.hold[0] = m.tension_N;
        jam = true;
        jam_tension_N_ = p.hold[0];
        break;
      case FaultKind::StringSnap:
        snap = true;
        tension = 0.0;  // the sensor hangs on a string that carries nothing
        break;
      case FaultKind::PostureStuck:
        if (onset) std::copy(pitch, pitch + 8, p.hold);
        std::copy(p.hold, p.hold + 8, pitch);
        break;
      default: break;
    }
  }
  if (drive_fault && !drive_fault_reported_) {
    trunk_can_emcy_hip_t e{};
    e.error_code = kEmcyDriveFault;
    e.error_register = 1;
    uint8_t buf[8];
    send(meta::kEmcyHip.frame_id, buf, static_cast<uint8_t>(trunk_can_emcy_hip_pack(buf, &e, sizeof buf)));
    drive_fault_reported_ = true;
  }
  drive_fault_ = drive_fault;
  drive_limit_Nm_ = limit;
  winch_jammed_ = jam;
  string_snapped_ = snap;
}

}  // namespace trunk::sim
