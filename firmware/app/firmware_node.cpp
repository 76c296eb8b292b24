#include "app/firmware_node.hpp"

#include <cmath>

#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::fw {

namespace meta = can::meta;

// The enums are the DBC's value tables: keep them in step with the generated codec.
static_assert(static_cast<int>(NodeState::Boot) == TRUNK_CAN_FW_STATUS_STATE_BOOT_CHOICE);
static_assert(static_cast<int>(NodeState::Idle) == TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE);
static_assert(static_cast<int>(NodeState::Running) == TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE);
static_assert(static_cast<int>(NodeState::Hold) == TRUNK_CAN_FW_STATUS_STATE_HOLD_CHOICE);
static_assert(static_cast<int>(NodeState::Done) == TRUNK_CAN_FW_STATUS_STATE_DONE_CHOICE);
static_assert(static_cast<int>(NodeState::Fault) == TRUNK_CAN_FW_STATUS_STATE_FAULT_CHOICE);
static_assert(static_cast<int>(CmdResult::Accepted) == TRUNK_CAN_FW_STATUS_CMD_RESULT_ACCEPTED_CHOICE);
static_assert(static_cast<int>(CmdResult::TsOutOfRange) == TRUNK_CAN_FW_STATUS_CMD_RESULT_TS_OUT_OF_RANGE_CHOICE);
static_assert(static_cast<int>(CmdResult::KLowOutOfRange) == TRUNK_CAN_FW_STATUS_CMD_RESULT_K_LOW_OUT_OF_RANGE_CHOICE);
static_assert(static_cast<int>(CmdResult::KHighOutOfRange) ==
              TRUNK_CAN_FW_STATUS_CMD_RESULT_K_HIGH_OUT_OF_RANGE_CHOICE);
static_assert(static_cast<int>(CmdResult::NotFinite) == TRUNK_CAN_FW_STATUS_CMD_RESULT_NOT_FINITE_CHOICE);
static_assert(static_cast<int>(CmdResult::WrongState) == TRUNK_CAN_FW_STATUS_CMD_RESULT_WRONG_STATE_CHOICE);
static_assert(static_cast<int>(CmdResult::UnknownCommand) == TRUNK_CAN_FW_STATUS_CMD_RESULT_UNKNOWN_COMMAND_CHOICE);
// The default cadences are the DBC's timing at the default 1 ms cycle.
static_assert(meta::kFwStatus.cycle_time_ms * 1000 == 100 * kControlPeriod_us);
static_assert(meta::kEmcyFw.min_interval_ms * 1000 == 100 * kControlPeriod_us);

namespace {

// What the command frames can carry (raw integer range × scale of the DBC signals).
constexpr float kHipTorqueCmdMin_Nm = -3276.8f;
constexpr float kHipTorqueCmdMax_Nm = 3276.7f;
constexpr float kTensionCmdMax_N = 6553.5f;
constexpr uint8_t kFaultState = TRUNK_CAN_HIP_FB_DRIVE_STATE_FAULT_CHOICE;
constexpr uint32_t kEmcyDetailMask = 0xFFFFFFu;  // 24-bit signal
constexpr uint16_t kCounterMax16 = 0xFFFFu;

uint16_t saturate16(uint32_t x) { return x > kCounterMax16 ? kCounterMax16 : static_cast<uint16_t>(x); }

float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

bool is_sent_by_firmware(uint32_t id) {
  return id == meta::kEmcyFw.frame_id || id == meta::kFwStatus.frame_id || id == meta::kHipCmd.frame_id ||
         id == meta::kWinchCmd.frame_id || id == meta::kHbFw.frame_id;
}

CanFrame frame_for(const can::MessageMeta& m) {
  CanFrame f;
  f.id = m.frame_id;
  f.dlc = m.dlc;
  return f;
}

TransitionStateMachine::Config sm_config(const FirmwareConfig& c, const CalibrationTable& table) {
  TransitionStateMachine::Config s;
  s.control_period_us = c.control_period_us;
  s.hold_s = c.hold_s;
  s.ts_min_s = c.ts_min_s;
  s.ts_max_s = c.ts_max_s;
  s.k_min_Nm_per_rad = table.min_stiffness();
  s.k_max_Nm_per_rad = table.max_stiffness();
  s.k_high_default_Nm_per_rad = c.k_high_default_Nm_per_rad;
  return s;
}

}  // namespace

