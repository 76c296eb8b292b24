// The lockstep turn frame of a HIL run with the fault gateway (sim/faults/fault_gateway.hpp): not a DBC
// frame (its highest id is 0x704) and never on a robot's bus. The twin sends it after its cycle's frames,
// the gateway passes it to the firmware after what the faults let through, trunk-fw --lockstep-turns
// steps once per turn and answers with one after its frames, which the gateway passes back to the twin.
#pragma once

#include <cstdint>

namespace trunk::fw {

constexpr uint32_t kLockstepTurnId = 0x7F0;

}  // namespace trunk::fw
