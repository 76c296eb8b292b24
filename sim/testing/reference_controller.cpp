#include "reference_controller.hpp"

#include <cmath>

namespace trunk::sim::testing {

double hip_target_rad(double t, double ts, double theta_max) {
  if (t < 0.0) return 0.0;
  if (t > ts) return theta_max;
  return 0.5 * theta_max - 0.5 * theta_max * std::cos(kPi * t / ts);
}

double stiffness_schedule_Nm_rad(double t, double k_low, double k_high, double ts) {
  if (t < 0.0) return k_high;
  if (t < 5.0 * ts) return k_low;
  if (t <= 8.0 * ts) return k_low + (k_high - k_low) * (1.0 - std::cos(kPi * (t - 5.0 * ts) / (3.0 * ts))) / 2.0;
  return k_high;
}

CycleInputs ReferenceController::step(const SensorSample& s) const {
  const auto& c = config_;
  const double target = hip_target_rad(s.t_s, c.ts_s, c.theta_max_rad);
  double tau = -c.hip_kp_Nm_rad * (s.hip_angle_rad - target) - c.hip_kd_Nms_rad * s.hip_velocity_rad_s;
  if (c.hip_torque_limit_Nm > 0.0) tau = std::fmax(-c.hip_torque_limit_Nm, std::fmin(c.hip_torque_limit_Nm, tau));
  const double k = stiffness_schedule_Nm_rad(s.t_s, c.k_low_Nm_rad, c.k_high_Nm_rad, c.ts_s);
  CycleInputs in;
  in.hip_torque_Nm = tau;
  in.tension_command_N = c.calibration.tension_for_stiffness_N(k);
  return in;
}

RunResult run_reference_transition(Twin& twin, const ReferenceControllerConfig& ctl) {
  ReferenceControllerConfig c = ctl;
  c.ts_s = twin.config().ts_s;
  c.calibration = twin.config().calibration;
  const ReferenceController controller(c);
  while (!twin.finished()) twin.step_cycle(controller.step(twin.sensors()));
  return twin.result();
}

RunResult run_reference_transition(const TwinConfig& cfg, const ReferenceControllerConfig& ctl) {
  Twin twin(cfg);
  return run_reference_transition(twin, ctl);
}

}  // namespace trunk::sim::testing