FirmwareNode::FirmwareNode(const FirmwareConfig& config, CanPort& port)
    : config_(config),
      port_(&port),
      watchdog_(config.watchdog),
      trajectory_(config.trajectory),
      hip_pd_(config.hip_pd),
      tension_loop_(config.tension_loop),
      host_cmd_e2e_(meta::kHostCmd.e2e_data_id, meta::kHostCmd.dlc, meta::kHostCmd.e2e_max_delta) {
  telemetry_.params = sm_.params();
}

FirmwareNode::FirmwareNode(const FirmwareNode& other, CanPort& port) : FirmwareNode(other) { port_ = &port; }

bool FirmwareNode::init() {
  if (initialized_) return sm_.state() == NodeState::Idle;
  initialized_ = true;
  CalibrationStatus cal = CalibrationStatus::Ok;
  const ConfigError error = check_config(config_, cal);
  telemetry_.config_error = error;
  telemetry_.calibration_status = cal;
  if (error == ConfigError::None) {
    calibration_.set(config_.calibration_tension_N, config_.calibration_stiffness_Nm_per_rad,
                     config_.calibration_points);
    const FaultFlags before_init = sm_.fault_flags();  // e.g. a drive that reported a fault already
    sm_ = TransitionStateMachine(sm_config(config_, calibration_));
    sm_.boot(before_init);
  } else {
    // The default table stays in use for the safe state's tension; nothing else runs.
    sm_.boot(kFaultConfigInvalid);
    emcy_pending_flags_ = static_cast<FaultFlags>(emcy_pending_flags_ | kFaultConfigInvalid);
  }
  float tension_N = 0.0f;
  calibration_.tension_for_stiffness(sm_.params().k_high, tension_N);
  tension_loop_.reset(tension_N);
  telemetry_.state = sm_.state();
  telemetry_.fault_flags = sm_.fault_flags();
  telemetry_.params = sm_.params();
  return sm_.state() == NodeState::Idle;
}

size_t FirmwareNode::poll() {
  size_t handled = 0;
  for (size_t i = 0; i < kMaxFramesPerPoll; ++i) {
    CanFrame frame;
    const CanStatus status = port_->receive(frame);
    if (status == CanStatus::Ok) {
      on_frame(frame);
      ++handled;
    } else if (status == CanStatus::BusError) {
      ++telemetry_.rx.bus_errors;
    } else if (status == CanStatus::InvalidFrame) {
      ++telemetry_.rx.frames;
      ++telemetry_.rx.rejected_invalid;
      ++telemetry_.rx.rejected;
    } else {
      break;  // WouldBlock: drained; Closed: nothing will come
    }
  }
  return handled;
}

void FirmwareNode::raise(FaultFlags flags) {
  const FaultFlags fresh = sm_.raise_faults(flags);
  telemetry_.state = sm_.state();
  telemetry_.fault_flags = sm_.fault_flags();
  if (fresh != 0u) {
    emcy_pending_flags_ = static_cast<FaultFlags>(emcy_pending_flags_ | fresh);
    emcy_reset_pending_ = false;  // the newer news supersedes a pending "reset"
    status_due_ = true;           // and the host sees the new state in FW_STATUS at once
  }
}

