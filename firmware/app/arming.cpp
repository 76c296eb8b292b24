#include "app/arming.hpp"

namespace trunk::fw {

CmdResult Arming::arm(NodeState state, bool start_pending, uint64_t cycle) {
  if (state == NodeState::Idle && !start_pending) {
    armed_ = Armed::Start;
  } else if (state == NodeState::Fault || state == NodeState::Done) {
    armed_ = Armed::ResetFaults;
  } else {
    return CmdResult::WrongState;
  }
  armed_at_cycle_ = cycle;
  return CmdResult::Accepted;
}

Arming::Armed Arming::armed(uint64_t cycle) const {
  return cycle - armed_at_cycle_ < window_cycles_ ? armed_ : Armed::Nothing;
}

}  // namespace trunk::fw
