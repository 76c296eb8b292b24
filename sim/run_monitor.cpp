#include "run_monitor.hpp"

#include <cmath>

namespace trunk::sim {

const char* outcome_name(RunOutcome outcome) {
  switch (outcome) {
    case RunOutcome::Running: return "running";
    case RunOutcome::Success: return "success";
    case RunOutcome::FellForward: return "fell_forward";
    case RunOutcome::FellBackward: return "fell_backward";
    case RunOutcome::NotUpright: return "not_upright";
    case RunOutcome::Diverged: return "diverged";
  }
  return "?";
}

double RunMonitor::upright_tan(const MonitorConfig& config) { return std::tan(config.upright_tolerance_rad); }

RunMonitor::RunMonitor(const MonitorConfig& config) : config_(config), upright_tan_(upright_tan(config)) {
  result_.peak_trunk_torque_Nm.assign(config.trunk_joints, 0.0);
  result_.peak_trunk_torque_t_s.assign(config.trunk_joints, 0.0);
  result_.total_mass_kg = config.total_mass_kg;
}

void RunMonitor::fail(RunOutcome outcome, double t_s, const std::string& detail) {
  failed_ = true;
  result_.outcome = outcome;
  result_.success = false;
  result_.failure_detail = detail;
  result_.t_failure_s = t_s;
  result_.t_end_s = t_s;
}

void RunMonitor::observe_step(const StepObservation& obs) {
  if (finished()) return;
  const double t = obs.t_s;

  if (obs.fall_point_touching != nullptr) {
    fail(obs.fall_point_x_m > obs.heel_x_m ? RunOutcome::FellForward : RunOutcome::FellBackward, t,
         obs.fall_point_touching);
    result_.impact_point_speed_m_s = obs.fall_point_speed_m_s;
    result_.impact_head_speed_m_s = obs.head_speed_m_s;
    if (obs.joint_speed_m_s != nullptr) {
      result_.impact_joint_speed_m_s.assign(obs.joint_speed_m_s, obs.joint_speed_m_s + config_.trunk_joints + 1);
    }
    return;
  }
  if (config_.lower_body_pitch_limit_rad > 0.0 && std::fabs(obs.lower_body_pitch_rad) > config_.lower_body_pitch_limit_rad) {
    fail(obs.lower_body_pitch_rad < 0.0 ? RunOutcome::FellForward : RunOutcome::FellBackward, t, "pitch_limit");
    return;
  }
  if (t < 0.0) return;  // settling: no metrics

  const double hip_abs = std::fabs(obs.hip_torque_Nm);
  if (hip_abs > result_.peak_hip_torque_Nm) {
    result_.peak_hip_torque_Nm = hip_abs;
    result_.peak_hip_torque_t_s = t;
  }
  for (size_t i = 0; i < config_.trunk_joints; ++i) {
    const double a = std::fabs(obs.trunk_joint_torque_Nm[i]);
    if (a > result_.peak_trunk_torque_Nm[i]) {
      result_.peak_trunk_torque_Nm[i] = a;
      result_.peak_trunk_torque_t_s[i] = t;
    }
  }
  if (result_.is_static && !obs.support_loaded) {
    const double lo = std::fmin(obs.heel_x_m, obs.toe_x_m), hi = std::fmax(obs.heel_x_m, obs.toe_x_m);
    if (!(obs.com_x_m >= lo && obs.com_x_m <= hi)) result_.is_static = false;
  }
  if (!result_.t_upright_s) {
    const double dx = obs.head_x_m - obs.hip_x_m, dy = obs.head_y_m - obs.hip_y_m;
    // within the tolerance of vertical-up: dy > 0 and |dx| <= tan(tol) * dy
    if (dy > 0.0 && std::fabs(dx) <= upright_tan_ * dy) result_.t_upright_s = t;
  }
}

void RunMonitor::observe_cycle(double t_s, bool state_finite, double mechanical_energy_J) {
  if (finished()) return;
  if (!state_finite || !std::isfinite(mechanical_energy_J)) {
    fail(RunOutcome::Diverged, t_s, "non_finite_state");
  } else if (mechanical_energy_J > config_.divergence_energy_J) {
    fail(RunOutcome::Diverged, t_s, "energy_bound");
  }
}

void RunMonitor::finish(double t_s, double hip_y_m, double head_y_m, double com_x_m, double heel_x_m,
                        double toe_x_m) {
  if (finished()) return;
  result_.t_end_s = t_s;
  const bool upright = head_y_m - hip_y_m >= config_.upright_head_fraction * config_.trunk_length_m;
  const double lo = std::fmin(heel_x_m, toe_x_m), hi = std::fmax(heel_x_m, toe_x_m);
  const bool over_foot = com_x_m >= lo && com_x_m <= hi;
  result_.success = upright && over_foot;
  result_.outcome = result_.success ? RunOutcome::Success : RunOutcome::NotUpright;
}

}  // namespace trunk::sim
