// Every number of shared/spec/model.md that the twin uses, in one place, SI units.
// Names say the unit. Values marked [choice] are model.md's named choices (their defaults); the twin's
// config structs take their defaults from here, so each choice can be varied per run.
#pragma once

#include "controllers/article_constants.hpp"  // the article's control constants (firmware/, shared)

namespace trunk::sim {

// ---- Frame -------------------------------------------------------------------------------------
inline constexpr double kPi = fw::kPi;
inline constexpr double kGravity_m_s2 = 9.81;

// ---- Lower body: foot + leg, one rigid body (the ankle does not rotate) ------------------------
inline constexpr double kFootLength_m = 0.5;  // uniform rod along x at ground level [choice: shape]
inline constexpr double kFootMass_kg = 5.0;
inline constexpr double kLegLength_m = 1.0;   // uniform rod along y, foot's middle up to the hip [choice: shape]
inline constexpr double kLegMass_kg = 40.0;
// The ankle is at the middle of the foot: heel and toe are half a foot length behind and ahead of it.

// ---- Trunk and head ------------------------------------------------------------------------------
inline constexpr double kTrunkLength_m = 1.0;           // presets: 1.0 m in total
inline constexpr double kTrunkMassPerLength_kg_m = 40.0;  // presets: each link's mass proportional to its length
inline constexpr double kHeadMass_kg = 5.0;               // point mass at the trunk's tip

// ---- Trunk joints: rubber-disc spring-dampers tau_i = -Kp(t)*theta_i - Kd*theta_i_dot -----------
inline constexpr double kTrunkDamping_Nms_rad = 10.0;  // Kd (the article also studies 1 and 50)

// ---- Contacts: penalty model applied at named points ----------------------------------------------
inline constexpr double kContactStiffness_N_m = 1.0e4;      // Ktp
inline constexpr double kContactDamping_Ns_m = 1.0e3;       // Ktd
inline constexpr double kFrictionCoefficient = 0.4;         // mu
inline constexpr double kFrictionViscous_Ns_m = 1.0e3;      // K^td
inline constexpr double kSupportAheadOfToe_m = 0.5;         // l_a: the support is 0.5 m ahead of the toe
inline constexpr double kArmAttachDistance_m = 0.75;        // [choice] arm on the link holding the trunk
                                                            // point 0.75 m from the hip (link below a joint)

// ---- Run protocol ---------------------------------------------------------------------------------
inline constexpr double kSettle_s = 1.0;              // [choice] T_settle
inline constexpr double kUprightHeadFraction = 0.8;   // [choice] upright: head >= 0.8 * trunk length above hip
inline constexpr double kUprightToleranceAngle_rad = 5.0 * kPi / 180.0;  // t_upright: within 5 deg of upright
inline constexpr double kDivergenceEnergy_J = 1.0e5;  // [choice] 'diverged' when the mechanical energy
                                                      // exceeds this (about 80x the largest real one)
inline constexpr double kRestEnergy_J = 0.01;         // [choice] early success: 'at rest' at or below this
                                                      // kinetic energy (90 kg moving at 1.5 cm/s)
inline constexpr double kSweepDecideSuccess_s = 2.0;  // [choice] sweeps end a success once upright and at
                                                      // rest for this long (TwinConfig::decide_success_s)

// ---- Integration [choices] ------------------------------------------------------------------------
// One physics step per 1 kHz control cycle, the largest step the cycle allows: with the contacts and the
// trunk joints' damping stepped implicitly (the defaults), halving it changes 0 of the 144-run set's outcomes
// at Kd 10 and 50 (1 at Kd 1), the peak hip torque by <= 0.42 %, and 0.19 % of the article's maps (README,
// integration step). Explicit contacts need dt_support_s <= 0.0625 ms; explicit trunk damping at Kd 50
// needs <= 0.25 ms (models B, C).
inline constexpr double kDtSupport_s = 1e-3;  // physics step while the support is present (t < Ts), settling
inline constexpr double kDt_s = 1e-3;         // physics step after the support is removed
inline constexpr double kExplicitStableDtSupport_s = 0.0625e-3;  // the largest stable dt_support_s with
                                                                 // explicit contacts (the hand's friction)

// ---- The article's control constants: one place for the firmware and the twin ----------------------
inline constexpr double kThetaMax_rad = fw::kThetaMax_rad;
inline constexpr double kHipKp_Nm_rad = fw::kHipKp_Nm_per_rad;
inline constexpr double kHipKd_Nms_rad = fw::kHipKd_Nms_per_rad;
inline constexpr double kStiffnessHigh_Nm_rad = fw::kStiffnessHigh_Nm_per_rad;  // K_high
inline constexpr double kHold_s = fw::kHold_s;                                   // [choice] T_hold
inline constexpr double kControlPeriod_s = static_cast<double>(fw::kControlPeriod_us) * 1e-6;  // 1 kHz
inline constexpr double kTensionMax_N = fw::kTensionMax_N;  // winch / sensor range
// Default calibration table [choice]: linear, 0 N -> 100 N.m/rad, 2000 N -> 5000 N.m/rad (exact in float).
static_assert(fw::kDefaultCalibrationPoints == 2, "the twin's default table mirrors the firmware's 2 points");
inline constexpr double kCalibrationTension_N[2] = {static_cast<double>(fw::kDefaultCalibrationTension_N[0]),
                                                    static_cast<double>(fw::kDefaultCalibrationTension_N[1])};
inline constexpr double kCalibrationStiffness_Nm_rad[2] = {
    static_cast<double>(fw::kDefaultCalibrationStiffness_Nm_per_rad[0]),
    static_cast<double>(fw::kDefaultCalibrationStiffness_Nm_per_rad[1])};
inline constexpr double kTensionTau_s = 0.0;  // [choice] winch first-order lag; 0 = ideal (the article)

// ---- A physical trunk's deviations from the model (robot_parameters.hpp), model.md's ideal by default -----
// Each default leaves the twin's floating-point operations as they are: a scale of 1 is never applied, a
// zero delay or lag is skipped (the invariant runs pin this).
inline constexpr double kDiscStiffnessScale = 1.0;  // the real discs' Kp = scale * calibration(T)
inline constexpr double kHipDriveDelay_s = 0.0;     // the drive's dead time, whole control cycles
inline constexpr double kHipDriveTau_s = 0.0;       // its current loop's first-order lag; 0 = ideal
inline constexpr double kHipTorqueScale = 1.0;      // its torque constant's error: torque = scale * command
inline constexpr double kHipEncoderOffset_rad = 0.0;  // the hip encoder reads the angle plus this

// The hip drive's fallback, as a physical drive would be configured (beyond model.md): the damping of its
// quick stop on its command timeout, in its fault state or when commanded (HIP_CMD QuickStop), and the
// standstill at which it then turns its power stage off (the dynamic brake goes on damping any motion).
inline constexpr double kDriveQuickStopDamping_Nms_rad = 300.0;
inline constexpr double kDriveStandstillSpeed_rad_s = 0.02;
inline constexpr uint32_t kDriveStandstillCycles = 200;
// What the drive can give to its damping: its peak torque (the hip's ~1 400 N.m); faster than
// limit / D the damping torque saturates there.
inline constexpr double kDriveDampingTorqueLimit_Nm = 1400.0;
// The twin steps that damping explicitly at its physics step: D * dt at most this, N.m.s^2/rad (measured on
// model A: 300 x 1 ms is stable; 500 x 1 ms limit-cycles at the drive's torque limit).
inline constexpr double kDriveDampingStepMax_Nms2_rad = 0.3;

}  // namespace trunk::sim
