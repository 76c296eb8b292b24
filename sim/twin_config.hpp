// Every parameter of one twin run (model.md: robot, contacts, stiffness mechanism, run protocol,
// integration). Each [choice] of model.md is a field here with model.md's default. validate() is the one
// entry check: it throws std::invalid_argument with a one-line message naming the bad field.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>

#include "calibration_table.hpp"
#include "contact_model.hpp"
#include "hip_drive_response.hpp"
#include "robot_constants.hpp"
#include "robot_spec.hpp"

namespace trunk::sim {

// model.md, Contacts, `support` [choice]:
//   ArmGround (default): hand on a massless arm of the link holding the trunk point arm_attach_distance_m
//     from the hip, plus a lower-body point at the same ground place (x_toe + 0.5 m, 0).
//   Arm: the hand alone. Ground: the lower-body point alone.
//   Trunk: a world-fixed support at (x_toe + 0.5 m, the trunk's initial height) pushing up on the trunk's
//     material point that starts above it (a horizontal surface at that height, contact model relative to it).
//   Both: Trunk and Ground. None: no support (test fixtures).
enum class SupportMode { ArmGround, Arm, Ground, Trunk, Both, None };
const char* support_mode_name(SupportMode mode);
// "arm+ground", "arm", "ground", "trunk", "both", "none"; throws std::invalid_argument otherwise.
SupportMode parse_support_mode(const std::string& name);

struct TwinConfig {
  // Robot
  RobotSpec robot{};
  double trunk_damping_Nms_rad = kTrunkDamping_Nms_rad;  // Kd of every trunk joint

  // Stiffness mechanism: the winch sets the string tension, the table maps tension to joint stiffness.
  CalibrationTable calibration{};
  double tension_tau_s = kTensionTau_s;  // winch first-order lag; 0 = ideal (tension = command)
  double tension_max_N = kTensionMax_N;  // winch range: commands are saturated to [0, tension_max_N]
  // The real discs' stiffness against the calibration (robot_parameters.hpp): Kp = scale * table(T).
  double disc_stiffness_scale = kDiscStiffnessScale;
  // Tension at t = -settle; unset = the tension for K_high through the table (the trunk holds horizontal).
  std::optional<double> initial_tension_N{};

  // Contacts
  ContactParams contact{};
  bool contacts_enabled = true;  // false: no contact force at all (free-flight fixtures)
  SupportMode support = SupportMode::ArmGround;
  double support_ahead_of_toe_m = kSupportAheadOfToe_m;  // l_a
  double arm_attach_distance_m = kArmAttachDistance_m;
  bool remove_support_at_ts = true;  // false: the support stays for the whole run

  // The hip's drive and encoder as built (robot_parameters.hpp; defaults: model.md's ideal ones)
  HipDriveResponse hip_drive{};
  double hip_encoder_offset_rad = kHipEncoderOffset_rad;  // the hip angle sensor reads angle + offset

  // Run protocol (times from the transition start t = 0)
  double ts_s = std::numeric_limits<double>::quiet_NaN();  // transition time Ts: required, > 0
  double settle_s = kSettle_s;                              // start at t = -settle_s
  double hold_s = kHold_s;                                  // run ends at 8*Ts + hold_s
  bool stop_at_failure = true;  // finished() at the first failure (false: physics may go on, outcome frozen)
  // [choice] Early success (0 = off: simulate to t_end as model.md's protocol says). When > 0, a run whose
  // support is gone (t >= Ts), that has come within the upright tolerance (t_upright set) and that stays
  // upright by the outcome's criterion (head >= upright_head_fraction * trunk length above the hip, whole-body
  // COM over the foot) and at rest (kinetic energy <= rest_energy_J) at every cycle boundary for
  // decide_success_s is ended there as a success (t_end_s = that boundary). A test runs a set of points
  // both ways and finds the same outcome and time fields.
  double decide_success_s = 0.0;
  double rest_energy_J = kRestEnergy_J;
  double lower_body_pitch_limit_rad = 0.0;  // [choice] 0 = off; else |pitch| beyond it is a fall
  double upright_head_fraction = kUprightHeadFraction;
  double upright_tolerance_rad = kUprightToleranceAngle_rad;
  double divergence_energy_J = kDivergenceEnergy_J;

  // Integration
  double control_period_s = kControlPeriod_s;  // one step_cycle(); must be a multiple of both dt below
  double dt_support_s = kDtSupport_s;          // physics step while the support is present (and settling)
  double dt_s = kDt_s;                         // physics step once the support is removed
  double gravity_m_s2 = kGravity_m_s2;         // 0 for zero-gravity fixtures
  // How the contact law's velocity terms are stepped (contact_model.hpp): Explicit (the law at the step's
  // start), ImplicitDamping (viscous terms at the step's end) or Implicit (the whole velocity dependence
  // at the step's end, sticking when neither friction branch is consistent). The law is the same.
  // Implicit by default: explicitly stepped, the hand's friction alternates sign every step and the hand
  // creeps instead of sticking, so results depend on dt_support_s (README, integration step).
  ContactIntegration contact_integration = ContactIntegration::Implicit;
  // The trunk joints' damping -Kd * rate stepped at the end-of-step rates (with the contacts, through the
  // chain's mass matrix) instead of the step's start. Implicit by default: stepped explicitly, Kd = 50
  // diverges at dt = 0.5 ms in models B and C and at 1 ms in A (README, integration step).
  bool implicit_trunk_damping = true;

  void validate() const;

  // Derived (validate() first):
  double t_end_s() const { return 8.0 * ts_s + hold_s; }
  int substeps_support() const;  // control_period_s / dt_support_s
  int substeps() const;          // control_period_s / dt_s
  int64_t settle_cycles() const;  // settle_s / control_period_s
  int64_t end_cycle() const;      // first cycle boundary at or after t_end (cycles counted from -settle)
  double initial_tension_or_default_N() const;
};

// TwinConfig::implicit_trunk_damping as its command-line word, "implicit" or "explicit", and back (throws
// std::invalid_argument naming `option` on any other word).
const char* trunk_damping_name(bool implicit_trunk_damping);
bool parse_trunk_damping(const std::string& option, const std::string& name);

}  // namespace trunk::sim
