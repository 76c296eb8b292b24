#include "app/fault_monitor.hpp"

#include <cmath>

namespace trunk::fw {

namespace {
float max2(float a, float b) { return a > b ? a : b; }
}  // namespace

void FaultMonitor::reset() {
  rejected_in_row_ = 0;
  stuck_ref_ = false;
  stuck_travel_rad_ = 0.0f;
  torque_in_row_ = 0;
  tension_lost_in_row_ = tension_off_in_row_ = 0;
}

bool FaultMonitor::hip_plausible(const Inputs& in, bool& invalid) const {
  invalid = in.hip_angle_invalid || !std::isfinite(in.hip_angle_rad) || !std::isfinite(in.hip_velocity_rad_s);
  if (invalid) return false;
  if (std::fabs(in.hip_angle_rad) > config_.hip_angle_bound_rad) return false;
  if (std::fabs(in.hip_velocity_rad_s) > config_.hip_velocity_bound_rad_s) return false;
  if (!have_hip_) return true;
  const auto gap = static_cast<float>(hip_gap_cycles_);
  const float predicted = hip_angle_rad_ + 0.5f * (hip_velocity_rad_s_ + in.hip_velocity_rad_s) * gap * in.dt_s;
  return std::fabs(in.hip_angle_rad - predicted) <= config_.hip_jump_tolerance_rad * gap;
}

FaultMonitor::Outputs FaultMonitor::step(const Inputs& in) {
  Outputs out;
  const bool watching = in.watching;

  // The hip reading.
  if (in.hip_fresh) {
    bool invalid = false;
    if (hip_plausible(in, invalid)) {
      hip_angle_rad_ = in.hip_angle_rad;
      hip_velocity_rad_s_ = in.hip_velocity_rad_s;
      have_hip_ = true;
      hip_gap_cycles_ = 1;
      rejected_in_row_ = 0;
      out.hip_usable = true;
    } else {
      ++counters_.hip_rejected;
      ++hip_gap_cycles_;
      if (++rejected_in_row_ >= config_.hip_implausible_cycles && watching && config_.hip_implausible_cycles > 0) {
        out.detected = static_cast<FaultFlags>(out.detected | (invalid ? kFaultSensorNonFinite : kFaultHipImplausible));
      }
    }
  } else if (have_hip_) {
    ++hip_gap_cycles_;
  }
  out.hip_angle_rad = hip_angle_rad_;
  out.hip_velocity_rad_s = hip_velocity_rad_s_;
  if (!watching) {
    stuck_ref_ = false;
    torque_in_row_ = tension_lost_in_row_ = tension_off_in_row_ = 0;
    return out;
  }

  // A stuck encoder: the drive's velocity says the hip moved, the angle does not.
  if (out.hip_usable) {
    if (!stuck_ref_ || hip_angle_rad_ != stuck_angle_rad_) {
      stuck_ref_ = true;
      stuck_angle_rad_ = hip_angle_rad_;
      stuck_travel_rad_ = 0.0f;
    } else {
      stuck_travel_rad_ += hip_velocity_rad_s_ * in.dt_s;
      if (config_.stuck_travel_rad > 0.0f && std::fabs(stuck_travel_rad_) > config_.stuck_travel_rad) {
        ++counters_.hip_stuck;
        out.detected = static_cast<FaultFlags>(out.detected | kFaultHipStuck);
      }
    }
  }

  // The drive's torque against the previous command.
  if (in.hip_fresh && in.last_hip_enable) {
    const float tol = max2(config_.torque_tolerance_Nm, config_.torque_tolerance_fraction * std::fabs(in.last_hip_torque_Nm));
    if (!(std::fabs(in.hip_torque_measured_Nm - in.last_hip_torque_Nm) <= tol)) {
      ++counters_.torque_mismatch;
      if (++torque_in_row_ >= config_.torque_fault_cycles && config_.torque_fault_cycles > 0) out.detected = static_cast<FaultFlags>(out.detected | kFaultHipTorqueTracking);
    } else {
      torque_in_row_ = 0;
    }
  }

  // The string tension against its set-point.
  if (in.winch_fresh && in.last_loop_closed) {
    const float sp = in.last_tension_setpoint_N;
    const bool lost = sp > config_.tension_lost_min_setpoint_N && !(in.tension_N >= config_.tension_lost_fraction * sp);
    const float tol = max2(config_.tension_tolerance_N, config_.tension_tolerance_fraction * sp);
    const bool off = !(std::fabs(in.tension_N - sp) <= tol) || !(std::fabs(in.last_tension_command_N - sp) <= tol);
    tension_lost_in_row_ = lost ? tension_lost_in_row_ + 1 : 0;
    tension_off_in_row_ = off ? tension_off_in_row_ + 1 : 0;
    if (lost || off) ++counters_.tension_mismatch;
    if ((config_.tension_lost_cycles > 0 && tension_lost_in_row_ >= config_.tension_lost_cycles) ||
        (config_.tension_fault_cycles > 0 && tension_off_in_row_ >= config_.tension_fault_cycles)) {
      out.detected = static_cast<FaultFlags>(out.detected | kFaultTensionTracking);
    }
  }

  // The nodes say they do not get the firmware's commands.
  if (in.drive_command_timeout || in.winch_command_timeout) {
    ++counters_.command_link;
    out.detected = static_cast<FaultFlags>(out.detected | kFaultCommandLink);
  }
  return out;
}

}  // namespace trunk::fw
