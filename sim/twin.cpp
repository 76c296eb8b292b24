// The control cycle and its physics steps: forces from the state at the step's start, Bullet's
// articulated-body step, the implicit contacts (implicit_contact_solver.hpp), the positions.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "implicit_contact_solver.hpp"
#include "twin_internal.hpp"
#include "winch_lag.hpp"

namespace trunk::sim {

namespace {

constexpr double kTimeTolerance_s = 1e-9;

}  // namespace

void Twin::physics_step(double t_s, double dt_s, double stiffness) {
  Kinematics& k = *kin_;
  read_kinematics(k);
  const size_t nb = n_links_ + 1;
  const double g = config_.gravity_m_s2;
  body_fx_[0] = 0.0;
  body_fy_[0] = -inertia_.lower_body.mass_kg * g;
  body_tz_[0] = 0.0;
  for (size_t b = 1; b < nb; ++b) {
    body_fx_[b] = 0.0;
    body_fy_[b] = -inertia_.trunk_links[b - 1].mass_kg * g;
    body_tz_[b] = 0.0;
  }

  StepObservation obs;
  obs.t_s = t_s;
  bool support_loaded = false;
  double heel_x = 0.0, toe_x = 0.0;
  // ImplicitLight: only the light bodies' points implicit (the hand's viscous friction through the arm's
  // lever is the stiff term); the lower body's stepped explicitly, so that no mass matrix is factorised
  // once the support is gone.
  const ContactIntegration mode = config_.contact_integration;
  const bool implicit_light = mode != ContactIntegration::Explicit;
  const bool implicit_heavy = implicit_light && mode != ContactIntegration::ImplicitLight;
  ImplicitContactSolver& solver = *contact_solver_;
  solver.clear();
  if (config_.contacts_enabled) {
    const ContactParams& cp = config_.contact;
    for (const PointDef& p : points_) {
      const int b = p.body;
      const double dx = k.cos_a[b] * p.local_x_m - k.sin_a[b] * p.local_y_m;
      const double dy = k.sin_a[b] * p.local_x_m + k.cos_a[b] * p.local_y_m;
      const double x = k.ox[b] + dx;
      const double y = k.oy[b] + dy;
      if (p.kind == ContactPointKind::Heel) heel_x = x;
      if (p.kind == ContactPointKind::Toe) toe_x = x;
      if (p.is_support && !support_active_) continue;
      const double h = y - p.surface_y_m;
      if (!(h < 0.0)) continue;
      const double vx = k.ovx[b] - k.omega[b] * dy;
      const double vy = k.ovy[b] + k.omega[b] * dx;
      const size_t pi = static_cast<size_t>(&p - points_.data());
      if (p.is_fall && obs.fall_point_touching == nullptr) {
        obs.fall_point_touching = p.name.c_str();
        obs.fall_point_x_m = x;
        obs.fall_point_speed_m_s = std::hypot(vx, vy);
      }
      if (p.body == 0 ? implicit_heavy : implicit_light) {  // solved after the free motion
        solver.add_point(pi, b, x, y, h, vx, vy);
        continue;
      }
      const ContactForce f = contact_force(cp, h, vx, vy);
      cycle_fx_sum_[pi] += f.fx_N;
      cycle_fy_sum_[pi] += f.fy_N;
      body_fx_[b] += f.fx_N;
      body_fy_[b] += f.fy_N;
      body_tz_[b] += (x - k.cx[b]) * f.fy_N - (y - k.cy[b]) * f.fx_N;
      if (p.is_support && (f.fx_N != 0.0 || f.fy_N != 0.0)) support_loaded = true;
    }
  } else {
    const double xt = 0.5 * config_.robot.lower_body.foot_length_m;
    heel_x = k.ox[0] - k.cos_a[0] * xt;
    toe_x = k.ox[0] + k.cos_a[0] * xt;
  }

  // Trunk joints: rubber-disc spring-dampers; an implicit damping is left to the solve after the ABA.
  const btScalar* v = mb_->getVelocityVector() + 6;
  const double kd = config_.trunk_damping_Nms_rad;
  const bool implicit_damping = config_.implicit_trunk_damping && kd > 0.0 && n_links_ > 1;
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    const double theta = mb_->getLink(static_cast<int>(i) + 2).m_jointPos[0];
    joint_torque_[i] = implicit_damping ? -stiffness * theta : -stiffness * theta - kd * v[4 + i];
  }

