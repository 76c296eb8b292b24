// Observation: kinematics from the multibody, the sensors, the ground truth and its energies, the
// trajectory sample and its hash.
#include "twin_internal.hpp"

namespace trunk::sim {

namespace {

double wrap_angle(double a) {
  double w = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

}  // namespace

double Twin::time_s() const {
  return static_cast<double>(cycle_ - settle_cycles_) * config_.control_period_s;
}

void Twin::joint_cos_sin(int link, double& c, double& s) const {
  // Bullet caches each joint's rotation as the quaternion of a rotation by -q about +z,
  // (0, 0, sin(-q/2), cos(-q/2)) (its zero rotation is the identity), from which
  // cos q = w^2 - z^2 and sin q = -2 z w: no trigonometric call per step.
  const btQuaternion& r = mb_->getLink(link).m_cachedRotParentToThis;
  c = r.w() * r.w() - r.z() * r.z();
  s = -2.0 * r.z() * r.w();
}

void Twin::read_kinematics(Kinematics& k) const {
  const auto& lb = inertia_.lower_body;
  const double* q0 = mb_->getLink(0).m_jointPos;
  const btScalar* v = mb_->getVelocityVector() + 6;  // joint velocities
  // lower body
  const double a0 = q0[0];
  double c0, s0;
  joint_cos_sin(0, c0, s0);
  const double w0 = v[0];
  k.angle[0] = a0;
  k.cos_a[0] = c0;
  k.sin_a[0] = s0;
  k.omega[0] = w0;
  k.cx[0] = q0[2];
  k.cy[0] = q0[1];
  k.cvx[0] = c0 * v[2] - s0 * v[1];
  k.cvy[0] = s0 * v[2] + c0 * v[1];
  const double rx = c0 * lb.com_x_m - s0 * lb.com_y_m, ry = s0 * lb.com_x_m + c0 * lb.com_y_m;  // ankle -> COM
  k.ox[0] = k.cx[0] - rx;
  k.oy[0] = k.cy[0] - ry;
  k.ovx[0] = k.cvx[0] + w0 * ry;
  k.ovy[0] = k.cvy[0] - w0 * rx;
  // hip = lower body point (0, leg)
  const double leg = config_.robot.lower_body.leg_length_m;
  double px = k.ox[0] - s0 * leg, py = k.oy[0] + c0 * leg;
  double pvx = k.ovx[0] - w0 * c0 * leg, pvy = k.ovy[0] - w0 * s0 * leg;
  double angle = a0, omega = w0;
  const auto& lengths = config_.robot.trunk.link_length_m;
  for (size_t b = 1; b <= n_links_; ++b) {
    angle += mb_->getLink(static_cast<int>(b)).m_jointPos[0];
    omega += v[2 + b];
    double cq, sq;
    joint_cos_sin(static_cast<int>(b), cq, sq);
    const double c = k.cos_a[b - 1] * cq - k.sin_a[b - 1] * sq;  // angle sum, without another sin/cos
    const double s = k.sin_a[b - 1] * cq + k.cos_a[b - 1] * sq;
    k.angle[b] = angle;
    k.cos_a[b] = c;
    k.sin_a[b] = s;
    k.omega[b] = omega;
    k.ox[b] = px;
    k.oy[b] = py;
    k.ovx[b] = pvx;
    k.ovy[b] = pvy;
    const BodyInertia& bi = inertia_.trunk_links[b - 1];
    const double dx = c * bi.com_x_m - s * bi.com_y_m, dy = s * bi.com_x_m + c * bi.com_y_m;
    k.cx[b] = px + dx;
    k.cy[b] = py + dy;
    k.cvx[b] = pvx - omega * dy;
    k.cvy[b] = pvy + omega * dx;
    const double L = lengths[b - 1];
    px += c * L;
    py += s * L;
    pvx -= omega * s * L;
    pvy += omega * c * L;
  }
}

void Twin::update_sensors() {
  sensors_.cycle = cycle_;
  sensors_.t_s = time_s();
  sensors_.hip_angle_rad = mb_->getLink(1).m_jointPos[0];
  if (config_.hip_encoder_offset_rad != 0.0) sensors_.hip_angle_rad += config_.hip_encoder_offset_rad;
  sensors_.hip_velocity_rad_s = mb_->getVelocityVector()[6 + 3];
  sensors_.hip_torque_Nm = hip_torque_Nm_;
  sensors_.tension_N = tension_N_;
  double angle = mb_->getLink(0).m_jointPos[0];
  for (size_t b = 1; b <= n_links_; ++b) {
    angle += mb_->getLink(static_cast<int>(b)).m_jointPos[0];
    sensors_.link_pitch_rad[b - 1] = wrap_angle(angle);
  }
}

void Twin::fill_trajectory_sample(const Kinematics& k, std::vector<double>& s) const {
  // Order and meaning: trajectory_hash.hpp.
  s.clear();
  s.push_back(time_s());
  s.push_back(k.ox[0]);
  s.push_back(k.oy[0]);
  s.push_back(k.angle[0]);
  for (size_t b = 1; b <= n_links_; ++b) s.push_back(mb_->getLink(static_cast<int>(b)).m_jointPos[0]);
  s.push_back(k.ovx[0]);
  s.push_back(k.ovy[0]);
  s.push_back(k.omega[0]);
  const btScalar* v = mb_->getVelocityVector() + 6;
  for (size_t b = 1; b <= n_links_; ++b) s.push_back(v[2 + b]);
  s.push_back(tension_N_);
  s.push_back(cycle_ == 0 ? 0.0 : hip_torque_Nm_);
}

void Twin::maybe_hash_initial() {
  if (hasher_.samples() != 0) return;
  read_kinematics(*kin_);
  fill_trajectory_sample(*kin_, sample_);
  hasher_.add_sample(sample_);
}

std::string Twin::trajectory_sha256() const {
  if (hasher_.samples() == 0) {
    Kinematics k;
    k.resize(n_links_ + 1);
    read_kinematics(k);
    std::vector<double> s;
    fill_trajectory_sample(k, s);
    TrajectoryHasher h = hasher_;
    h.add_sample(s);
    return h.hex_digest();
  }
  return hasher_.hex_digest();
}

JointState Twin::joint_state() const {
  Kinematics k;
  k.resize(n_links_ + 1);
  read_kinematics(k);
  JointState js;
  js.ankle_x_m = k.ox[0];
  js.ankle_y_m = k.oy[0];
  js.lower_body_pitch_rad = k.angle[0];
  js.hip_angle_rad = mb_->getLink(1).m_jointPos[0];
  js.ankle_vx_m_s = k.ovx[0];
  js.ankle_vy_m_s = k.ovy[0];
  js.lower_body_pitch_rate_rad_s = k.omega[0];
  const btScalar* v = mb_->getVelocityVector() + 6;
  js.hip_velocity_rad_s = v[3];
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    js.trunk_joint_angle_rad.push_back(mb_->getLink(static_cast<int>(i) + 2).m_jointPos[0]);
    js.trunk_joint_velocity_rad_s.push_back(v[4 + i]);
  }
  return js;
}

double Twin::mechanical_energy_J(const Kinematics& k, double stiffness) const {
  const double g = config_.gravity_m_s2;
  double e = 0.0;
  for (size_t b = 0; b <= n_links_; ++b) {
    const BodyInertia& bi = b == 0 ? inertia_.lower_body : inertia_.trunk_links[b - 1];
    e += 0.5 * bi.mass_kg * (k.cvx[b] * k.cvx[b] + k.cvy[b] * k.cvy[b]) +
         0.5 * bi.inertia_zz_kg_m2 * k.omega[b] * k.omega[b] + bi.mass_kg * g * k.cy[b];
  }
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    const double th = mb_->getLink(static_cast<int>(i) + 2).m_jointPos[0];
    e += 0.5 * stiffness * th * th;
  }
  return e;
}