void FirmwareNode::on_frame(const CanFrame& frame) {
  RxCounters& rx = telemetry_.rx;
  ++rx.frames;
  const can::MessageMeta* m = meta::find(frame.id);
  if (m == nullptr) {
    ++rx.unknown;
    return;
  }
  if (is_sent_by_firmware(frame.id)) {
    ++rx.ignored;
    return;
  }
  if (frame.dlc != m->dlc) {
    ++rx.rejected_dlc;
    ++rx.rejected;
    return;
  }
  const uint8_t* d = frame.data;
  const size_t n = frame.dlc;
  // Every id below has been checked against the DBC's DLC, so unpack() cannot fail.
  switch (frame.id) {
    case TRUNK_CAN_SYNC_FRAME_ID: {
      trunk_can_sync_t s;
      trunk_can_sync_unpack(&s, d, n);
      if (have_sync_counter_ && s.sync_counter != static_cast<uint8_t>(telemetry_.sync_counter + 1u)) {
        ++telemetry_.sync_gaps;
      }
      have_sync_counter_ = true;
      telemetry_.sync_counter = s.sync_counter;
      ++telemetry_.sync_frames;
      sync_seen_ = true;
      sync_pending_ = true;
      hip_fb_since_sync_ = false;
      winch_fb_since_sync_ = false;
      if (sm_.start_pending()) sync_after_start_ = true;
      break;
    }
    case TRUNK_CAN_HIP_FB_FRAME_ID: {
      trunk_can_hip_fb_t h;
      trunk_can_hip_fb_unpack(&h, d, n);
      telemetry_.hip_angle_rad = trunk_can_hip_fb_angle_decode(h.angle);
      telemetry_.hip_velocity_rad_s = trunk_can_hip_fb_velocity_decode(h.velocity);
      telemetry_.hip_torque_measured_Nm = trunk_can_hip_fb_torque_decode(h.torque);
      telemetry_.hip_drive_state = h.drive_state;
      hip_fb_seen_ = true;
      if (sync_pending_) hip_fb_since_sync_ = true;
      if (h.drive_state == kFaultState) raise(kFaultHipDrive);
      break;
    }
    case TRUNK_CAN_WINCH_FB_FRAME_ID: {
      trunk_can_winch_fb_t w;
      trunk_can_winch_fb_unpack(&w, d, n);
      telemetry_.tension_measured_N = trunk_can_winch_fb_tension_decode(w.tension);
      telemetry_.winch_state = w.winch_state;
      winch_fb_seen_ = true;
      have_winch_fb_ = true;
      if (sync_pending_) winch_fb_since_sync_ = true;
      if (w.winch_state == TRUNK_CAN_WINCH_FB_WINCH_STATE_FAULT_CHOICE) raise(kFaultWinch);
      break;
    }
    case TRUNK_CAN_POSTURE_1_FRAME_ID: {
      trunk_can_posture_1_t p;
      trunk_can_posture_1_unpack(&p, d, n);
      telemetry_.link_pitch_rad[0] = trunk_can_posture_1_link1_pitch_decode(p.link1_pitch);
      telemetry_.link_pitch_rad[1] = trunk_can_posture_1_link2_pitch_decode(p.link2_pitch);
      telemetry_.link_pitch_rad[2] = trunk_can_posture_1_link3_pitch_decode(p.link3_pitch);
      telemetry_.link_pitch_rad[3] = trunk_can_posture_1_link4_pitch_decode(p.link4_pitch);
      posture_seen_ = true;
      break;
    }
    case TRUNK_CAN_POSTURE_2_FRAME_ID: {
      trunk_can_posture_2_t p;
      trunk_can_posture_2_unpack(&p, d, n);
      telemetry_.link_pitch_rad[4] = trunk_can_posture_2_link5_pitch_decode(p.link5_pitch);
      telemetry_.link_pitch_rad[5] = trunk_can_posture_2_link6_pitch_decode(p.link6_pitch);
      telemetry_.link_pitch_rad[6] = trunk_can_posture_2_link7_pitch_decode(p.link7_pitch);
      telemetry_.link_pitch_rad[7] = trunk_can_posture_2_link8_pitch_decode(p.link8_pitch);
      break;
    }
    case TRUNK_CAN_EMCY_HIP_FRAME_ID: {
      trunk_can_emcy_hip_t e;
      trunk_can_emcy_hip_unpack(&e, d, n);
      if (e.error_code != kEmcyErrorReset) raise(kFaultHipDrive);
      break;
    }
    case TRUNK_CAN_EMCY_WINCH_FRAME_ID: {
      trunk_can_emcy_winch_t e;
      trunk_can_emcy_winch_unpack(&e, d, n);
      if (e.error_code != kEmcyErrorReset) raise(kFaultWinch);
      break;
    }
    case TRUNK_CAN_EMCY_POSTURE_FRAME_ID: {
      trunk_can_emcy_posture_t e;
      trunk_can_emcy_posture_unpack(&e, d, n);
      telemetry_.emcy_posture_code = e.error_code;
      break;
    }
    case TRUNK_CAN_HB_HIP_FRAME_ID: {
      trunk_can_hb_hip_t hb;
      trunk_can_hb_hip_unpack(&hb, d, n);
      telemetry_.hb_nmt_hip = hb.nmt_state;
      break;
    }
    case TRUNK_CAN_HB_WINCH_FRAME_ID: {
      trunk_can_hb_winch_t hb;
      trunk_can_hb_winch_unpack(&hb, d, n);
      telemetry_.hb_nmt_winch = hb.nmt_state;
      break;
    }
    case TRUNK_CAN_HB_POSTURE_FRAME_ID: {
      trunk_can_hb_posture_t hb;
      trunk_can_hb_posture_unpack(&hb, d, n);
      telemetry_.hb_nmt_posture = hb.nmt_state;
      break;
    }
    case TRUNK_CAN_HOST_CMD_FRAME_ID: {
      if (!can::e2e_accepted(host_cmd_e2e_.check(d, frame.dlc))) {
        ++rx.rejected_e2e;
        ++rx.rejected;
        return;
      }
      handle_host_command(frame);
      break;
    }
    default:
      // A DBC frame neither sent nor received by the firmware: there is none today; if the DBC
      // grows one, it is ignored until the firmware learns it.
      ++rx.ignored;
      return;
  }
  ++rx.accepted;
}

