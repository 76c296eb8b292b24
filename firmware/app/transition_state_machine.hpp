// The transition's state machine (pure: no CAN, no controllers' state; the core wires it).
//
//   Boot --boot(ok)--> Idle --start (accepted)--> Running --t ≥ 8·Ts--> Hold --t ≥ 8·Ts+hold--> Done
//   any state --raise_faults--> Fault;   Fault | Done --reset_faults--> Idle
//
// Time: the transition clock t is counted in cycles × control_period_us. A start accepted in Idle is
// pending until the first cycle whose SYNC came after it: that cycle is t = 0 (the node tells
// on_cycle() whether this cycle's SYNC followed the start request). Each later cycle adds one period.
// The phase of a cycle is decided from its t: Running on [0, 8·Ts), Hold on [8·Ts, 8·Ts + hold),
// Done from 8·Ts + hold on (hold = 0 skips Hold). Ts is rounded once to whole µs.
//
// Start is refused, with a CmdResult and nothing applied, unless: the state is Idle with no start
// pending (WrongState), the robot's inputs are live (WrongState), all parameters are finite
// (NotFinite), ts_min ≤ Ts ≤ ts_max (TsOutOfRange), k_min ≤ K_low ≤ k_max (KLowOutOfRange) and
// k_min ≤ K_high ≤ k_max (KHighOutOfRange), k_min/k_max being the calibration table's stiffness
// range — checked in that order. The limits allow a relative 1e-6 for the float decoding of a limit
// sent on the bus; an accepted value is then put exactly inside its range.
// ResetFaults is accepted in Fault and Done, unless a latched fault cannot be reset (configuration).
#pragma once

#include <cstdint>

#include "app/fault_flags.hpp"
#include "app/firmware_config.hpp"
#include "controllers/stiffness_schedule.hpp"

namespace trunk::fw {

// Values as in the DBC's VAL_ tables of FW_STATUS.State and FW_STATUS.CmdResult.
enum class NodeState : uint8_t { Boot = 0, Idle = 1, Running = 2, Hold = 3, Done = 4, Fault = 5 };
enum class CmdResult : uint8_t {
  Accepted = 0,
  TsOutOfRange = 1,
  KLowOutOfRange = 2,
  KHighOutOfRange = 3,
  NotFinite = 4,
  WrongState = 5,
  UnknownCommand = 6,
  TooFast = 7,  // sooner than HOST_CMD's minimum interval: not applied
  NotArmed = 8,       // Start / ResetFaults without the matching Arm (arming.hpp)
  AuthFailed = 9,     // HOST_AUTH's MAC wrong (command_authenticator.hpp)
  AuthStale = 10,     // HOST_AUTH's freshness not above the last accepted: a replay
  AuthMissing = 11,   // no HOST_AUTH within the pairing window, or one with no command waiting
  AuthLockedOut = 12, // a burst of failures: refused unverified for a while
};

const char* to_string(NodeState state);
const char* to_string(CmdResult result);

class TransitionStateMachine {
 public:
  using Params = StiffnessSchedule::Params;  // k_low, k_high [N·m/rad], ts_s [s]

  // Reads the control period, hold, Ts range and K_high default of `config`; k_min/k_max are the
  // ends of its calibration table's stiffness column.
  TransitionStateMachine() : TransitionStateMachine(FirmwareConfig{}) {}
  explicit TransitionStateMachine(const FirmwareConfig& config);

  // Period > 0, hold finite and ≥ 0, 0 < ts_min ≤ ts_max finite, a table of 2..kMaxPoints points
  // with 0 ≤ k_min ≤ k_max finite, k_high_default inside [k_min, k_max].
  static bool config_valid(const FirmwareConfig& config);

  // Leaves Boot: Idle if config_faults == 0 (and the config is valid), else Fault with those flags
  // (an invalid config adds kFaultConfigInvalid). No effect outside Boot.
  void boot(FaultFlags config_faults);

  CmdResult start(const Params& params, bool inputs_live);
  CmdResult reset_faults();
  // Latches `flags` and enters Fault (from any state; a pending start is dropped). Returns the
  // flags that were not latched before (0: nothing new).
  FaultFlags raise_faults(FaultFlags flags);

  // One control cycle. sync_after_start: this cycle's SYNC was received after the pending start.
  void on_cycle(bool sync_after_start);

  NodeState state() const { return state_; }
  bool start_pending() const { return start_pending_; }
  int64_t t_us() const { return t_us_; }  // transition time of the current cycle (0 before any start)
  FaultFlags fault_flags() const { return faults_; }
  // The parameters in force: those of the last accepted start, else {K_high default for all, Ts 1 s}.
  const Params& params() const { return params_; }
  int64_t running_end_us() const { return running_end_us_; }  // 8·Ts
  int64_t hold_end_us() const { return hold_end_us_; }        // 8·Ts + hold

 private:
  void update_phase();

  int64_t control_period_us_;
  float ts_min_s_;
  float ts_max_s_;
  float k_min_Nm_per_rad_ = 0.0f;  // the table's range (set when the configuration is valid)
  float k_max_Nm_per_rad_ = 0.0f;
  bool config_ok_;
  int64_t hold_us_ = 0;
  NodeState state_ = NodeState::Boot;
  FaultFlags faults_ = 0;
  bool start_pending_ = false;
  Params params_{};
  Params pending_params_{};
  int64_t t_us_ = 0;
  int64_t running_end_us_ = 0;
  int64_t hold_end_us_ = 0;
};

}  // namespace trunk::fw
