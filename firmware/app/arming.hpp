// Arming: nothing moves the robot unless its operator meant it. An authenticated Arm arms one command —
// a Start in Idle, a ResetFaults in Fault or Done (ResetFaults puts the node in Idle, whose hip hold moves
// the hip) — for `window_cycles`; the command it served, an Abort, a new fault or the window's end
// disarm. Pure bookkeeping on the node's cycle count.
#pragma once

#include <cstdint>

#include "app/transition_state_machine.hpp"

namespace trunk::fw {

class Arming {
 public:
  enum class Armed : uint8_t { Nothing, Start, ResetFaults };

  explicit Arming(uint32_t window_cycles) : window_cycles_(window_cycles) {}

  // Accepted (armed for the state's command) or WrongState (Boot, Running, Hold; Idle with a start pending).
  CmdResult arm(NodeState state, bool start_pending, uint64_t cycle);
  bool allows(Armed command, uint64_t cycle) const { return armed(cycle) == command; }
  Armed armed(uint64_t cycle) const;
  void disarm() { armed_ = Armed::Nothing; }

 private:
  uint32_t window_cycles_;
  Armed armed_ = Armed::Nothing;
  uint64_t armed_at_cycle_ = 0;
};

}  // namespace trunk::fw