void FirmwareNode::handle_host_command(const CanFrame& frame) {
  trunk_can_host_cmd_t c;
  trunk_can_host_cmd_unpack(&c, frame.data, frame.dlc);
  ++telemetry_.host_commands;
  status_due_ = true;
  CmdResult result = CmdResult::UnknownCommand;
  switch (c.command) {
    case TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE:
      return;  // a status request: the last result stands
    case TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE: {
      TransitionStateMachine::Params p;
      p.k_low = trunk_can_host_cmd_k_low_decode(c.k_low);
      p.ts_s = trunk_can_host_cmd_ts_decode(c.ts);
      p.k_high = trunk_can_host_cmd_k_high_decode(c.k_high);
      result = sm_.start(p, watchdog_.inputs_live());
      // A start takes effect at the first cycle whose SYNC comes after it.
      if (result == CmdResult::Accepted) sync_after_start_ = false;
      break;
    }
    case TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE: {
      result = CmdResult::Accepted;
      raise(kFaultHostAbort);
      break;
    }
    case TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE: {
      const bool was_fault = sm_.state() == NodeState::Fault;
      result = sm_.reset_faults();
      if (result == CmdResult::Accepted) {
        watchdog_.reset();
        if (was_fault) {
          emcy_pending_flags_ = 0;
          emcy_reset_pending_ = true;
        }
      }
      break;
    }
    default:
      break;
  }
  telemetry_.last_cmd_result = result;
  telemetry_.state = sm_.state();
  telemetry_.fault_flags = sm_.fault_flags();
}