  // Hand the forces to the multibody (world frame, at each body's COM) and step its velocities.
  for (size_t b = 0; b < nb; ++b) {
    btMultibodyLink& link = mb_->getLink(static_cast<int>(b));
    link.m_appliedForce.setValue(body_fx_[b], body_fy_[b], 0);
    link.m_appliedTorque.setValue(0, 0, body_tz_[b]);
  }
  // The drive's damping quick stop: its own fast loop on its rate, at every physics step (explicit: D dt
  // stays far below the hip's inertia), saturated at the torque the drive can give.
  double hip_torque_applied_Nm = hip_torque_Nm_;
  if (!hip_drive_ideal_) {  // hip_drive_response.hpp: the delayed command through the lag, then the scale
    hip_drive_torque_Nm_ = hip_command_Nm_ + (hip_drive_torque_Nm_ - hip_command_Nm_) * hip_drive_decay_;
    hip_torque_applied_Nm = hip_drive_torque_Nm_;
  }
  if (hip_damping_Nms_rad_ > 0.0) {
    const double damping_Nm = std::clamp(-hip_damping_Nms_rad_ * (k.omega[1] - k.omega[0]), -hip_damping_limit_Nm_,
                                         hip_damping_limit_Nm_);
    hip_torque_applied_Nm += damping_Nm;
    hip_damping_torque_sum_Nm_ += damping_Nm;
  }
  if (!hip_drive_ideal_) {
    hip_torque_applied_Nm *= config_.hip_drive.torque_scale;
    hip_applied_sum_Nm_ += hip_torque_applied_Nm;
  }
  mb_->getLink(1).m_jointTorque[0] = hip_torque_applied_Nm;
  for (size_t i = 0; i + 1 < n_links_; ++i) mb_->getLink(static_cast<int>(i) + 2).m_jointTorque[0] = joint_torque_[i];

  // The implicit solve's first half needs only the step's start: before the ABA, whose long independent
  // work then overlaps the factorisation's latency chains.
  // A posture gone non-finite has no mass matrix to factorise: the implicit solve is skipped, the step's
  // NaNs reach the cycle's end, and the monitor reports the run as diverged.
  const bool finite_posture = std::isfinite(k.ox[n_links_] + k.oy[n_links_] + k.angle[n_links_]);
  const bool solve = finite_posture && (solver.count() > 0 || implicit_damping);
  if (solve) {
    solver.prepare(config_.contact, dt_s, k.cx.data(), k.cy.data(), k.ox.data(), k.oy.data(),
                   implicit_damping ? kd : 0.0);
  }
  mb_->computeAccelerationsArticulatedBodyAlgorithmMultiDof(dt_s, aba_->r, aba_->v, aba_->m, false, false, false);
  if (solve) {
    // Bullet's velocities are now the free end-of-step ones; the solver's forces change them as the ABA
    // would have.
    solver.finish(config_.contact, config_.contact_integration, dt_s, k.cos_a[0], k.sin_a[0],
                  mb_->getVelocityVector() + 6);
    mb_->applyDeltaVeeMultiDof(solver.velocity_change().data(), 1.0);
    for (size_t j = 0; j < solver.count(); ++j) {
      const ImplicitContactSolver::Point& ip = solver.point(j);
      cycle_fx_sum_[ip.index] += ip.fx;
      cycle_fy_sum_[ip.index] += ip.fy;
      if (points_[ip.index].is_support && (ip.fx != 0.0 || ip.fy != 0.0)) support_loaded = true;
    }
    if (implicit_damping) {  // the torque the step applied: the damping at the end-of-step rates
      for (size_t i = 0; i + 1 < n_links_; ++i) joint_torque_[i] -= kd * v[4 + i];
    }
  }

