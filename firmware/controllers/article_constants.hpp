#pragma once
// The article's control constants and the project's default calibration, in ONE place.
// Takuma & Kase, "Influence of trunk structure on posture transition from quadrupedalism to
// bipedalism"; see shared/spec/model.md. The twin (double precision) includes this header too, so
// the physical constants are `double`; firmware code converts them to float where it uses them.

#include <cstddef>
#include <cstdint>

namespace trunk::fw {

inline constexpr double kPi = 3.14159265358979323846;

// Hip trajectory: final hip angle (trunk upright, in line with the leg).
inline constexpr double kThetaMax_rad = kPi / 2.0;

// Hip PD gains (the article's K̂p, K̂d).
inline constexpr double kHipKp_Nm_per_rad = 1000.0;
inline constexpr double kHipKd_Nms_per_rad = 5.0;

// Trunk-joint stiffness outside the low-stiffness window (keeps the trunk straight).
inline constexpr double kStiffnessHigh_Nm_per_rad = 5000.0;

// Stiffness schedule: K_low on [0, 5·Ts), cosine blend to K_high on [5·Ts, 8·Ts], K_high after.
inline constexpr int64_t kBlendStart_Ts = 5;
inline constexpr int64_t kBlendEnd_Ts = 8;

// Transition duration Ts accepted from the host.
inline constexpr double kTsMin_s = 0.01;
inline constexpr double kTsMax_s = 60.0;

// Control cycle (1 kHz) and the hold phase after the schedule ends (T_hold).
inline constexpr int64_t kControlPeriod_us = 1000;
inline constexpr double kHold_s = 2.0;

// Winch / tension-sensor range.
inline constexpr double kTensionMax_N = 5000.0;

// Default calibration table, string tension -> trunk-joint stiffness [choice in model.md]:
// linear from 0 N -> 100 N·m/rad to 2000 N -> 5000 N·m/rad. Float because the firmware table is float.
inline constexpr std::size_t kDefaultCalibrationPoints = 2;
inline constexpr float kDefaultCalibrationTension_N[kDefaultCalibrationPoints] = {0.0f, 2000.0f};
inline constexpr float kDefaultCalibrationStiffness_Nm_per_rad[kDefaultCalibrationPoints] = {100.0f,
                                                                                             5000.0f};

}  // namespace trunk::fw
