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
static_assert(static_cast<int>(CmdResult::TooFast) == TRUNK_CAN_FW_STATUS_CMD_RESULT_TOO_FAST_CHOICE);
static_assert(static_cast<int>(CmdResult::NotArmed) == TRUNK_CAN_FW_STATUS_CMD_RESULT_NOT_ARMED_CHOICE);
static_assert(static_cast<int>(CmdResult::AuthFailed) == TRUNK_CAN_FW_STATUS_CMD_RESULT_AUTH_FAILED_CHOICE);
static_assert(static_cast<int>(CmdResult::AuthStale) == TRUNK_CAN_FW_STATUS_CMD_RESULT_AUTH_STALE_CHOICE);
static_assert(static_cast<int>(CmdResult::AuthMissing) == TRUNK_CAN_FW_STATUS_CMD_RESULT_AUTH_MISSING_CHOICE);
static_assert(static_cast<int>(CmdResult::AuthLockedOut) == TRUNK_CAN_FW_STATUS_CMD_RESULT_AUTH_LOCKED_OUT_CHOICE);
// The authenticator's field sizes are HOST_AUTH's signals.
static_assert(CommandAuthenticator::kFreshnessMax == meta::kHostAuthFreshnessRange.maximum);
static_assert(meta::kHostAuth.dlc == 8 && meta::kHostCmd.dlc == 8 && meta::kFwAuth.dlc == 8);
// The default minimum interval of host commands is the DBC's, at the default 1 ms cycle.
static_assert(meta::kHostCmd.min_interval_ms * 1000 == 100 * kControlPeriod_us);
// The default cadences are the DBC's timing at the default 1 ms cycle.
static_assert(meta::kFwStatus.cycle_time_ms * 1000 == 100 * kControlPeriod_us);
static_assert(meta::kEmcyFw.min_interval_ms * 1000 == 100 * kControlPeriod_us);

namespace {

// What the command frames can carry (the DBC signals' ranges, generated).
constexpr float kHipTorqueCmdMin_Nm = static_cast<float>(meta::kHipCmdTorqueCmdRange.minimum);
constexpr float kHipTorqueCmdMax_Nm = static_cast<float>(meta::kHipCmdTorqueCmdRange.maximum);
constexpr float kTensionCmdMin_N = static_cast<float>(meta::kWinchCmdTensionCmdRange.minimum);
constexpr float kTensionCmdMax_N = static_cast<float>(meta::kWinchCmdTensionCmdRange.maximum);
constexpr uint8_t kFaultState = TRUNK_CAN_HIP_FB_DRIVE_STATE_FAULT_CHOICE;
constexpr uint32_t kEmcyDetailMask = 0xFFFFFFu;  // 24-bit signal
constexpr uint16_t kCounterMax16 = 0xFFFFu;
// HIP_FB's AliveCounter: bits 60..63 (the DBC), the largest accepted step as for the E2E frames.
constexpr size_t kHipFbCounterByte = 7;
// HIP_FB.Angle's raw minimum means "no valid reading" (the DBC's comment on HIP_FB).
constexpr int32_t kHipAngleInvalidRaw = -(1 << 23);
constexpr uint8_t kHipFbMaxCounterDelta = 2;
constexpr uint32_t kAuthRejectedMax = 31;  // FW_AUTH.AuthRejected: 5 bits, saturating

uint16_t saturate16(uint32_t x) { return x > kCounterMax16 ? kCounterMax16 : static_cast<uint16_t>(x); }

float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

bool is_sent_by_firmware(uint32_t id) {
  return id == meta::kEmcyFw.frame_id || id == meta::kFwStatus.frame_id || id == meta::kHipCmd.frame_id ||
         id == meta::kWinchCmd.frame_id || id == meta::kFwAuth.frame_id || id == meta::kHbFw.frame_id;
}

CanFrame frame_for(const can::MessageMeta& m) {
  CanFrame f;
  f.id = m.frame_id;
  f.dlc = m.dlc;
  return f;
}

}  // namespace