  // Monitor: only what it still needs (the whole-body COM is skipped once the run is known dynamic).
  if (!monitor_.finished()) {
    obs.hip_torque_Nm = hip_torque_applied_Nm;
    obs.trunk_joint_torque_Nm = joint_torque_.data();
    obs.heel_x_m = heel_x;
    obs.toe_x_m = toe_x;
    obs.hip_x_m = k.ox[1];
    obs.hip_y_m = k.oy[1];
    const double L_last = config_.robot.trunk.link_length_m.back();
    obs.head_x_m = k.ox[n_links_] + k.cos_a[n_links_] * L_last;
    obs.head_y_m = k.oy[n_links_] + k.sin_a[n_links_] * L_last;
    obs.lower_body_pitch_rad = k.angle[0];
    obs.support_loaded = support_loaded;
    if (obs.fall_point_touching != nullptr) {  // the landing: how hard (the run ends here)
      const double om = k.omega[n_links_];
      obs.head_speed_m_s = std::hypot(k.ovx[n_links_] - om * k.sin_a[n_links_] * L_last,
                                      k.ovy[n_links_] + om * k.cos_a[n_links_] * L_last);
      impact_speed_.resize(n_links_);
      for (size_t b = 1; b <= n_links_; ++b) impact_speed_[b - 1] = std::hypot(k.ovx[b], k.ovy[b]);
      obs.joint_speed_m_s = impact_speed_.data();
    }
    if (monitor_.result().is_static && t_s >= 0.0) {
      double mx = inertia_.lower_body.mass_kg * k.cx[0];
      for (size_t b = 1; b < nb; ++b) mx += inertia_.trunk_links[b - 1].mass_kg * k.cx[b];
      obs.com_x_m = mx / inertia_.total_mass_kg;
    }
    monitor_.observe_step(obs);
  }

  mb_->stepPositionsMultiDof(dt_s);
  monitor_.count_step();
}

void Twin::step_cycle(const CycleInputs& in) {
  if (!std::isfinite(in.hip_torque_Nm)) throw std::invalid_argument("hip torque command is not finite");
  if (!std::isfinite(in.tension_command_N)) throw std::invalid_argument("tension command is not finite");
  if (!(in.hip_damping_Nms_rad >= 0.0) || !std::isfinite(in.hip_damping_Nms_rad)) {
    throw std::invalid_argument("hip damping must be a finite number >= 0");
  }
  maybe_hash_initial();
  hip_torque_Nm_ = in.hip_torque_Nm;
  if (!hip_drive_ideal_) {
    hip_command_Nm_ = in.hip_torque_Nm;
    if (!hip_delay_line_.empty()) {  // the command of delay_cycles ago comes out, this one goes in
      std::swap(hip_command_Nm_, hip_delay_line_[hip_delay_head_]);
      hip_delay_head_ = (hip_delay_head_ + 1) % hip_delay_line_.size();
    }
    hip_applied_sum_Nm_ = 0.0;
  }
  if (!(in.hip_damping_limit_Nm > 0.0)) throw std::invalid_argument("hip damping limit must be > 0");
  hip_damping_Nms_rad_ = in.hip_damping_Nms_rad;
  hip_damping_limit_Nm_ = in.hip_damping_limit_Nm;
  hip_damping_torque_sum_Nm_ = 0.0;
  const double cmd = std::fmin(std::fmax(in.tension_command_N, 0.0), config_.tension_max_N);
  tension_command_saturated_ = cmd != in.tension_command_N;
  tension_command_N_ = cmd;

  if (cycle_ == 0 && settle_cycles_ == 0) {
    double fy = 0.0;
    for (const ContactPointState& c : ground_truth().contacts) fy += c.fy_N;
    monitor_.record_settled_vertical_force(fy);
  }
  const bool fine = support_active_;
  const int n = fine ? substeps_support_ : substeps_;
  std::fill(cycle_fx_sum_.begin(), cycle_fx_sum_.end(), 0.0);
  std::fill(cycle_fy_sum_.begin(), cycle_fy_sum_.end(), 0.0);
  last_cycle_substeps_ = n;
  const double dt = config_.control_period_s / n;
  const double t0 = time_s();
  const WinchLag winch(config_.tension_tau_s, dt);
  hip_drive_decay_ = WinchLag(config_.hip_drive.tau_s, dt).decay();  // the same exact first-order step
  for (int j = 0; j < n; ++j) {
    const double t = t0 + j * dt;
    if (support_active_ && config_.remove_support_at_ts && in.support_release && t >= config_.ts_s - kTimeTolerance_s) {
      support_active_ = false;
    }
    tension_N_ = winch.step(tension_N_, tension_command_N_);
    stiffness_now_ = disc_stiffness_Nm_rad(tension_N_);
    physics_step(t, dt, stiffness_now_);
  }
  // What the drive applied over the cycle (the sensors' and the trace's hip torque); without damping the
  // command itself, bit for bit.
  if (!hip_drive_ideal_) {
    hip_torque_Nm_ = hip_applied_sum_Nm_ / n;
  } else if (hip_damping_Nms_rad_ > 0.0) {
    hip_torque_Nm_ += hip_damping_torque_sum_Nm_ / n;
  }
  ++cycle_;
  monitor_.count_cycle();
  update_sensors();
  if (cycle_ == settle_cycles_) {
    // The settled support at t = 0, averaged over the last settling cycle: stepped explicitly, the
    // two-branch friction makes contact forces alternate from one physics step to the next, so one step's
    // value is not the load.
    double fy = 0.0;
    for (double f : cycle_fy_sum_) fy += f;
    monitor_.record_settled_vertical_force(fy / n);
  }

  read_kinematics(*kin_);
  fill_trajectory_sample(*kin_, sample_);
  hasher_.add_sample(sample_);

  if (!monitor_.finished()) {
    bool finite = true;
    for (double x : sample_) finite = finite && std::isfinite(x);
    monitor_.observe_cycle(time_s(), finite, mechanical_energy_J(*kin_, stiffness_now_));
    if (!monitor_.finished() && config_.decide_success_s > 0.0) check_decided_success(*kin_);
    if (!monitor_.finished() && cycle_ >= end_cycle_) {
      const GroundTruth gt = ground_truth();
      monitor_.finish(time_s(), gt.hip_y_m, gt.head_y_m, gt.com_x_m, gt.heel_x_m, gt.toe_x_m);
    }
  }
}

