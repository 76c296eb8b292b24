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

constexpr FaultFlags kFaultTimeouts =
    kFaultSyncTimeout | kFaultHipFbTimeout | kFaultWinchFbTimeout | kFaultPostureTimeout;
// Faults a ResetFaults command cannot clear: the configuration does not change at run time.
constexpr FaultFlags kFaultsNotResettable = kFaultConfigInvalid;

// CANopen (CiA 301) emergency error codes, sent in EMCY_FW.ErrorCode.
constexpr uint16_t kEmcyErrorReset = 0x0000;          // faults reset / no error
constexpr uint16_t kEmcyHeartbeatTimeout = 0x8130;    // life guard / heartbeat: a cyclic frame stopped
constexpr uint16_t kEmcyExternalError = 0x9000;       // another node (drive, winch) reports a fault
constexpr uint16_t kEmcySoftwareConfig = 0x6100;      // internal software: invalid configuration
constexpr uint16_t kEmcyDeviceSpecificAbort = 0xFF00;  // device specific: transition aborted by the host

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
    default: return "?";
  }
}

// Error register for the set of active faults.
constexpr uint8_t emcy_error_register(FaultFlags active) {
  if (active == 0u) return 0u;
  uint8_t reg = kErrorRegisterGeneric;
  if ((active & kFaultTimeouts) != 0u) reg = static_cast<uint8_t>(reg | kErrorRegisterCommunication);
  if ((active & (kFaultHipDrive | kFaultWinch | kFaultHostAbort)) != 0u) {
    reg = static_cast<uint8_t>(reg | kErrorRegisterManufacturer);
  }
  return reg;
}

}  // namespace trunk::fw
