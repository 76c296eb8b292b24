// Plausibility checks on the robot's measurements, one per fault a safety reviewer expects (pure: the
// core calls step() once per cycle with what it knows; no CAN, no heap). Each condition has its fault
// flag (fault_flags.hpp), its EMCY code (emcy_error_code) and a counter (Counters).
//
//   hip reading (HIP_FB, each fresh one)   rejected — not used, the last command is held (degrade) —
//     when the angle is the wire's "no valid reading" marker or non-finite, |θ| > hip_angle_bound,
//     |θ̇| > hip_velocity_bound, or θ disagrees with the last accepted reading integrated with the
//     trapezoid of the two velocities by more than hip_jump_tolerance per cycle of gap. After
//     hip_implausible_cycles rejected readings in a row: kFaultSensorNonFinite (marker / non-finite) or
//     kFaultHipImplausible.
//   stuck encoder                         the accepted angle has not changed by a single step while the
//     drive's velocity (its own motor-side measurement), integrated since the angle last changed, says
//     the hip moved by more than stuck_travel: kFaultHipStuck. A still hip (or one blocked by its
//     support: a rigid trunk's hip stays exactly still while the target moves by 0.14 rad at Ts 0.3 s,
//     measured) has no velocity, so the target's travel is no evidence and is not used.
//   hip torque (enabled, each fresh HIP_FB)  the drive's measured torque differs from the previous
//     cycle's command by more than max(torque_tolerance, torque_tolerance_fraction·|τ|) for
//     torque_fault_cycles in a row (saturation, a drive that does not follow): kFaultHipTorqueTracking.
//   tension (loop closed, each fresh WINCH_FB) measured below tension_lost_fraction of a set-point
//     above tension_lost_min_setpoint for tension_lost_cycles (snap, dropout), or measured or command
//     off the set-point by more than max(tension_tolerance, tension_tolerance_fraction·sp) for
//     tension_fault_cycles (jam, stuck or drifting sensor): kFaultTensionTracking.
//   command link                           the drive or the winch reports CommandTimeout (it does not
//     get the firmware's commands): kFaultCommandLink at once.
// A count of 0 cycles (or a travel of 0) switches its check off. Conditions are evaluated only while `watching` (outside Boot and Fault); the core latches what step()
// reports.
#pragma once

#include <cstdint>

#include "app/fault_flags.hpp"

namespace trunk::fw {

class FaultMonitor {
 public:
  struct Config {
    float hip_angle_bound_rad = 3.5f;        // the hip's travel is well inside ±π
    float hip_velocity_bound_rad_s = 60.0f;  // HIP_FB carries ±65.5 rad/s
    float hip_jump_tolerance_rad = 0.02f;    // per cycle of gap
    uint32_t hip_implausible_cycles = 3;
    float stuck_travel_rad = 0.005f;  // 500 steps of HIP_FB's 1e-5 rad
    float torque_tolerance_Nm = 20.0f;
    float torque_tolerance_fraction = 0.1f;
    uint32_t torque_fault_cycles = 20;
    float tension_lost_fraction = 0.25f;
    float tension_lost_min_setpoint_N = 200.0f;
    uint32_t tension_lost_cycles = 100;
    float tension_tolerance_N = 100.0f;
    float tension_tolerance_fraction = 0.2f;
    uint32_t tension_fault_cycles = 1000;  // > the winch's settling: with a lag of 0.2 s, 500 trips (measured)
  };

  struct Inputs {
    bool watching = false;               // a controlling state (not Boot, not Fault)
    float dt_s = 0.001f;
    bool hip_fresh = false;              // a HIP_FB since the previous cycle
    float hip_angle_rad = 0.0f;
    float hip_velocity_rad_s = 0.0f;
    bool hip_angle_invalid = false;      // the wire's "no valid reading" marker
    float hip_torque_measured_Nm = 0.0f;
    bool last_hip_enable = false;        // the previous cycle's command
    float last_hip_torque_Nm = 0.0f;
    bool winch_fresh = false;            // a WINCH_FB since the previous cycle
    float tension_N = 0.0f;
    bool last_loop_closed = false;       // the previous cycle closed the tension loop
    float last_tension_setpoint_N = 0.0f;
    float last_tension_command_N = 0.0f;
    bool drive_command_timeout = false;  // reported in HIP_FB / WINCH_FB
    bool winch_command_timeout = false;
  };

  struct Outputs {
    FaultFlags detected = 0;  // conditions met this cycle
    bool hip_usable = false;  // this cycle has a fresh, plausible hip reading
    float hip_angle_rad = 0.0f;  // the last accepted reading
    float hip_velocity_rad_s = 0.0f;
  };

  struct Counters {
    uint32_t hip_rejected = 0;        // hip readings not used (implausible or invalid)
    uint32_t hip_stuck = 0;           // cycles the stuck condition held
    uint32_t torque_mismatch = 0;     // cycles the torque differed
    uint32_t tension_mismatch = 0;    // cycles the tension was off
    uint32_t command_link = 0;        // feedback frames reporting a command timeout
  };

  FaultMonitor() : FaultMonitor(Config{}) {}
  explicit FaultMonitor(const Config& config) : config_(config) {}

  Outputs step(const Inputs& in);
  // After a fault reset: counts start afresh (the last accepted reading is kept).
  void reset();
  const Counters& counters() const { return counters_; }
  const Config& config() const { return config_; }

 private:
  bool hip_plausible(const Inputs& in, bool& invalid) const;

  Config config_;
  Counters counters_{};
  bool have_hip_ = false;
  float hip_angle_rad_ = 0.0f, hip_velocity_rad_s_ = 0.0f;
  uint32_t hip_gap_cycles_ = 1;
  uint32_t rejected_in_row_ = 0;
  bool stuck_ref_ = false;
  float stuck_angle_rad_ = 0.0f;
  float stuck_travel_rad_ = 0.0f;  // ∫θ̇ dt since the angle last changed
  uint32_t torque_in_row_ = 0;
  uint32_t tension_lost_in_row_ = 0, tension_off_in_row_ = 0;
};

}  // namespace trunk::fw