void FirmwareNode::step() {
  // 1. Watchdogs on what arrived since the previous cycle.
  Watchdog::Inputs seen;
  seen.sync_seen = sync_seen_;
  seen.hip_fb_seen = hip_fb_seen_;
  seen.winch_fb_seen = winch_fb_seen_;
  seen.posture_seen = posture_seen_;
  sync_seen_ = hip_fb_seen_ = winch_fb_seen_ = posture_seen_ = false;
  if (initialized_) {
    const Watchdog::Outputs wd = watchdog_.step(seen);
    if (wd.timed_out != 0u) raise(wd.timed_out);
  }

  // 2. The state machine: this cycle's state and transition time.
  sm_.on_cycle(sync_after_start_);
  sync_after_start_ = false;
  sync_pending_ = false;
  hip_fb_since_sync_ = false;
  winch_fb_since_sync_ = false;
  const NodeState state = sm_.state();
  const TransitionStateMachine::Params& params = sm_.params();
  if (state == NodeState::Running && sm_.t_us() == 0) schedule_ = StiffnessSchedule(params);

  // 3. Set-points.
  const bool safe = state == NodeState::Fault || state == NodeState::Boot;
  float theta_d_rad = 0.0f;
  float kp = params.k_high;
  if (state == NodeState::Running || state == NodeState::Hold) {
    theta_d_rad = trajectory_.sample(sm_.t_us(), params.ts_s).angle_rad;
    kp = schedule_.stiffness_at(sm_.t_us());
  } else if (state == NodeState::Done) {
    theta_d_rad = trajectory_.config().theta_max_rad;
  }

  // 4. Controllers.
  float torque_Nm = 0.0f;
  telemetry_.hip_torque_saturated = false;
  telemetry_.hip_pd_invalid = false;
  if (!safe) {
    HipPdController::Inputs in;
    in.angle_rad = telemetry_.hip_angle_rad;
    in.velocity_rad_s = telemetry_.hip_velocity_rad_s;
    in.target_angle_rad = theta_d_rad;
    const HipPdController::Outputs out = hip_pd_.step(in);
    torque_Nm = out.torque_Nm;
    telemetry_.hip_torque_saturated = out.saturated;
    telemetry_.hip_pd_invalid = out.invalid;
    if (torque_Nm < kHipTorqueCmdMin_Nm || torque_Nm > kHipTorqueCmdMax_Nm) {
      ++telemetry_.hip_torque_clamped;
      torque_Nm = clampf(torque_Nm, kHipTorqueCmdMin_Nm, kHipTorqueCmdMax_Nm);
    }
  }
  float setpoint_N = 0.0f;
  if (calibration_.tension_for_stiffness(kp, setpoint_N) != CalibrationStatus::Ok) {
    ++telemetry_.tension_lookup_clamped;  // rounding at a table end: its end's tension is used
  }
  float tension_cmd_N = setpoint_N;
  telemetry_.tension_saturated = false;
  if (safe || !have_winch_fb_) {
    tension_loop_.reset(setpoint_N);  // open loop; the loop resumes bumplessly from here
  } else {
    TensionLoop::Inputs in;
    in.setpoint_N = setpoint_N;
    in.measured_N = telemetry_.tension_measured_N;
    in.dt_s = static_cast<float>(config_.control_period_us) * 1.0e-6f;
    const TensionLoop::Outputs out = tension_loop_.step(in);
    tension_cmd_N = out.command_N;
    telemetry_.tension_saturated = out.saturated;
  }
  tension_cmd_N = clampf(tension_cmd_N, 0.0f, kTensionCmdMax_N);

  // 5. Frames, in identifier order.
  const uint64_t cycle = telemetry_.cycle;
  if ((emcy_pending_flags_ != 0u || emcy_reset_pending_) &&
      (!emcy_ever_sent_ || cycle - last_emcy_cycle_ >= config_.emcy_inhibit_cycles)) {
    send_emcy();
  }
  if (status_due_ || (config_.status_period_cycles > 0 && cycle % config_.status_period_cycles == 0)) {
    send_status();
  }
  send_hip_cmd(torque_Nm, !safe);
  send_winch_cmd(tension_cmd_N, true);
  send_heartbeat();

  telemetry_.state = state;
  telemetry_.fault_flags = sm_.fault_flags();
  telemetry_.params = params;
  telemetry_.t_us = sm_.t_us();
  telemetry_.theta_d_rad = theta_d_rad;
  telemetry_.kp_setpoint_Nm_per_rad = kp;
  telemetry_.tension_setpoint_N = setpoint_N;
  telemetry_.tension_command_N = tension_cmd_N;
  telemetry_.hip_torque_cmd_Nm = torque_Nm;
  telemetry_.hip_enable = !safe;
  telemetry_.cycle = cycle + 1;
}

