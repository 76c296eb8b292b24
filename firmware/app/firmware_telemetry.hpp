// What the node did in its last cycle and has counted since start: for FW_STATUS, SIL traces, tests
// and a debugger's watch window. Plain data, updated by FirmwareNode only; never read back as an
// input (the core's inputs are the node's SensorSnapshot).
#pragma once

#include <cstdint>

#include "app/fault_flags.hpp"
#include "app/firmware_config.hpp"
#include "app/transition_state_machine.hpp"
#include "hal/can_port.hpp"

namespace trunk::fw {

struct RxCounters {
  uint32_t frames = 0;            // every frame handed to on_frame()
  uint32_t accepted = 0;          // decoded and used
  uint32_t rejected = 0;          // = rejected_dlc + rejected_e2e + rejected_invalid (FW_STATUS.RxRejected)
  uint32_t rejected_dlc = 0;      // a frame of the DBC with the wrong DLC
  uint32_t rejected_e2e = 0;      // HOST_CMD, HIP_FB, WINCH_FB failing the E2E check (CRC, repeated, out of sequence)
  uint32_t rejected_invalid = 0;  // the port reported a frame it could not represent (poll())
  uint32_t unknown = 0;           // an id the DBC does not have (FW_STATUS.RxUnknown); dropped
  uint32_t ignored = 0;           // a DBC frame the firmware sends itself (not addressed to it)
  uint32_t bus_errors = 0;        // error frames / bus errors reported by the port (poll())
  uint32_t host_cmd_too_fast = 0; // HOST_CMD sooner than its minimum interval: not applied
};

struct AuthCounters {
  uint32_t boot_nonce = 0;
  bool test_key = false;   // the firmware carries the published test key
  uint32_t verified = 0;   // HOST_AUTH frames that verified
  uint32_t failed = 0;     // wrong MAC
  uint32_t stale = 0;      // freshness not above the last accepted (replay)
  uint32_t missing = 0;    // command without HOST_AUTH in its window, or HOST_AUTH without command
  uint32_t locked_out = 0; // refused unverified during a lockout
  uint32_t rejected = 0;   // as in the last FW_AUTH: all of the above but `verified`
  uint32_t freshness = 0;  // last accepted counter (FW_AUTH)
  bool armed = false;      // at the last step()
  bool locked_out_now = false;
};

struct TxCounters {
  uint32_t frames = 0;  // send() returned Ok
  uint32_t failed = 0;  // send() returned anything else
  CanStatus last_failure = CanStatus::Ok;
};

struct FirmwareTelemetry {
  NodeState state = NodeState::Boot;
  FaultFlags fault_flags = 0;
  ConfigError config_error = ConfigError::None;
  CalibrationStatus calibration_status = CalibrationStatus::Ok;
  CmdResult last_cmd_result = CmdResult::Accepted;  // of the last host command (None leaves it)
  uint32_t host_commands = 0;                       // HOST_CMD frames that passed E2E
  TransitionStateMachine::Params params{};          // in force

  uint64_t cycle = 0;  // step() calls so far (the current cycle's index once step() returned)
  int64_t t_us = 0;    // transition time of the last cycle (0 outside a transition)

  // Set-points and commands of the last cycle.
  float theta_d_rad = 0.0f;
  float stiffness_setpoint_Nm_per_rad = 0.0f;  // the trunk's stiffness set-point (K_low … K_high)
  float tension_setpoint_N = 0.0f;
  float tension_command_N = 0.0f;
  float hip_torque_cmd_Nm = 0.0f;  // as put in HIP_CMD (before its 0.1 N·m quantisation)
  bool hip_enable = false;
  bool hip_quick_stop = false;        // HIP_CMD QuickStop: the drive damps the hip (fault_reaction.hpp)
  FaultReactionKind reaction = FaultReactionKind::None;  // in Fault: what the reaction does
  bool hip_torque_saturated = false;  // the configured torque limit acted
  bool hip_pd_invalid = false;        // the PD law had unusable input: torque 0
  bool tension_saturated = false;
  uint32_t hip_torque_clamped = 0;      // cycles the torque exceeded what HIP_CMD can carry
  uint32_t tension_lookup_clamped = 0;  // cycles Kp fell (by rounding) outside the table: its end used
  bool hip_held = false;                // no usable hip reading: the previous torque held (degrade)
  uint32_t hip_held_cycles = 0;
  FaultMonitor::Counters monitor{};     // the plausibility checks' counters

  // Latest values of what the core does not use (its inputs: FirmwareNode::sensors()).
  float hip_torque_measured_Nm = 0.0f;
  uint8_t hip_drive_state = 0;
  uint8_t winch_state = 0;
  float link_pitch_rad[8] = {};
  uint8_t sync_counter = 0;     // of the last SYNC
  uint32_t sync_frames = 0;
  uint32_t sync_gaps = 0;       // SYNC counters that did not follow the previous one
  uint8_t hb_nmt_hip = 0;       // NMT state in the nodes' last heartbeats
  uint8_t hb_nmt_winch = 0;
  uint8_t hb_nmt_posture = 0;
  uint16_t emcy_posture_code = 0;  // last EMCY_POSTURE error code (posture is not a control input)

  RxCounters rx{};
  TxCounters tx{};
  AuthCounters auth{};
  uint32_t status_frames = 0;  // FW_STATUS sent
  uint32_t emcy_frames = 0;    // EMCY_FW sent
  uint16_t last_emcy_code = 0;
};

}  // namespace trunk::fw
