#include "hil/firmware_status_names.hpp"

#include "trunk_can_meta.hpp"

namespace trunk::sim {

const char* fw_state_name(uint8_t s) { return can::meta::fw_status_state_name(s); }
const char* cmd_result_name(uint8_t r) { return can::meta::fw_status_cmd_result_name(r); }

}  // namespace trunk::sim
