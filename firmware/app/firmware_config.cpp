#include "app/firmware_config.hpp"

#include <cmath>

#include "app/transition_state_machine.hpp"

namespace trunk::fw {

const char* to_string(ConfigError error) {
  switch (error) {
    case ConfigError::None: return "None";
    case ConfigError::Calibration: return "Calibration";
    case ConfigError::KHighOutsideTable: return "KHighOutsideTable";
    case ConfigError::ControlPeriod: return "ControlPeriod";
    case ConfigError::Timing: return "Timing";
    case ConfigError::HipController: return "HipController";
    case ConfigError::TensionLoop: return "TensionLoop";
    case ConfigError::Cadence: return "Cadence";
    case ConfigError::FaultReaction: return "FaultReaction";
    case ConfigError::Auth: return "Auth";
  }
  return "?";
}

ConfigError check_config(const FirmwareConfig& c, CalibrationStatus& calibration_status) {
  calibration_status =
      CalibrationTable::validate(c.calibration_tension_N, c.calibration_stiffness_Nm_per_rad, c.calibration_points);
  if (calibration_status != CalibrationStatus::Ok) return ConfigError::Calibration;
  const float k_min = c.calibration_stiffness_Nm_per_rad[0];
  const float k_max = c.calibration_stiffness_Nm_per_rad[c.calibration_points - 1];
  if (!(c.k_high_default_Nm_per_rad >= k_min && c.k_high_default_Nm_per_rad <= k_max)) {
    return ConfigError::KHighOutsideTable;
  }
  if (c.control_period_us <= 0) return ConfigError::ControlPeriod;
  if (!TransitionStateMachine::config_valid(c)) return ConfigError::Timing;
  const HipPdController::Config& pd = c.hip_pd;
  if (!std::isfinite(pd.kp_Nm_per_rad) || !std::isfinite(pd.kd_Nms_per_rad) || std::isnan(pd.torque_limit_Nm) ||
      pd.torque_limit_Nm < 0.0f || !std::isfinite(c.trajectory.theta_max_rad)) {
    return ConfigError::HipController;
  }
  if (!TensionLoop::config_valid(c.tension_loop)) return ConfigError::TensionLoop;
  if (c.status_period_cycles == 0) return ConfigError::Cadence;
  if (!FaultReaction::config_valid(c.fault_reaction)) return ConfigError::FaultReaction;
  if (!CommandAuthenticator::config_valid(c.auth) || c.auth_pair_window_cycles == 0 || c.arm_window_cycles == 0) {
    return ConfigError::Auth;
  }
  return ConfigError::None;
}

}  // namespace trunk::fw
