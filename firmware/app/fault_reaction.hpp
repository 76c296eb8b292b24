// What the firmware commands once a fault is latched: a reaction graded by what the fault leaves
// (fault_flags.hpp, kFaultsHipLoopLost), so that the reaction leaves the robot better off than a
// dropped hip would (on the 90 kg robot, zero hip torque upright is a fall from 2 m).
//
//   hip loop lost  -> DriveQuickStop: HIP_CMD QuickStop = 1, torque 0: the drive damps the hip on its
//                     own motor-side velocity, then brakes at standstill (what it also does by itself
//                     on its command timeout, for a firmware that is lost altogether).
//   hip loop intact, by the phase the fault came in:
//     Idle, Boot       -> HoldFourLegs:  θd = 0
//     Running, t < Ts  -> swing policy (the hand is still down: the stand is not pulled from a
//                         faulted robot):  ReturnToFourLegs (default) or Finish
//     Running, t ≥ Ts  -> after-swing policy (the hand is gone):  Finish (default) or ReturnToFourLegs
//     Hold, Done       -> HoldUpright:   θd = θmax
//   ReturnToFourLegs: θd from the measured angle back to 0 along HipMoveTrajectory (bounded speed),
//     the PD torque limited to return_torque_limit_Nm; the trunk stiff (K_high).
//   Finish: the transition goes on as planned — θd(t) and K(t) of the started run, its clock running
//     on from the fault — and ends holding θmax at K_high.
//   The tension is commanded open loop in every reaction (its sensor may be what failed).
// The reaction escalates, never relaxes: a hip-lost flag latched later turns any reaction into the
// quick stop, and so does a hip that no longer follows its set-point (|θ - θd| beyond divergence_rad for
// divergence_cycles in a row): the robot is then coming down whatever the PD does, and a hip held
// against it lands it harder than the drive's damping (measured in the fault matrix: a tension fault
// found 1 s late, 8.1 m/s held against 3.5 m/s damped). ZeroTorque is the reaction before this one (every fault: torque 0, disabled), kept as a
// configuration so that the fault matrix can compare a run with the same fault under both.
//
// Pure: no CAN, no heap, no exceptions.
#pragma once

#include <cstdint>
#include <limits>

#include "app/fault_flags.hpp"
#include "controllers/hip_move_trajectory.hpp"

namespace trunk::fw {

enum class FaultReactionKind : uint8_t {
  None = 0,          // no fault latched
  HoldFourLegs = 1,
  ReturnToFourLegs = 2,
  Finish = 3,
  HoldUpright = 4,
  DriveQuickStop = 5,
  ZeroTorque = 6,    // the legacy reaction (FaultReaction::Config::graded = false)
};

const char* to_string(FaultReactionKind kind);

// The transition's phase when the fault came (the state machine's, before it entered Fault).
enum class FaultPhase : uint8_t { Idle, Swing, AfterSwing, Upright };

class FaultReaction {
 public:
  enum class Policy : uint8_t { ReturnToFourLegs, Finish };

  struct Config {
    bool graded = true;                              // false: ZeroTorque for every fault
    Policy swing = Policy::ReturnToFourLegs;         // fault while Running, t < Ts
    Policy after_swing = Policy::Finish;             // fault while Running, t ≥ Ts
    HipMoveTrajectory::Config return_move{1.0f, 0.5f};  // peak 1 rad/s, at least 0.5 s
    float return_torque_limit_Nm = 800.0f;           // the hip PD's limit on the way back (> 0)
    float divergence_rad = 0.3f;                     // a hip this far from its set-point ...
    uint32_t divergence_cycles = 50;                 // ... for this long: the quick stop (0: never)
  };

  // What the reaction commands this cycle.
  struct Outputs {
    FaultReactionKind kind = FaultReactionKind::None;
    bool hip_controlled = false;   // the hip PD runs (else the drive gets torque 0)
    bool quick_stop = false;       // HIP_CMD QuickStop
    float theta_d_rad = 0.0f;      // with hip_controlled
    float torque_limit_Nm = 0.0f;  // for the PD, 0 = the PD's own configuration
    bool finish_clock = false;     // Finish: the set-points follow the run's clock, finish_t_us
    int64_t finish_t_us = 0;
  };

  FaultReaction() = default;
  explicit FaultReaction(const Config& config) : config_(config) {}
  static bool config_valid(const Config& config);

  // The fault's entry: the phase and transition time of the last cycle before it, the hip angle then
  // measured (the return starts there), θmax.
  void begin(FaultPhase phase, int64_t t_us, float hip_angle_rad, float theta_max_rad);
  // One cycle in Fault with the flags latched so far; each is period_us after the previous one (the
  // first, period_us after begin()'s t_us). The return move starts at the first. hip_error_rad: this
  // cycle's measured angle minus the previous cycle's set-point (NaN: no usable reading, not counted).
  Outputs step(FaultFlags latched, int64_t period_us, float hip_error_rad = kNoReading);

  static constexpr float kNoReading = std::numeric_limits<float>::quiet_NaN();
  void reset() { active_ = false; }
  bool active() const { return active_; }
  const Config& config() const { return config_; }

 private:
  Config config_{};
  bool active_ = false;
  FaultReactionKind kind_ = FaultReactionKind::None;
  float theta_hold_rad_ = 0.0f;
  HipMoveTrajectory move_{};
  int64_t fault_t_us_ = 0;   // the run's clock when the fault came
  int64_t elapsed_us_ = 0;   // since then
  uint32_t diverging_cycles_ = 0;
};

}  // namespace trunk::fw