void Twin::check_decided_success(const Kinematics& k) {
  const double t = time_s();
  const double xt = 0.5 * config_.robot.lower_body.foot_length_m;
  const double heel_x = k.ox[0] - k.cos_a[0] * xt, toe_x = k.ox[0] + k.cos_a[0] * xt;
  const double L_last = config_.robot.trunk.link_length_m.back();
  const double head_y = k.oy[n_links_] + k.sin_a[n_links_] * L_last;
  double mx = 0.0, kinetic = 0.0;
  for (size_t b = 0; b <= n_links_; ++b) {
    const BodyInertia& bi = b == 0 ? inertia_.lower_body : inertia_.trunk_links[b - 1];
    mx += bi.mass_kg * k.cx[b];
    kinetic += 0.5 * bi.mass_kg * (k.cvx[b] * k.cvx[b] + k.cvy[b] * k.cvy[b]) +
               0.5 * bi.inertia_zz_kg_m2 * k.omega[b] * k.omega[b];
  }
  const double com_x = mx / inertia_.total_mass_kg;
  // The outcome's own test at t_end (RunMonitor::finish), and at rest, with the support gone and t_upright
  // recorded (so that neither the support nor the first approach to upright is still to come).
  const bool holding = !support_active_ && t >= config_.ts_s && monitor_.result().t_upright_s.has_value() &&
                       head_y - k.oy[1] >= config_.upright_head_fraction * config_.robot.trunk.total_length_m() &&
                       std::fmin(heel_x, toe_x) <= com_x && com_x <= std::fmax(heel_x, toe_x) && kinetic <= config_.rest_energy_J;
  if (rest_clock_.held_for(holding, cycle_, config_.control_period_s, config_.decide_success_s, kTimeTolerance_s)) {
    monitor_.finish(t, k.oy[1], head_y, com_x, heel_x, toe_x);
    decided_ = true;
  }
}

bool Twin::finished() const {
  return cycle_ >= end_cycle_ || (config_.stop_at_failure && monitor_.failed()) || decided_;
}

RunResult Twin::result() const {
  RunResult r = monitor_.result();
  r.trajectory_sha256 = trajectory_sha256();
  Kinematics k;
  k.resize(n_links_ + 1);
  read_kinematics(k);
  const double L_last = config_.robot.trunk.link_length_m.back();
  r.end_trunk_pitch_rad = std::atan2(k.oy[n_links_] + k.sin_a[n_links_] * L_last - k.oy[1],
                                     k.ox[n_links_] + k.cos_a[n_links_] * L_last - k.ox[1]);
  r.end_support_active = support_active_;
  if (finished() || r.outcome == RunOutcome::Running) r.t_end_s = time_s();
  return r;
}

double Twin::disc_stiffness_Nm_rad(double tension_N) const {
  const double k = config_.calibration.stiffness_Nm_rad(tension_N);
  return config_.disc_stiffness_scale == 1.0 ? k : config_.disc_stiffness_scale * k;
}

void Twin::physics_step_for_benchmark() {
  stiffness_now_ = disc_stiffness_Nm_rad(tension_N_);
  physics_step(time_s(), support_active_ ? config_.dt_support_s : config_.dt_s, stiffness_now_);
}

}  // namespace trunk::sim
