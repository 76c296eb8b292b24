// The physical parameters a robot file (--robot-file) may set beside the twin's other options, and that
// identification fits: one table of name (the trunk-sim long option without its dashes), model.md's
// default, unit and physical range. The one source: the options are made from it (twin_cli_options.cpp),
// TwinConfig::validate checks its ranges, `trunk-sim parameters --json` prints it for the host tools
// (trunk_tools/robot_file.py). A value outside its range is refused, never clamped.
#pragma once

#include <string>

#include "robot_constants.hpp"

namespace trunk::sim {

struct RobotParameter {
  const char* name;      // long option without "--", and the robot file's key
  double default_value;  // model.md's value (robot_constants.hpp)
  const char* unit;      // SI; "1" for a ratio
  double min, max;       // physical range, both included
  const char* help;
};

// Per-link masses (--masses) are a list: each link's range is kLinkMassRange_kg.
inline constexpr double kLinkMassMin_kg = 0.1, kLinkMassMax_kg = 1000.0;

inline constexpr RobotParameter kRobotParameters[] = {
    {"kd", kTrunkDamping_Nms_rad, "N.m.s/rad", 0.0, 1.0e4, "trunk joint damping Kd, N.m.s/rad"},
    {"tension-tau", kTensionTau_s, "s", 0.0, 10.0, "winch first-order lag time constant in s (0: ideal)"},
    {"head-mass", kHeadMass_kg, "kg", 0.0, 1000.0, "head point mass, kg"},
    {"disc-stiffness-scale", kDiscStiffnessScale, "1", 0.05, 20.0,
     "the discs' stiffness Kp = scale * calibration(T) (the firmware keeps its table)"},
    {"contact-stiffness", kContactStiffness_N_m, "N/m", 1.0e2, 1.0e7, "contact stiffness Ktp, N/m"},
    {"contact-damping", kContactDamping_Ns_m, "N.s/m", 0.0, 1.0e5, "contact damping Ktd, N.s/m"},
    {"friction-coefficient", kFrictionCoefficient, "1", 0.0, 5.0, "contact friction coefficient mu"},
    {"hip-drive-delay", kHipDriveDelay_s, "s", 0.0, 0.1,
     "hip drive dead time, s (whole control periods: the command of N cycles ago)"},
    {"hip-drive-tau", kHipDriveTau_s, "s", 0.0, 1.0, "hip drive torque first-order lag time constant, s (0: ideal)"},
    {"hip-torque-scale", kHipTorqueScale, "1", 0.1, 10.0,
     "hip drive torque constant scale: applied (and measured) torque = scale * command"},
    {"hip-encoder-offset", kHipEncoderOffset_rad, "rad", -0.5, 0.5, "hip encoder offset: it reads angle + offset, rad"},
};

// The entry of `name` (without dashes), or nullptr.
const RobotParameter* find_robot_parameter(const std::string& name);

// std::invalid_argument "--NAME must be in [min, max] UNIT, got V" unless min <= v <= max (NaN refused).
void check_robot_parameter(const RobotParameter& p, double v);
void check_robot_parameter(const std::string& name, double v);

}  // namespace trunk::sim
