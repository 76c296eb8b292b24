// The firmware's fault flags (FW_STATUS.FaultFlags and EMCY_FW.FaultFlags; bit meanings are the
// DBC's comment on FW_STATUS.FaultFlags) and the CANopen-style emergency error code of each.
#pragma once

#include <cstdint>

namespace trunk::fw {

using FaultFlags = uint16_t;

constexpr FaultFlags kFaultSyncTimeout = 1u << 0;
constexpr FaultFlags kFaultHipFbTimeout = 1u << 1;
constexpr FaultFlags kFaultWinchFbTimeout = 1u << 2;
constexpr FaultFlags kFaultPostureTimeout = 1u << 3;
constexpr FaultFlags kFaultHipDrive = 1u << 4;      // the hip drive reports a fault (HIP_FB or EMCY_HIP)
constexpr FaultFlags kFaultWinch = 1u << 5;         // the winch reports a fault (WINCH_FB or EMCY_WINCH)
constexpr FaultFlags kFaultConfigInvalid = 1u << 6;  // "calibration table invalid": any bad configuration at init
constexpr FaultFlags kFaultHostAbort = 1u << 7;
// Plausibility (fault_monitor.hpp) and protocol checks.
constexpr FaultFlags kFaultHipImplausible = 1u << 8;     // hip angle/velocity out of bounds or jumping
constexpr FaultFlags kFaultHipStuck = 1u << 9;           // the encoder does not move while it should
constexpr FaultFlags kFaultTensionTracking = 1u << 10;   // the tension does not follow its set-point
constexpr FaultFlags kFaultHipTorqueTracking = 1u << 11; // the drive's torque does not follow the command
constexpr FaultFlags kFaultSensorNonFinite = 1u << 12;   // a non-finite value or "no valid reading"
constexpr FaultFlags kFaultCommandLink = 1u << 13;       // the drive or winch does not get the commands
// A warning, not a fault: HOST_CMD came faster than its minimum interval (the DBC's GenMsgDelayTime);
// the command was not applied (an Abort always is). Reported in FaultFlags, cleared by ResetFaults, it
// does not enter the Fault state.
constexpr FaultFlags kWarningHostCmdRate = 1u << 14;

constexpr FaultFlags kFaultTimeouts =
    kFaultSyncTimeout | kFaultHipFbTimeout | kFaultWinchFbTimeout | kFaultPostureTimeout;
// Faults a ResetFaults command cannot clear: the configuration does not change at run time.
constexpr FaultFlags kFaultsNotResettable = kFaultConfigInvalid;
constexpr FaultFlags kFaultsPlausibility = kFaultHipImplausible | kFaultHipStuck | kFaultTensionTracking |
                                           kFaultHipTorqueTracking | kFaultSensorNonFinite;

// The two classes of the graded fault reaction (fault_reaction.hpp), by what a fault leaves of the hip's
// own loop — its encoder, its drive and the bus between them, and the firmware that closes it:
// - lost: the hip cannot be controlled any more, the drive's damping quick stop takes over. SYNC is the
//   drive's; command_link may be the winch's alone but cannot be told apart, so it counts as lost; a
//   non-finite reading may be the tension's, likewise; a configuration that fails its check is a
//   firmware that cannot be trusted to close the loop.
// - intact: every other fault (winch, tension sensor, string, posture sensors, the host's abort): the
//   hip keeps its PD and the robot is brought to a posture that stands.
constexpr FaultFlags kFaultsHipLoopLost = kFaultSyncTimeout | kFaultHipFbTimeout | kFaultHipDrive |
                                          kFaultConfigInvalid | kFaultHipImplausible | kFaultHipStuck |
                                          kFaultHipTorqueTracking | kFaultSensorNonFinite | kFaultCommandLink;
constexpr bool hip_loop_lost(FaultFlags latched) { return (latched & kFaultsHipLoopLost) != 0u; }

// CANopen (CiA 301) emergency error codes, sent in EMCY_FW.ErrorCode.
constexpr uint16_t kEmcyErrorReset = 0x0000;          // faults reset / no error
constexpr uint16_t kEmcyHeartbeatTimeout = 0x8130;    // life guard / heartbeat: a cyclic frame stopped
constexpr uint16_t kEmcyExternalError = 0x9000;       // another node (drive, winch) reports a fault
constexpr uint16_t kEmcySoftwareConfig = 0x6100;      // internal software: invalid configuration
constexpr uint16_t kEmcyDeviceSpecificAbort = 0xFF00;  // device specific: transition aborted by the host
constexpr uint16_t kEmcySensor = 0x7300;              // sensor: non-finite / no valid reading
constexpr uint16_t kEmcyHipEncoderStuck = 0x7305;     // incremental sensor fault (CiA 402)
constexpr uint16_t kEmcyHipImplausible = 0x7310;      // position / speed sensor implausible
constexpr uint16_t kEmcyTensionFollowing = 0x8611;    // following error (CiA 402): tension
constexpr uint16_t kEmcyTorqueFollowing = 0x8612;     // the drive's torque does not follow the command
constexpr uint16_t kEmcyProtocol = 0x8200;            // protocol error: HOST_CMD too fast
constexpr uint16_t kEmcyRpdoTimeout = 0x8250;         // RPDO timeout: a node lost the firmware's commands

// CANopen error register (object 1001h) bits, sent in EMCY_FW.ErrorRegister.
constexpr uint8_t kErrorRegisterGeneric = 1u << 0;
constexpr uint8_t kErrorRegisterCommunication = 1u << 4;
constexpr uint8_t kErrorRegisterManufacturer = 1u << 7;

// The error code of the most significant of `flags` (lowest bit first; the watchdogs come first).
constexpr uint16_t emcy_error_code(FaultFlags flags) {
  if ((flags & kFaultTimeouts) != 0u) return kEmcyHeartbeatTimeout;
  if ((flags & (kFaultHipDrive | kFaultWinch)) != 0u) return kEmcyExternalError;
  if ((flags & kFaultConfigInvalid) != 0u) return kEmcySoftwareConfig;
  if ((flags & kFaultHostAbort) != 0u) return kEmcyDeviceSpecificAbort;
  if ((flags & kFaultHipImplausible) != 0u) return kEmcyHipImplausible;
  if ((flags & kFaultHipStuck) != 0u) return kEmcyHipEncoderStuck;
  if ((flags & kFaultTensionTracking) != 0u) return kEmcyTensionFollowing;
  if ((flags & kFaultHipTorqueTracking) != 0u) return kEmcyTorqueFollowing;
  if ((flags & kFaultSensorNonFinite) != 0u) return kEmcySensor;
  if ((flags & kFaultCommandLink) != 0u) return kEmcyRpdoTimeout;
  if ((flags & kWarningHostCmdRate) != 0u) return kEmcyProtocol;
  return kEmcyErrorReset;
}

// A short name of one flag (for logs and the run's JSON); "?" for a bit without meaning.
constexpr const char* fault_flag_name(FaultFlags flag) {
  switch (flag) {
    case kFaultSyncTimeout: return "sync_timeout";
    case kFaultHipFbTimeout: return "hip_fb_timeout";
    case kFaultWinchFbTimeout: return "winch_fb_timeout";
    case kFaultPostureTimeout: return "posture_timeout";
    case kFaultHipDrive: return "hip_drive";
    case kFaultWinch: return "winch";
    case kFaultConfigInvalid: return "config_invalid";
    case kFaultHostAbort: return "host_abort";
    case kFaultHipImplausible: return "hip_implausible";
    case kFaultHipStuck: return "hip_stuck";
    case kFaultTensionTracking: return "tension_tracking";
    case kFaultHipTorqueTracking: return "hip_torque_tracking";
    case kFaultSensorNonFinite: return "sensor_non_finite";
    case kFaultCommandLink: return "command_link";
    case kWarningHostCmdRate: return "host_cmd_rate";
    default: return "?";
  }
}

// Error register for the set of active faults.
constexpr uint8_t emcy_error_register(FaultFlags active) {
  if (active == 0u) return 0u;
  uint8_t reg = kErrorRegisterGeneric;
  if ((active & (kFaultTimeouts | kFaultCommandLink | kWarningHostCmdRate)) != 0u) {
    reg = static_cast<uint8_t>(reg | kErrorRegisterCommunication);
  }
  if ((active & (kFaultHipDrive | kFaultWinch | kFaultHostAbort | kFaultsPlausibility)) != 0u) {
    reg = static_cast<uint8_t>(reg | kErrorRegisterManufacturer);
  }
  return reg;
}

}  // namespace trunk::fw