FirmwareNode::FirmwareNode(const FirmwareConfig& config, CanPort& port)
    : port_(&port),
      core_(config),
      host_cmd_e2e_(meta::kHostCmd.e2e_data_id, meta::kHostCmd.dlc, meta::kHostCmd.e2e_max_delta),
      hip_fb_sequence_(kHipFbMaxCounterDelta),
      winch_fb_e2e_(meta::kWinchFb.e2e_data_id, meta::kWinchFb.dlc, meta::kWinchFb.e2e_max_delta),
      authenticator_(config.auth),
      arming_(config.arm_window_cycles) {
  telemetry_.params = core_.params();
}

FirmwareNode::FirmwareNode(const FirmwareNode& other, CanPort& port) : FirmwareNode(other) { port_ = &port; }

bool FirmwareNode::init(uint32_t boot_nonce) {
  if (core_.initialized()) return core_.state() == NodeState::Idle;
  authenticator_.set_boot_nonce(boot_nonce);
  telemetry_.auth.boot_nonce = boot_nonce;
  telemetry_.auth.test_key = authenticator_.uses_test_key();
  const TransitionCore::InitResult result = core_.init();
  telemetry_.config_error = result.config_error;
  telemetry_.calibration_status = result.calibration_status;
  if (result.config_error != ConfigError::None) {
    emcy_pending_flags_ = static_cast<FaultFlags>(emcy_pending_flags_ | kFaultConfigInvalid);
  }
  telemetry_.state = core_.state();
  telemetry_.fault_flags = core_.fault_flags();
  telemetry_.params = core_.params();
  return core_.state() == NodeState::Idle;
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
  const FaultFlags fresh = core_.raise_faults(flags);
  telemetry_.state = core_.state();
  telemetry_.fault_flags = fault_flags_reported();
  if (fresh != 0u) note_fresh_faults(fresh);
}

