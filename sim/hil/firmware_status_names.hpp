// The names of the firmware's FW_STATUS values, for messages and the run report: the DBC's value tables,
// generated into trunk_can_meta.hpp.
#pragma once

#include <cstdint>

namespace trunk::sim {

const char* fw_state_name(uint8_t state);        // FW_STATUS.State: "Boot", "Idle", ...; "?" otherwise
const char* cmd_result_name(uint8_t result);     // FW_STATUS.CmdResult: "Accepted", ...; "?" otherwise

}  // namespace trunk::sim