GroundTruth Twin::ground_truth() const {
  Kinematics k;
  k.resize(n_links_ + 1);
  read_kinematics(k);
  GroundTruth gt;
  gt.cycle = cycle_;
  gt.t_s = time_s();
  gt.joints = joint_state();
  gt.link_pitch_rad = sensors_.link_pitch_rad;
  gt.stiffness_Nm_rad = disc_stiffness_Nm_rad(tension_N_);
  gt.tension_N = tension_N_;
  gt.tension_command_N = tension_command_N_;
  gt.tension_command_saturated = tension_command_saturated_;
  gt.hip_torque_Nm = hip_torque_Nm_;
  gt.support_active = support_active_;
  const double kd = config_.trunk_damping_Nms_rad;
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    gt.trunk_joint_torque_Nm.push_back(-gt.stiffness_Nm_rad * gt.joints.trunk_joint_angle_rad[i] -
                                       kd * gt.joints.trunk_joint_velocity_rad_s[i]);
  }
  for (const PointDef& p : points_) {
    ContactPointState c;
    c.name = p.name;
    c.kind = p.kind;
    c.body = p.body;
    c.surface_y_m = p.surface_y_m;
    c.active = config_.contacts_enabled && (!p.is_support || support_active_);
    const int b = p.body;
    const double dx = k.cos_a[b] * p.local_x_m - k.sin_a[b] * p.local_y_m;
    const double dy = k.sin_a[b] * p.local_x_m + k.cos_a[b] * p.local_y_m;
    c.x_m = k.ox[b] + dx;
    c.y_m = k.oy[b] + dy;
    c.vx_m_s = k.ovx[b] - k.omega[b] * dy;
    c.vy_m_s = k.ovy[b] + k.omega[b] * dx;
    if (c.active) {
      const ContactForce f = contact_force(config_.contact, c.y_m - p.surface_y_m, c.vx_m_s, c.vy_m_s);
      c.in_contact = f.in_contact;
      c.fx_N = f.fx_N;
      c.fy_N = f.fy_N;
    }
    if (last_cycle_substeps_ > 0) {
      const size_t pi = static_cast<size_t>(&p - points_.data());
      c.fx_cycle_mean_N = cycle_fx_sum_[pi] / last_cycle_substeps_;
      c.fy_cycle_mean_N = cycle_fy_sum_[pi] / last_cycle_substeps_;
    }
    if (p.kind == ContactPointKind::Heel) gt.heel_x_m = c.x_m;
    if (p.kind == ContactPointKind::Toe) gt.toe_x_m = c.x_m;
    gt.contacts.push_back(std::move(c));
  }
  gt.hip_x_m = k.ox[1];
  gt.hip_y_m = k.oy[1];
  const double L_last = config_.robot.trunk.link_length_m.back();
  gt.head_x_m = k.ox[n_links_] + k.cos_a[n_links_] * L_last;
  gt.head_y_m = k.oy[n_links_] + k.sin_a[n_links_] * L_last;

  const double g = config_.gravity_m_s2;
  double m = 0, mx = 0, my = 0, px = 0, py = 0;
  for (size_t b = 0; b <= n_links_; ++b) {
    const BodyInertia& bi = b == 0 ? inertia_.lower_body : inertia_.trunk_links[b - 1];
    m += bi.mass_kg;
    mx += bi.mass_kg * k.cx[b];
    my += bi.mass_kg * k.cy[b];
    px += bi.mass_kg * k.cvx[b];
    py += bi.mass_kg * k.cvy[b];
    gt.kinetic_energy_J += 0.5 * bi.mass_kg * (k.cvx[b] * k.cvx[b] + k.cvy[b] * k.cvy[b]) +
                           0.5 * bi.inertia_zz_kg_m2 * k.omega[b] * k.omega[b];
    gt.gravity_energy_J += bi.mass_kg * g * k.cy[b];
  }
  gt.com_x_m = mx / m;
  gt.com_y_m = my / m;
  gt.com_vx_m_s = px / m;
  gt.com_vy_m_s = py / m;
  gt.momentum_x_kg_m_s = px;
  gt.momentum_y_kg_m_s = py;
  for (size_t b = 0; b <= n_links_; ++b) {
    const BodyInertia& bi = b == 0 ? inertia_.lower_body : inertia_.trunk_links[b - 1];
    const double rx = k.cx[b] - gt.com_x_m, ry = k.cy[b] - gt.com_y_m;
    const double vx = k.cvx[b] - gt.com_vx_m_s, vy = k.cvy[b] - gt.com_vy_m_s;
    gt.angular_momentum_com_kg_m2_s += bi.inertia_zz_kg_m2 * k.omega[b] + bi.mass_kg * (rx * vy - ry * vx);
  }
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    const double th = gt.joints.trunk_joint_angle_rad[i];
    gt.spring_energy_J += 0.5 * gt.stiffness_Nm_rad * th * th;
  }
  return gt;
}

}  // namespace trunk::sim