void FirmwareNode::send(const CanFrame& frame) {
  const CanStatus status = port_->send(frame);
  if (status == CanStatus::Ok) {
    ++telemetry_.tx.frames;
  } else {
    ++telemetry_.tx.failed;
    telemetry_.tx.last_failure = status;
  }
}

void FirmwareNode::send_emcy() {
  trunk_can_emcy_fw_t e{};
  const FaultFlags active = sm_.fault_flags();
  e.error_code = emcy_reset_pending_ ? kEmcyErrorReset : emcy_error_code(emcy_pending_flags_);
  e.error_register = emcy_error_register(active);
  e.fault_flags = active;
  e.detail = static_cast<uint32_t>(emcy_pending_flags_) & kEmcyDetailMask;
  CanFrame f = frame_for(meta::kEmcyFw);
  trunk_can_emcy_fw_pack(f.data, &e, sizeof f.data);
  send(f);
  telemetry_.last_emcy_code = e.error_code;
  ++telemetry_.emcy_frames;
  emcy_pending_flags_ = 0;
  emcy_reset_pending_ = false;
  emcy_ever_sent_ = true;
  last_emcy_cycle_ = telemetry_.cycle;
}

void FirmwareNode::send_hip_cmd(float torque_Nm, bool enable) {
  trunk_can_hip_cmd_t h{};
  h.alive_counter = hip_cmd_counter_;
  h.enable = enable ? 1u : 0u;
  h.torque_cmd = trunk_can_hip_cmd_torque_cmd_encode(torque_Nm);
  CanFrame f = frame_for(meta::kHipCmd);
  trunk_can_hip_cmd_pack(f.data, &h, sizeof f.data);
  can::e2e_protect(meta::kHipCmd.e2e_data_id, f.data, f.dlc, hip_cmd_counter_);
  hip_cmd_counter_ = static_cast<uint8_t>((hip_cmd_counter_ + 1u) % can::kE2ECounterModulo);
  send(f);
}

void FirmwareNode::send_winch_cmd(float tension_N, bool enable) {
  trunk_can_winch_cmd_t w{};
  w.alive_counter = winch_cmd_counter_;
  w.enable = enable ? 1u : 0u;
  w.tension_cmd = trunk_can_winch_cmd_tension_cmd_encode(tension_N);
  CanFrame f = frame_for(meta::kWinchCmd);
  trunk_can_winch_cmd_pack(f.data, &w, sizeof f.data);
  can::e2e_protect(meta::kWinchCmd.e2e_data_id, f.data, f.dlc, winch_cmd_counter_);
  winch_cmd_counter_ = static_cast<uint8_t>((winch_cmd_counter_ + 1u) % can::kE2ECounterModulo);
  send(f);
}

void FirmwareNode::send_status() {
  trunk_can_fw_status_t s{};
  s.state = static_cast<uint8_t>(sm_.state());
  s.cmd_result = static_cast<uint8_t>(telemetry_.last_cmd_result);
  s.fault_flags = sm_.fault_flags();
  s.rx_rejected = saturate16(telemetry_.rx.rejected);
  s.rx_unknown = saturate16(telemetry_.rx.unknown);
  s.status_counter = status_counter_;
  CanFrame f = frame_for(meta::kFwStatus);
  trunk_can_fw_status_pack(f.data, &s, sizeof f.data);
  send(f);
  status_counter_ = static_cast<uint8_t>(status_counter_ + 1u);
  status_due_ = false;
  ++telemetry_.status_frames;
}

void FirmwareNode::send_heartbeat() {
  trunk_can_hb_fw_t hb{};
  hb.nmt_state = initialized_ ? TRUNK_CAN_HB_FW_NMT_STATE_OPERATIONAL_CHOICE : TRUNK_CAN_HB_FW_NMT_STATE_BOOT_UP_CHOICE;
  hb.fault = sm_.state() == NodeState::Fault ? 1u : 0u;
  CanFrame f = frame_for(meta::kHbFw);
  trunk_can_hb_fw_pack(f.data, &hb, sizeof f.data);
  send(f);
}

}  // namespace trunk::fw