void FirmwareNode::note_fresh_faults(FaultFlags fresh) {
  // A new fault disarms (a warning is no fault: it leaves the node's state as it is).
  if ((fresh & ~kWarningHostCmdRate) != 0u) disarm();
  emcy_pending_flags_ = static_cast<FaultFlags>(emcy_pending_flags_ | fresh);
  emcy_reset_pending_ = false;  // the newer news supersedes a pending "reset"
  status_due_ = true;           // and the host sees the new state in FW_STATUS at once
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
  // The feedback the control loop lives on: WINCH_FB is E2E protected like the commands, HIP_FB has
  // its alive counter only (high nibble of byte 7).
  const bool sequence_ok = frame.id == meta::kWinchFb.frame_id ? can::e2e_accepted(winch_fb_e2e_.check(d, frame.dlc))
                           : frame.id == meta::kHipFb.frame_id
                               ? hip_fb_sequence_.accept(static_cast<uint8_t>(d[kHipFbCounterByte] >> 4))
                               : true;
  if (!sequence_ok) {
    ++rx.rejected_e2e;
    ++rx.rejected;
    return;
  }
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
      sensors_.arrived.sync_seen = true;
      sync_pending_ = true;
      hip_fb_since_sync_ = false;
      winch_fb_since_sync_ = false;
      if (core_.start_pending()) sensors_.sync_after_start = true;
      break;
    }
    case TRUNK_CAN_HIP_FB_FRAME_ID: {
      trunk_can_hip_fb_t h;
      trunk_can_hip_fb_unpack(&h, d, n);
      sensors_.hip_angle_rad = trunk_can_hip_fb_angle_decode(h.angle);
      sensors_.hip_velocity_rad_s = trunk_can_hip_fb_velocity_decode(h.velocity);
      sensors_.hip_angle_invalid = h.angle == kHipAngleInvalidRaw;
      sensors_.hip_torque_measured_Nm = trunk_can_hip_fb_torque_decode(h.torque);
      sensors_.drive_command_timeout = h.drive_state == TRUNK_CAN_HIP_FB_DRIVE_STATE_COMMAND_TIMEOUT_CHOICE;
      sensors_.arrived.hip_fb_seen = true;
      telemetry_.hip_torque_measured_Nm = sensors_.hip_torque_measured_Nm;
      telemetry_.hip_drive_state = h.drive_state;
      if (sync_pending_) hip_fb_since_sync_ = true;
      if (h.drive_state == kFaultState) raise(kFaultHipDrive);
      break;
    }
    case TRUNK_CAN_WINCH_FB_FRAME_ID: {
      trunk_can_winch_fb_t w;
      trunk_can_winch_fb_unpack(&w, d, n);
      sensors_.tension_N = trunk_can_winch_fb_tension_decode(w.tension);
      sensors_.tension_measured = true;
      sensors_.winch_command_timeout = w.winch_state == TRUNK_CAN_WINCH_FB_WINCH_STATE_COMMAND_TIMEOUT_CHOICE;
      sensors_.arrived.winch_fb_seen = true;
      telemetry_.winch_state = w.winch_state;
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
      sensors_.arrived.posture_seen = true;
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
    case TRUNK_CAN_HOST_AUTH_FRAME_ID: {
      handle_host_auth(frame);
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
  if (c.command == TRUNK_CAN_HOST_CMD_COMMAND_NONE_CHOICE) {  // a status request: the last result stands
    status_due_ = true;
    auth_status_due_ = true;
    return;
  }
  if (c.command == TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE) {
    // Never authenticated, always applied: anyone may stop the robot.
    if (pending_cmd_) resolve_pending(CmdResult::AuthMissing);
    disarm();
    raise(kFaultHostAbort);
    finish_command(CmdResult::Accepted);
    return;
  }
  const bool authenticated = c.command == TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE ||
                             c.command == TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE ||
                             c.command == TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE;
  if (!authenticated) {
    finish_command(CmdResult::UnknownCommand);
    return;
  }
  // The DBC's minimum interval: an Arm, Start or ResetFaults sooner than that after the previous one is
  // not applied.
  const uint32_t min_interval = core_.config().host_cmd_min_interval_cycles;
  if (min_interval > 0 && have_host_cmd_cycle_ && telemetry_.cycle - last_host_cmd_cycle_ < min_interval) {
    ++telemetry_.rx.host_cmd_too_fast;
    if ((warnings_ & kWarningHostCmdRate) == 0u) {
      warnings_ = static_cast<FaultFlags>(warnings_ | kWarningHostCmdRate);
      note_fresh_faults(kWarningHostCmdRate);
    }
    // Its HOST_AUTH, if it follows, belongs to a command refused already: dropped without a word.
    refused_cmd_waiting_ = true;
    refused_cmd_cycle_ = telemetry_.cycle;
    finish_command(CmdResult::TooFast);
    return;
  }
  have_host_cmd_cycle_ = true;
  last_host_cmd_cycle_ = telemetry_.cycle;
  // It waits for its HOST_AUTH; one still waiting never got its own.
  refused_cmd_waiting_ = false;
  if (pending_cmd_) resolve_pending(CmdResult::AuthMissing);
  pending_cmd_ = true;
  pending_cmd_cycle_ = telemetry_.cycle;
  for (size_t i = 0; i < 8; ++i) pending_cmd_bytes_[i] = frame.data[i];
}

void FirmwareNode::handle_host_auth(const CanFrame& frame) {
  const uint32_t window = core_.config().auth_pair_window_cycles;
  if (!pending_cmd_ && refused_cmd_waiting_ && telemetry_.cycle - refused_cmd_cycle_ < window) {
    refused_cmd_waiting_ = false;  // its command's TooFast stands (reported already)
    return;
  }
  refused_cmd_waiting_ = false;
  if (!pending_cmd_ || telemetry_.cycle - pending_cmd_cycle_ >= window) {
    if (pending_cmd_) {
      resolve_pending(CmdResult::AuthMissing);  // its window had passed: this HOST_AUTH is no longer its
    } else {
      authenticator_.note_missing();
      ++telemetry_.auth.missing;
      finish_command(CmdResult::AuthMissing);
    }
    return;
  }
  uint8_t auth[8];
  for (size_t i = 0; i < 8; ++i) auth[i] = frame.data[i];
  pending_cmd_ = false;
  switch (authenticator_.verify(pending_cmd_bytes_, auth, telemetry_.cycle)) {
    case CommandAuthenticator::Verdict::Ok: break;
    case CommandAuthenticator::Verdict::Failed: ++telemetry_.auth.failed; finish_command(CmdResult::AuthFailed); return;
    case CommandAuthenticator::Verdict::Stale: ++telemetry_.auth.stale; finish_command(CmdResult::AuthStale); return;
    case CommandAuthenticator::Verdict::LockedOut:
      ++telemetry_.auth.locked_out;
      finish_command(CmdResult::AuthLockedOut);
      return;
  }
  ++telemetry_.auth.verified;
  apply_authenticated(pending_cmd_bytes_);
}

void FirmwareNode::apply_authenticated(const uint8_t (&bytes)[8]) {
  trunk_can_host_cmd_t c;
  trunk_can_host_cmd_unpack(&c, bytes, sizeof bytes);
  const uint64_t cycle = telemetry_.cycle;
  CmdResult result = CmdResult::UnknownCommand;
  switch (c.command) {
    case TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE:
      result = arming_.arm(core_.state(), core_.start_pending(), cycle);
      break;
    case TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE: {
      if (!arming_.allows(Arming::Armed::Start, cycle)) {
        result = CmdResult::NotArmed;
        break;
      }
      TransitionStateMachine::Params p;
      p.k_low = trunk_can_host_cmd_k_low_decode(c.k_low);
      p.ts_s = trunk_can_host_cmd_ts_decode(c.ts);
      p.k_high = trunk_can_host_cmd_k_high_decode(c.k_high);
      result = core_.start(p);
      if (result == CmdResult::Accepted) {
        arming_.disarm();  // one arming, one run
        // A start takes effect at the first cycle whose SYNC comes after it.
        sensors_.sync_after_start = false;
      }
      break;
    }
    case TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE: {
      if (!arming_.allows(Arming::Armed::ResetFaults, cycle)) {
        result = CmdResult::NotArmed;
        break;
      }
      const bool was_fault = core_.state() == NodeState::Fault;
      result = core_.reset_faults();
      warnings_ = 0;  // a reset clears the warnings in any state
      if (result == CmdResult::Accepted) {
        arming_.disarm();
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
  finish_command(result);
}

void FirmwareNode::resolve_pending(CmdResult result) {
  pending_cmd_ = false;
  authenticator_.note_missing();
  ++telemetry_.auth.missing;
  finish_command(result);
}

void FirmwareNode::finish_command(CmdResult result) {
  // FW_STATUS (and FW_AUTH) at the next step: a command waiting for its HOST_AUTH has no result yet.
  status_due_ = true;
  auth_status_due_ = true;
  telemetry_.last_cmd_result = result;
  telemetry_.state = core_.state();
  telemetry_.fault_flags = fault_flags_reported();
}

void FirmwareNode::disarm() {
  if (arming_.armed(telemetry_.cycle) != Arming::Armed::Nothing) auth_status_due_ = true;
  arming_.disarm();
}

void FirmwareNode::step() {
  if (pending_cmd_ && telemetry_.cycle - pending_cmd_cycle_ >= core_.config().auth_pair_window_cycles) {
    resolve_pending(CmdResult::AuthMissing);
  }
  const Commands commands = core_.step(sensors_);
  sensors_.arrived = Watchdog::Inputs{};
  sensors_.sync_after_start = false;
  sync_pending_ = false;
  hip_fb_since_sync_ = false;
  winch_fb_since_sync_ = false;
  if (commands.new_faults != 0u) note_fresh_faults(commands.new_faults);
  publish(commands);
}

void FirmwareNode::publish(const Commands& commands) {
  float torque_Nm = commands.hip_torque_Nm;
  if (torque_Nm < kHipTorqueCmdMin_Nm || torque_Nm > kHipTorqueCmdMax_Nm) {
    ++telemetry_.hip_torque_clamped;
    torque_Nm = clampf(torque_Nm, kHipTorqueCmdMin_Nm, kHipTorqueCmdMax_Nm);
  }
  if (commands.tension_lookup_clamped) ++telemetry_.tension_lookup_clamped;
  const float tension_cmd_N = clampf(commands.winch_tension_N, kTensionCmdMin_N, kTensionCmdMax_N);

  // Frames, in identifier order.
  const uint64_t cycle = telemetry_.cycle;
  const FirmwareConfig& config = core_.config();
  if ((emcy_pending_flags_ != 0u || emcy_reset_pending_) &&
      (!emcy_ever_sent_ || cycle - last_emcy_cycle_ >= config.emcy_inhibit_cycles)) {
    send_emcy();
  }
  if (status_due_ || (config.status_period_cycles > 0 && cycle % config.status_period_cycles == 0)) {
    send_status();
  }
  send_hip_cmd(torque_Nm, commands.hip_enable, commands.hip_quick_stop);
  send_winch_cmd(tension_cmd_N, true);
  // An arming that lapsed is news too.
  const bool armed = arming_.armed(cycle) != Arming::Armed::Nothing;
  if (armed != telemetry_.auth.armed) auth_status_due_ = true;
  telemetry_.auth.armed = armed;
  if (auth_status_due_ || (config.status_period_cycles > 0 && cycle % config.status_period_cycles == 0)) {
    send_auth_status();
  }
  send_heartbeat();

  telemetry_.state = core_.state();
  telemetry_.fault_flags = fault_flags_reported();
  telemetry_.params = core_.params();
  telemetry_.t_us = core_.t_us();
  telemetry_.hip_held = commands.hip_held;
  if (commands.hip_held) ++telemetry_.hip_held_cycles;
  telemetry_.monitor = core_.monitor_counters();
  telemetry_.theta_d_rad = commands.theta_d_rad;
  telemetry_.stiffness_setpoint_Nm_per_rad = commands.stiffness_setpoint_Nm_per_rad;
  telemetry_.tension_setpoint_N = commands.tension_setpoint_N;
  telemetry_.tension_command_N = tension_cmd_N;
  telemetry_.hip_torque_cmd_Nm = torque_Nm;
  telemetry_.hip_enable = commands.hip_enable;
  telemetry_.hip_quick_stop = commands.hip_quick_stop;
  telemetry_.reaction = commands.reaction;
  telemetry_.hip_torque_saturated = commands.hip_torque_saturated;
  telemetry_.hip_pd_invalid = commands.hip_pd_invalid;
  telemetry_.tension_saturated = commands.tension_saturated;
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
  const FaultFlags active = core_.fault_flags();
  e.error_code = emcy_reset_pending_ ? kEmcyErrorReset : emcy_error_code(emcy_pending_flags_);
  e.error_register = emcy_error_register(active);
  e.fault_flags = static_cast<FaultFlags>(active | warnings_);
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

void FirmwareNode::send_hip_cmd(float torque_Nm, bool enable, bool quick_stop) {
  trunk_can_hip_cmd_t h{};
  h.alive_counter = hip_cmd_counter_;
  h.enable = enable ? 1u : 0u;
  h.quick_stop = quick_stop ? 1u : 0u;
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
  s.state = static_cast<uint8_t>(core_.state());
  s.cmd_result = static_cast<uint8_t>(telemetry_.last_cmd_result);
  s.fault_flags = fault_flags_reported();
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

void FirmwareNode::send_auth_status() {
  const uint64_t cycle = telemetry_.cycle;
  trunk_can_fw_auth_t a{};
  a.boot_nonce = authenticator_.boot_nonce();
  a.freshness = authenticator_.last_freshness();
  a.armed = arming_.armed(cycle) != Arming::Armed::Nothing ? 1u : 0u;
  a.locked_out = authenticator_.locked_out(cycle) ? 1u : 0u;
  a.test_key = authenticator_.uses_test_key() ? 1u : 0u;
  const uint32_t rejected = authenticator_.rejected();
  a.auth_rejected = static_cast<uint8_t>(rejected > kAuthRejectedMax ? kAuthRejectedMax : rejected);
  CanFrame f = frame_for(meta::kFwAuth);
  trunk_can_fw_auth_pack(f.data, &a, sizeof f.data);
  send(f);
  auth_status_due_ = false;
  telemetry_.auth.freshness = a.freshness;
  telemetry_.auth.locked_out_now = a.locked_out != 0u;
  telemetry_.auth.rejected = rejected;
}

void FirmwareNode::send_heartbeat() {
  trunk_can_hb_fw_t hb{};
  hb.nmt_state = core_.initialized() ? TRUNK_CAN_HB_FW_NMT_STATE_OPERATIONAL_CHOICE : TRUNK_CAN_HB_FW_NMT_STATE_BOOT_UP_CHOICE;
  hb.fault = core_.state() == NodeState::Fault ? 1u : 0u;
  CanFrame f = frame_for(meta::kHbFw);
  trunk_can_hb_fw_pack(f.data, &hb, sizeof f.data);
  send(f);
}

}  // namespace trunk::fw
