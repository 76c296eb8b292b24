// The hip drive's torque response, for a physical drive that is not model.md's ideal one: the torque it
// applies follows the firmware's command through a dead time of whole control cycles, then a first-order
// lag (its current loop, integrated exactly per physics step as the winch's: winch_lag.hpp), and its torque
// constant's error scales what it applies (its quick-stop damping included: the same motor). The defaults
// are the ideal drive, for which the twin applies the command itself, bit for bit (ideal()).
#pragma once

#include <cmath>
#include <cstdint>

#include "robot_constants.hpp"

namespace trunk::sim {

struct HipDriveResponse {
  double delay_s = kHipDriveDelay_s;       // >= 0, a whole number of control periods
  double tau_s = kHipDriveTau_s;           // >= 0; 0: the torque follows the (delayed) command at once
  double torque_scale = kHipTorqueScale;   // > 0

  bool ideal() const { return delay_s == 0.0 && tau_s == 0.0 && torque_scale == 1.0; }
  // The dead time in control cycles (validated: a whole number).
  int64_t delay_cycles(double control_period_s) const { return std::llround(delay_s / control_period_s); }
};

}  // namespace trunk::sim
