#include "hil/firmware_status_names.hpp"

#include "trunk_can.h"

namespace trunk::sim {

const char* fw_state_name(uint8_t s) {
  switch (s) {
    case TRUNK_CAN_FW_STATUS_STATE_BOOT_CHOICE: return "Boot";
    case TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE: return "Idle";
    case TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE: return "Running";
    case TRUNK_CAN_FW_STATUS_STATE_HOLD_CHOICE: return "Hold";
    case TRUNK_CAN_FW_STATUS_STATE_DONE_CHOICE: return "Done";
    case TRUNK_CAN_FW_STATUS_STATE_FAULT_CHOICE: return "Fault";
    default: return "?";
  }
}

const char* cmd_result_name(uint8_t r) {
  static const char* names[] = {"Accepted",  "TsOutOfRange", "KLowOutOfRange", "KHighOutOfRange",
                                "NotFinite", "WrongState",   "UnknownCommand"};
  return r < 7 ? names[r] : "?";
}

}  // namespace trunk::sim
