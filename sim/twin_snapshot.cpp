// Snapshots: everything that evolves, saved and restored (settle once, run many; copies).
#include <stdexcept>

#include "twin_internal.hpp"

namespace trunk::sim {

Twin::Twin(const Twin& other) : Twin(other.config_) { restore_state(other.save_state()); }

Twin& Twin::operator=(const Twin& other) {
  if (this != &other) {
    Twin copy(other);
    *this = std::move(copy);
  }
  return *this;
}

TwinState Twin::save_state() const {
  TwinState s;
  s.cycle = cycle_;
  s.physics_steps = monitor_.result().physics_steps;
  for (int i = 0; i <= static_cast<int>(n_links_); ++i) {
    const btMultibodyLink& link = mb_->getLink(i);
    for (int j = 0; j < link.m_posVarCount; ++j) s.q.push_back(link.m_jointPos[j]);
  }
  const btScalar* v = mb_->getVelocityVector();
  for (int i = 0; i < mb_->getNumDofs(); ++i) s.qd.push_back(v[6 + i]);
  s.tension_N = tension_N_;
  s.tension_command_N = tension_command_N_;
  s.tension_command_saturated = tension_command_saturated_;
  s.hip_torque_Nm = hip_torque_Nm_;
  s.hip_delay_line = hip_delay_line_;
  s.hip_delay_head = hip_delay_head_;
  s.hip_drive_torque_Nm = hip_drive_torque_Nm_;
  s.support_active = support_active_;
  s.upright_at_rest_since_cycle = rest_clock_.since_cycle;
  s.decided = decided_;
  s.monitor = monitor_;
  s.hasher = hasher_;
  return s;
}

void Twin::restore_state(const TwinState& s) {
  if (s.q.size() != static_cast<size_t>(mb_->getNumPosVars()) || s.qd.size() != static_cast<size_t>(mb_->getNumDofs())) {
    throw std::invalid_argument("twin state: its shape (" + std::to_string(s.q.size()) + " positions, " +
                                std::to_string(s.qd.size()) + " velocities) does not fit this robot");
  }
  size_t qi = 0, vi = 0;
  for (int i = 0; i <= static_cast<int>(n_links_); ++i) {
    const int np = mb_->getLink(i).m_posVarCount, nd = mb_->getLink(i).m_dofCount;
    mb_->setJointPosMultiDof(i, &s.q[qi]);
    mb_->setJointVelMultiDof(i, &s.qd[vi]);
    qi += static_cast<size_t>(np);
    vi += static_cast<size_t>(nd);
  }
  cycle_ = s.cycle;
  tension_N_ = s.tension_N;
  tension_command_N_ = s.tension_command_N;
  tension_command_saturated_ = s.tension_command_saturated;
  hip_torque_Nm_ = s.hip_torque_Nm;
  if (s.hip_delay_line.size() != hip_delay_line_.size()) {
    throw std::invalid_argument("twin state: its hip drive's dead time differs from this twin's");
  }
  hip_delay_line_ = s.hip_delay_line;
  hip_delay_head_ = s.hip_delay_head;
  hip_drive_torque_Nm_ = s.hip_drive_torque_Nm;
  support_active_ = s.support_active;
  rest_clock_.since_cycle = s.upright_at_rest_since_cycle;
  decided_ = s.decided;
  stiffness_now_ = disc_stiffness_Nm_rad(tension_N_);
  monitor_ = s.monitor;
  hasher_ = s.hasher;
  update_sensors();
}

void Twin::continue_settled_state(const TwinState& s) {
  if (s.cycle > settle_cycles_) {
    throw std::invalid_argument("twin state: only a state from before the transition (t <= 0) can be continued");
  }
  restore_state(s);
  monitor_.reconfigure(monitor_config());
}

}  // namespace trunk::sim
