// The host's HOST_CMD frames (start a transition, abort, reset faults), E2E protected as the DBC says.
// The C++ twin of what host_tools' command script sends on a live bus; the SIL runner uses it.
#pragma once

#include <cstdint>

#include "hal/can_frame.hpp"

namespace trunk::sim {

enum class HostCommand : uint8_t { None = 0, Start = 1, Abort = 2, ResetFaults = 3, Arm = 4 };

struct HostCommandArgs {
  HostCommand command = HostCommand::None;
  double k_low_Nm_rad = 0.0;   // Start only; encoded at the DBC's 0.1 N·m/rad
  double ts_s = 0.0;           // Start only; encoded at 1 ms
  double k_high_Nm_rad = 0.0;  // Start only
};

// Packs one HOST_CMD frame with the given alive counter (0..15). Values outside the signal's range
// are not representable: returns false and leaves `out` untouched (the caller reports the error).
bool make_host_command(const HostCommandArgs& args, uint8_t alive_counter, fw::CanFrame& out);

}  // namespace trunk::sim
