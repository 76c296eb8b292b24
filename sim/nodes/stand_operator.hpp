// The operator at the stand: the hand (model.md's support) is the robot's, and it is pulled at Ts only
// from a robot whose firmware is running the transition — a START that was refused, or a fault that
// came first, leaves it down, as an operator would not pull the stand from a robot that did not start.
// The operator knows what the bus says, as a person watching the host's screen would: the firmware's
// FW_STATUS (its state: sent at once after each host command and each new fault, else every 100 ms)
// and its heartbeat HB_FW (every cycle, with the fault bit).
//
//   support_release() = the last FW_STATUS said Running, no HB_FW since has had the fault bit, and the
//   heartbeat is alive (one heard within kHeartbeatTimeoutCycles: a silent firmware is not pulled from).
//
// In a fault-free run the firmware reports Running in the cycle of t = 0, so the stand goes at Ts as
// before. The twin asks at every physics step from Ts on (CycleInputs::support_release).
#pragma once

#include <cstdint>

#include "hal/can_frame.hpp"

namespace trunk::sim {

class StandOperator {
 public:
  static constexpr uint32_t kHeartbeatTimeoutCycles = 10;  // the host's own heartbeat watchdog, 10 ms

  void on_frame(const fw::CanFrame& frame);
  void on_cycle() { if (cycles_since_heartbeat_ <= kHeartbeatTimeoutCycles) ++cycles_since_heartbeat_; }
  bool support_release() const {
    return fw_running_ && !fw_fault_ && cycles_since_heartbeat_ <= kHeartbeatTimeoutCycles;
  }

 private:
  uint32_t cycles_since_heartbeat_ = kHeartbeatTimeoutCycles + 1;  // none heard yet
  bool fw_running_ = false;  // the last FW_STATUS's state was Running
  bool fw_fault_ = false;    // a heartbeat with the fault bit since that FW_STATUS
};

}  // namespace trunk::sim
