// The firmware's control core: what one control cycle computes from the robot's measurements,
// with neither the HAL nor CAN (FirmwareNode decodes frames into a SensorSnapshot, calls step()
// and encodes the Commands).
//
// Per cycle (step):
//   1. Watchdogs on what arrived since the previous cycle (only once init() ran): a timeout
//      latches its fault (Commands::new_faults tells which flags are news). The plausibility checks
//      (FaultMonitor, fault_monitor.hpp) judge the fresh readings: an implausible hip reading is not
//      used, and a condition that persists latches its fault too.
//   2. The state machine's cycle: this cycle's state and transition time t.
//   3. Set-points by state: Idle θd = 0, K = K_high; Running/Hold θd = HipTrajectory(t),
//      K = StiffnessSchedule(t); Done θd = θmax, K = K_high; Boot: K = K_high, the hip disabled;
//      Fault: the graded reaction (fault_reaction.hpp) — the hip held, brought back to four legs or
//      the transition finished (K(t) of the run) while the hip's loop is intact, else the drive's
//      quick stop; K = K_high unless finishing.
//      K is the trunk's stiffness set-point [N·m/rad] (K_low … K_high), not the hip's gain.
//      The plausibility checks go on in Fault as long as the reaction controls the hip, so that a
//      hip fault on the way escalates it to the quick stop.
//   4. Controllers: τ = HipPdController(θ, θ̇, θd), enabled (torque-limited on a return to four
//      legs) — in Boot and in a reaction that does not control the hip τ = 0, disabled.
//      Without a fresh plausible hip reading this cycle (HIP_FB lost, rejected or implausible) the
//      previous cycle's torque is held (degrade: no stale value goes into the law; the watchdog or
//      the plausibility check ends it within 10 / 3 cycles).
//      T = TensionLoop(calibration⁻¹(K), measured) — in Fault/Boot, or before any tension was
//      measured, the set-point itself (open loop, and the loop resumes bumplessly from it); without a
//      fresh WINCH_FB the previous command is held.
//
// Host commands and faults reported by the robot take effect at once (start, reset_faults,
// raise_faults), between cycles; the results follow the state machine's rules.
//
// No heap, no exceptions, no RTTI.
#pragma once

#include <cstdint>

#include "app/fault_flags.hpp"
#include "app/fault_monitor.hpp"
#include "app/fault_reaction.hpp"
#include "app/firmware_config.hpp"
#include "app/transition_state_machine.hpp"
#include "app/watchdog.hpp"
#include "controllers/calibration_table.hpp"
#include "controllers/hip_pd_controller.hpp"
#include "controllers/hip_trajectory.hpp"
#include "controllers/stiffness_schedule.hpp"
#include "controllers/tension_loop.hpp"

namespace trunk::fw {

// The robot's measurements as the core sees them at a cycle.
struct SensorSnapshot {
  float hip_angle_rad = 0.0f;       // latest HIP_FB
  float hip_velocity_rad_s = 0.0f;
  float tension_N = 0.0f;           // latest WINCH_FB
  bool tension_measured = false;    // a tension has been received: the winch loop can close
  bool hip_angle_invalid = false;   // the latest HIP_FB's angle is the wire's "no valid reading"
  float hip_torque_measured_Nm = 0.0f;  // latest HIP_FB: the torque the drive applied
  bool drive_command_timeout = false;   // latest HIP_FB / WINCH_FB report a command timeout
  bool winch_command_timeout = false;
  Watchdog::Inputs arrived{};       // which sources reported since the previous cycle
  bool sync_after_start = false;    // this cycle's SYNC came after the pending start
};

// What one cycle commands, and the set-points it came from (for telemetry).
struct Commands {
  float hip_torque_Nm = 0.0f;
  bool hip_enable = false;
  bool hip_quick_stop = false;       // the drive's own damping quick stop (a fault of the hip's loop)
  float winch_tension_N = 0.0f;      // the winch is always enabled: the trunk stays stiff
  FaultFlags new_faults = 0;         // latched by this cycle's watchdogs and not latched before

  float theta_d_rad = 0.0f;
  float stiffness_setpoint_Nm_per_rad = 0.0f;
  float tension_setpoint_N = 0.0f;
  bool hip_torque_saturated = false;    // the configured torque limit acted
  bool hip_pd_invalid = false;          // the PD law had unusable input: torque 0
  bool tension_saturated = false;
  bool tension_lookup_clamped = false;  // K fell (by rounding) outside the table: its end's tension used
  bool hip_held = false;                // no usable hip reading: the previous torque held (degrade)
  FaultReactionKind reaction = FaultReactionKind::None;  // in Fault: what the reaction does
};

class TransitionCore {
 public:
  struct InitResult {
    ConfigError config_error = ConfigError::None;
    CalibrationStatus calibration_status = CalibrationStatus::Ok;
  };

  explicit TransitionCore(const FirmwareConfig& config);

  // Checks the configuration (check_config): Boot -> Idle, or Fault with kFaultConfigInvalid (the
  // default table then stays in use for the safe state's tension). Faults raised before init()
  // stay latched. Only the first call has an effect.
  InitResult init();
  bool initialized() const { return initialized_; }

  // The host's commands (the state machine's rules; a reset also restarts the watchdogs' counts).
  CmdResult start(const TransitionStateMachine::Params& params);
  CmdResult reset_faults();
  // Latches `flags` (-> Fault); returns the flags not latched before.
  FaultFlags raise_faults(FaultFlags flags) { return sm_.raise_faults(flags); }

  Commands step(const SensorSnapshot& sensors);

  const FirmwareConfig& config() const { return config_; }
  NodeState state() const { return sm_.state(); }
  FaultFlags fault_flags() const { return sm_.fault_flags(); }
  bool start_pending() const { return sm_.start_pending(); }
  int64_t t_us() const { return sm_.t_us(); }
  const TransitionStateMachine::Params& params() const { return sm_.params(); }
  const FaultMonitor::Counters& monitor_counters() const { return monitor_.counters(); }
  FaultReactionKind reaction() const { return last_reaction_; }

 private:
  FaultPhase phase_of_last_cycle() const;
  FirmwareConfig config_;
  bool initialized_ = false;
  CalibrationTable calibration_{};
  TransitionStateMachine sm_{};
  Watchdog watchdog_;
  HipTrajectory trajectory_;
  HipPdController hip_pd_;
  HipPdController return_pd_;  // the same law, torque-limited for the return to four legs
  StiffnessSchedule schedule_{};
  TensionLoop tension_loop_;
  FaultMonitor monitor_;
  FaultReaction reaction_;
  // The previous cycle's commands (held in degrade, compared by the monitor).
  bool have_last_ = false;
  bool last_hip_enable_ = false;
  float last_hip_torque_Nm_ = 0.0f;
  bool last_loop_closed_ = false;
  float last_tension_setpoint_N_ = 0.0f;
  float last_tension_command_N_ = 0.0f;
  // The last cycle before a fault, where the reaction starts from.
  NodeState last_state_ = NodeState::Boot;
  int64_t last_t_us_ = 0;
  float last_hip_angle_rad_ = 0.0f;  // the last usable hip reading
  float last_theta_d_rad_ = 0.0f;      // the previous cycle's hip set-point (the reaction's divergence)
  FaultReactionKind last_reaction_ = FaultReactionKind::None;
};

}  // namespace trunk::fw
