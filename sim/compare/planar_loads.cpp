#include "planar_loads.hpp"

#include <cmath>

namespace trunk::sim::compare {

namespace {

bool is_support_point(ContactPointKind kind) {
  return kind == ContactPointKind::SupportHand || kind == ContactPointKind::SupportGround ||
         kind == ContactPointKind::SupportTrunk;
}

}  // namespace

PlanarLoads::PlanarLoads(const TwinConfig& config) : config_(config), inertia_(compute_inertia(config.robot)) {
  const size_t nb = bodies();
  for (auto* v : {&ox_, &oy_, &c_, &s_, &w_, &ovx_, &ovy_, &cx_, &cy_, &fx_, &fy_, &tz_}) v->assign(nb, 0.0);
  tau_.assign(nb - 1, 0.0);
  // The twin's own points, taken from the twin at its initial posture (world positions -> body frames).
  const Twin twin(config_);
  const JointState js = twin.joint_state();
  std::vector<double> q(coordinates()), qd(coordinates());
  to_coordinates(js, q.data(), qd.data());
  kinematics(q.data(), qd.data());
  for (const ContactPointState& p : twin.ground_truth().contacts) {
    if (!config_.contacts_enabled) break;
    const size_t b = static_cast<size_t>(p.body);
    const double dx = p.x_m - ox_[b], dy = p.y_m - oy_[b];
    points_.push_back({b, c_[b] * dx + s_[b] * dy, -s_[b] * dx + c_[b] * dy, p.surface_y_m, is_support_point(p.kind)});
  }
}

void PlanarLoads::to_coordinates(const JointState& s, double* q, double* qd) {
  q[0] = s.ankle_x_m;
  q[1] = s.ankle_y_m;
  q[2] = s.lower_body_pitch_rad;
  q[3] = s.hip_angle_rad;
  qd[0] = s.ankle_vx_m_s;
  qd[1] = s.ankle_vy_m_s;
  qd[2] = s.lower_body_pitch_rate_rad_s;
  qd[3] = s.hip_velocity_rad_s;
  for (size_t i = 0; i < s.trunk_joint_angle_rad.size(); ++i) {
    q[4 + i] = s.trunk_joint_angle_rad[i];
    qd[4 + i] = s.trunk_joint_velocity_rad_s[i];
  }
}

JointState PlanarLoads::from_coordinates(const double* q, const double* qd) const {
  JointState s;
  s.ankle_x_m = q[0];
  s.ankle_y_m = q[1];
  s.lower_body_pitch_rad = q[2];
  s.hip_angle_rad = q[3];
  s.ankle_vx_m_s = qd[0];
  s.ankle_vy_m_s = qd[1];
  s.lower_body_pitch_rate_rad_s = qd[2];
  s.hip_velocity_rad_s = qd[3];
  for (size_t i = 4; i < coordinates(); ++i) {
    s.trunk_joint_angle_rad.push_back(q[i]);
    s.trunk_joint_velocity_rad_s.push_back(qd[i]);
  }
  return s;
}

void PlanarLoads::kinematics(const double* q, const double* qd) {
  const BodyInertia& lb = inertia_.lower_body;
  ox_[0] = q[0];
  oy_[0] = q[1];
  c_[0] = std::cos(q[2]);
  s_[0] = std::sin(q[2]);
  w_[0] = qd[2];
  ovx_[0] = qd[0];
  ovy_[0] = qd[1];
  cx_[0] = ox_[0] + c_[0] * lb.com_x_m - s_[0] * lb.com_y_m;
  cy_[0] = oy_[0] + s_[0] * lb.com_x_m + c_[0] * lb.com_y_m;
  const double leg = config_.robot.lower_body.leg_length_m;
  double px = ox_[0] - s_[0] * leg, py = oy_[0] + c_[0] * leg;  // the hip: lower-body point (0, leg)
  double pvx = ovx_[0] - w_[0] * c_[0] * leg, pvy = ovy_[0] - w_[0] * s_[0] * leg;
  double angle = q[2], omega = qd[2];
  const auto& lengths = config_.robot.trunk.link_length_m;
  for (size_t b = 1; b < bodies(); ++b) {
    angle += q[2 + b];
    omega += qd[2 + b];
    const double c = std::cos(angle), s = std::sin(angle);
    c_[b] = c;
    s_[b] = s;
    w_[b] = omega;
    ox_[b] = px;
    oy_[b] = py;
    ovx_[b] = pvx;
    ovy_[b] = pvy;
    const BodyInertia& bi = inertia_.trunk_links[b - 1];
    cx_[b] = px + c * bi.com_x_m - s * bi.com_y_m;
    cy_[b] = py + s * bi.com_x_m + c * bi.com_y_m;
    const double L = lengths[b - 1];
    px += c * L;
    py += s * L;
    pvx -= omega * s * L;
    pvy += omega * c * L;
  }
}

void PlanarLoads::compute(const double* q, const double* qd, double stiffness_Nm_rad, double hip_torque_Nm,
                          bool support_active) {
  kinematics(q, qd);
  const double g = config_.gravity_m_s2;
  fx_[0] = 0.0;
  fy_[0] = -inertia_.lower_body.mass_kg * g;
  tz_[0] = 0.0;
  for (size_t b = 1; b < bodies(); ++b) {
    fx_[b] = 0.0;
    fy_[b] = -inertia_.trunk_links[b - 1].mass_kg * g;
    tz_[b] = 0.0;
  }
  for (const Point& p : points_) {
    if (p.is_support && !support_active) continue;
    const size_t b = p.body;
    const double dx = c_[b] * p.local_x_m - s_[b] * p.local_y_m;
    const double dy = s_[b] * p.local_x_m + c_[b] * p.local_y_m;
    const double x = ox_[b] + dx, y = oy_[b] + dy;
    const double h = y - p.surface_y_m;
    if (!(h < 0.0)) continue;
    const ContactForce f = contact_force(config_.contact, h, ovx_[b] - w_[b] * dy, ovy_[b] + w_[b] * dx);
    fx_[b] += f.fx_N;
    fy_[b] += f.fy_N;
    tz_[b] += (x - cx_[b]) * f.fy_N - (y - cy_[b]) * f.fx_N;
  }
  tau_[0] = hip_torque_Nm;
  const double kd = config_.trunk_damping_Nms_rad;
  for (size_t i = 1; i < tau_.size(); ++i) tau_[i] = -stiffness_Nm_rad * q[3 + i] - kd * qd[3 + i];
}

}  // namespace trunk::sim::compare
