#include "twin.hpp"

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyLink.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chain_mass_matrix.hpp"

#ifndef BT_USE_DOUBLE_PRECISION
#error "the twin needs Bullet's double-precision build (BT_USE_DOUBLE_PRECISION)"
#endif

namespace trunk::sim {

// A named point fixed to a body, touching a horizontal surface with the penalty model.
struct Twin::PointDef {
  std::string name;
  ContactPointKind kind;
  int body;             // 0 = lower body, k = trunk link k
  double local_x_m;     // in the body's frame (lower body: ankle origin; link: proximal-joint origin)
  double local_y_m;
  double surface_y_m;
  bool is_support;
  bool is_fall;
};

// Per-body planar kinematics: frame origin, angle, rates and centre of mass, in world coordinates.
struct Twin::Kinematics {
  std::vector<double> angle, cos_a, sin_a, omega;  // body angle from world +x (lower body: its pitch)
  std::vector<double> ox, oy, ovx, ovy;            // frame origin position / velocity
  std::vector<double> cx, cy, cvx, cvy;            // centre of mass position / velocity

  void resize(size_t n) {
    for (auto* v : {&angle, &cos_a, &sin_a, &omega, &ox, &oy, &ovx, &ovy, &cx, &cy, &cvx, &cvy}) v->assign(n, 0.0);
  }
};

struct Twin::Scratch {
  // A contact point in contact during one step, under an implicit contact integration.
  struct ImplicitPoint {
    size_t index = 0;  // in points_
    int body = 0;
    double x = 0.0, y = 0.0, h = 0.0, vx_start = 0.0, vy_start = 0.0;
    double vx_free = 0.0, vy_free = 0.0;  // end-of-step velocity without any implicit contact force
    PointResponse k;
    double fx = 0.0, fy = 0.0;
    size_t first = 0;  // ChainMassMatrix::first_nonzero(body)
    // Jacobian rows (chain coordinates) and L^-1 R J^T (factor space): size() values each, in `buffer`.
    double *jx = nullptr, *jy = nullptr, *wx = nullptr, *wy = nullptr;
  };

  btAlignedObjectArray<btScalar> r;
  btAlignedObjectArray<btVector3> v;
  btAlignedObjectArray<btMatrix3x3> m;
  // Implicit contact integration (no allocation while stepping: sized at construction).
  std::unique_ptr<ChainMassMatrix> chain;
  std::vector<ImplicitPoint> implicit_points;  // one slot per contact point
  std::vector<double> buffer;                  // their vectors
  size_t implicit_count = 0;
  std::vector<size_t> order;  // the solve order of implicit_points[0 .. implicit_count): by body, root first
  std::vector<double> xi_free, dxi;  // generalized velocity (chain coordinates) after the ABA; its change
  std::vector<double> z;             // dt * D^-1 sum_p w_p F_p (factor space): dxi = L^-T z
  std::vector<btScalar> delta_qd;    // the change in Bullet's velocity vector (6 base + dofs)
};

namespace {

constexpr double kTimeTolerance_s = 1e-9;
// Projected Gauss-Seidel sweeps over the points in contact (implicit contact integration). One suffices:
// the sweep starts from the explicit forces (the normal ones carry the weight and couple the points most)
// and ends with the lightest body's points, which are then exactly consistent with the law; the heavy
// lower body's points keep a residual of order (their coupling to those points) x (the correction), which
// the next step absorbs (the settled foot moves < 0.2 mm, tests; more sweeps change the dt study < 0.1 %).
constexpr int kImplicitContactSweeps = 1;

double wrap_angle(double a) {
  double w = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

}  // namespace

Twin::Twin(TwinConfig config) : config_(std::move(config)) {
  config_.validate();
  inertia_ = compute_inertia(config_.robot);
  n_links_ = config_.robot.trunk.link_count();
  substeps_support_ = config_.substeps_support();
  substeps_ = config_.substeps();
  settle_cycles_ = config_.settle_cycles();
  end_cycle_ = config_.end_cycle();

  const auto& trunk = config_.robot.trunk;
  const auto& lb = config_.robot.lower_body;
  const double leg = lb.leg_length_m;
  const double x_toe = 0.5 * lb.foot_length_m;
  const double x_support = x_toe + config_.support_ahead_of_toe_m;  // ankle at x = 0 initially

  // ---- contact points (order fixed: it is the order of force accumulation) ----
  points_.push_back({"heel", ContactPointKind::Heel, 0, -x_toe, 0.0, 0.0, false, false});
  points_.push_back({"toe", ContactPointKind::Toe, 0, x_toe, 0.0, 0.0, false, false});
  const SupportMode s = config_.support;
  if (s == SupportMode::ArmGround || s == SupportMode::Arm) {
    // The hand: the point of the arm's link frame that starts on the ground at x_support.
    const size_t k = trunk_link_holding(trunk, config_.arm_attach_distance_m);
    const double start = trunk_link_start_m(trunk, k);
    points_.push_back({"hand", ContactPointKind::SupportHand, static_cast<int>(k + 1), x_support - start, -leg, 0.0,
                       true, false});
  }
  if (s == SupportMode::ArmGround || s == SupportMode::Ground || s == SupportMode::Both) {
    points_.push_back({"ground_support", ContactPointKind::SupportGround, 0, x_support, 0.0, 0.0, true, false});
  }
  if (s == SupportMode::Trunk || s == SupportMode::Both) {
    // World-fixed support at the trunk's initial height under the trunk point that starts above it.
    if (x_support > trunk.total_length_m()) {
      throw std::invalid_argument("support 'trunk': the support at x = " + std::to_string(x_support) +
                                  " m is beyond the trunk's tip");
    }
    const size_t k = trunk_link_holding(trunk, x_support);
    const double start = trunk_link_start_m(trunk, k);
    points_.push_back({"trunk_support", ContactPointKind::SupportTrunk, static_cast<int>(k + 1), x_support - start, 0.0,
                       leg, true, false});
  }
  points_.push_back({"hip", ContactPointKind::FallHip, 0, 0.0, leg, 0.0, false, true});
  for (size_t k = 1; k < n_links_; ++k) {
    points_.push_back({"joint" + std::to_string(k), ContactPointKind::FallJoint, static_cast<int>(k),
                       trunk.link_length_m[k - 1], 0.0, 0.0, false, true});
  }
  points_.push_back({"head", ContactPointKind::FallHead, static_cast<int>(n_links_), trunk.link_length_m.back(), 0.0,
                     0.0, false, true});

  kin_ = std::make_unique<Kinematics>();
  kin_->resize(n_links_ + 1);
  body_fx_.assign(n_links_ + 1, 0.0);
  body_fy_.assign(n_links_ + 1, 0.0);
  body_tz_.assign(n_links_ + 1, 0.0);
  joint_torque_.assign(n_links_ - 1, 0.0);
  cycle_fx_sum_.assign(points_.size(), 0.0);
  cycle_fy_sum_.assign(points_.size(), 0.0);
  sensors_.link_pitch_rad.assign(n_links_, 0.0);
  sample_.reserve(trajectory_sample_size(n_links_));
  scratch_ = std::make_unique<Scratch>();
  {
    std::vector<double> mass{inertia_.lower_body.mass_kg}, izz{inertia_.lower_body.inertia_zz_kg_m2};
    for (const BodyInertia& b : inertia_.trunk_links) {
      mass.push_back(b.mass_kg);
      izz.push_back(b.inertia_zz_kg_m2);
    }
    scratch_->chain = std::make_unique<ChainMassMatrix>(mass, izz);
    const size_t nq = scratch_->chain->size();
    scratch_->implicit_points.resize(points_.size());
    scratch_->order.assign(points_.size(), 0);
    scratch_->buffer.assign(4 * nq * points_.size(), 0.0);
    double* next = scratch_->buffer.data();
    for (Scratch::ImplicitPoint& ip : scratch_->implicit_points) {
      for (double** v : {&ip.jx, &ip.jy, &ip.wx, &ip.wy}) {
        *v = next;
        next += nq;
      }
    }
    scratch_->xi_free.assign(nq, 0.0);
    scratch_->dxi.assign(nq, 0.0);
    scratch_->z.assign(nq, 0.0);
  }

  monitor_ = RunMonitor(monitor_config());

  tension_N_ = config_.initial_tension_or_default_N();
  tension_command_N_ = tension_N_;
  support_active_ = config_.support != SupportMode::None;

  build_multibody();
  scratch_->delta_qd.assign(6 + static_cast<size_t>(mb_->getNumDofs()), 0.0);
  place_initial_posture();
  update_sensors();
}

Twin::Twin(const Twin& other) : Twin(other.config_) { restore_state(other.save_state()); }

Twin& Twin::operator=(const Twin& other) {
  if (this != &other) {
    Twin copy(other);
    *this = std::move(copy);
  }
  return *this;
}

Twin::Twin(Twin&&) noexcept = default;
Twin& Twin::operator=(Twin&&) noexcept = default;
Twin::~Twin() = default;

void Twin::build_multibody() {
  const auto& lb = inertia_.lower_body;
  const auto& trunk = config_.robot.trunk;
  const int n_bullet_links = static_cast<int>(n_links_) + 1;
  // The base is the fixed world; its mass and inertia never enter the dynamics of a fixed base.
  mb_ = std::make_unique<btMultiBody>(n_bullet_links, btScalar(1), btVector3(1, 1, 1), true, false);
  mb_->setBasePos(btVector3(0, 0, 0));
  mb_->setWorldToBaseRot(btQuaternion(0, 0, 0, 1));
  const btVector3 z(0, 0, 1);
  const btQuaternion identity(0, 0, 0, 1);

  // Lower body: planar joint; its position variables are then (pitch, y_com, x_com) in world terms.
  mb_->setupPlanar(0, lb.mass_kg, btVector3(lb.inertia_xx_kg_m2, lb.inertia_yy_kg_m2, lb.inertia_zz_kg_m2), -1,
                   identity, z, btVector3(0, 0, 0), true);
  for (size_t k = 0; k < n_links_; ++k) {
    const BodyInertia& b = inertia_.trunk_links[k];
    btVector3 parent_com_to_pivot;
    if (k == 0) {
      // hip: the leg's top, 'leg length' above the ankle, in the lower body's COM frame
      parent_com_to_pivot = btVector3(-lb.com_x_m, config_.robot.lower_body.leg_length_m - lb.com_y_m, 0);
    } else {
      const BodyInertia& p = inertia_.trunk_links[k - 1];
      parent_com_to_pivot = btVector3(trunk.link_length_m[k - 1] - p.com_x_m, -p.com_y_m, 0);
    }
    mb_->setupRevolute(static_cast<int>(k) + 1, b.mass_kg,
                       btVector3(b.inertia_xx_kg_m2, b.inertia_yy_kg_m2, b.inertia_zz_kg_m2), static_cast<int>(k),
                       identity, z, parent_com_to_pivot, btVector3(b.com_x_m, b.com_y_m, 0), true);
  }
  mb_->finalizeMultiDof();
  // No Bullet-side damping, clamping or sleeping: every force is the model's.
  mb_->setLinearDamping(0);
  mb_->setAngularDamping(0);
  mb_->setUseGyroTerm(false);  // exactly zero for planar motion anyway (omega parallel to a principal axis)
  mb_->setMaxCoordinateVelocity(std::numeric_limits<btScalar>::infinity());
  mb_->setCanSleep(false);
  mb_->setHasSelfCollision(false);
}

void Twin::place_initial_posture() {
  JointState js;
  js.trunk_joint_angle_rad.assign(n_links_ - 1, 0.0);
  js.trunk_joint_velocity_rad_s.assign(n_links_ - 1, 0.0);
  set_joint_state(js);
}

int Twin::degrees_of_freedom() const { return mb_->getNumDofs(); }

double Twin::time_s() const {
  return static_cast<double>(cycle_ - settle_cycles_) * config_.control_period_s;
}

void Twin::set_joint_state(const JointState& s) {
  if (s.trunk_joint_angle_rad.size() != n_links_ - 1 || s.trunk_joint_velocity_rad_s.size() != n_links_ - 1) {
    throw std::invalid_argument("joint state: " + std::to_string(n_links_ - 1) + " trunk joint values expected");
  }
  const auto& lb = inertia_.lower_body;
  const double c = std::cos(s.lower_body_pitch_rad), sn = std::sin(s.lower_body_pitch_rad);
  const double rx = c * lb.com_x_m - sn * lb.com_y_m, ry = sn * lb.com_x_m + c * lb.com_y_m;  // ankle -> COM
  const double w = s.lower_body_pitch_rate_rad_s;
  const double vcx = s.ankle_vx_m_s - w * ry, vcy = s.ankle_vy_m_s + w * rx;
  const double q0[3] = {s.lower_body_pitch_rad, s.ankle_y_m + ry, s.ankle_x_m + rx};
  // Bullet's planar velocity dofs are the COM velocity in the lower body's own frame (along y, then x).
  const double qd0[3] = {w, -sn * vcx + c * vcy, c * vcx + sn * vcy};
  mb_->setJointPosMultiDof(0, q0);
  mb_->setJointVelMultiDof(0, qd0);
  mb_->setJointPos(1, s.hip_angle_rad);
  mb_->setJointVel(1, s.hip_velocity_rad_s);
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    mb_->setJointPos(static_cast<int>(i) + 2, s.trunk_joint_angle_rad[i]);
    mb_->setJointVel(static_cast<int>(i) + 2, s.trunk_joint_velocity_rad_s[i]);
  }
  update_sensors();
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
  const bool implicit = config_.contact_integration != ContactIntegration::Explicit;
  Scratch& sc = *scratch_;
  sc.implicit_count = 0;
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
      }
      if (implicit) {  // solved after the free motion (solve_implicit_contacts)
        Scratch::ImplicitPoint& ip = sc.implicit_points[sc.implicit_count++];
        ip.index = pi;
        ip.body = b;
        ip.x = x;
        ip.y = y;
        ip.h = h;
        ip.vx_start = vx;
        ip.vy_start = vy;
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

  // Trunk joints: rubber-disc spring-dampers.
  const btScalar* v = mb_->getVelocityVector() + 6;
  const double kd = config_.trunk_damping_Nms_rad;
  for (size_t i = 0; i + 1 < n_links_; ++i) {
    const double theta = mb_->getLink(static_cast<int>(i) + 2).m_jointPos[0];
    joint_torque_[i] = -stiffness * theta - kd * v[4 + i];
  }

  // Hand the forces to the multibody (world frame, at each body's COM) and step its velocities.
  for (size_t b = 0; b < nb; ++b) {
    btMultibodyLink& link = mb_->getLink(static_cast<int>(b));
    link.m_appliedForce.setValue(body_fx_[b], body_fy_[b], 0);
    link.m_appliedTorque.setValue(0, 0, body_tz_[b]);
  }
  mb_->getLink(1).m_jointTorque[0] = hip_torque_Nm_;
  for (size_t i = 0; i + 1 < n_links_; ++i) mb_->getLink(static_cast<int>(i) + 2).m_jointTorque[0] = joint_torque_[i];

  mb_->computeAccelerationsArticulatedBodyAlgorithmMultiDof(dt_s, scratch_->r, scratch_->v, scratch_->m, false, false,
                                                            false);
  if (sc.implicit_count > 0) {
    solve_implicit_contacts(dt_s);
    for (size_t j = 0; j < sc.implicit_count; ++j) {
      const Scratch::ImplicitPoint& ip = sc.implicit_points[j];
      cycle_fx_sum_[ip.index] += ip.fx;
      cycle_fy_sum_[ip.index] += ip.fy;
      if (points_[ip.index].is_support && (ip.fx != 0.0 || ip.fy != 0.0)) support_loaded = true;
    }
  }

  // Monitor: only what it still needs (the whole-body COM is skipped once the run is known dynamic).
  if (!monitor_.finished()) {
    obs.hip_torque_Nm = hip_torque_Nm_;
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

void Twin::solve_implicit_contacts(double dt_s) {
  // After the ABA, Bullet's velocities are the free end-of-step velocities (every force but the implicit
  // contacts'). Each point's contact force then solves the law at its end-of-step velocity
  // v+ = v_free + sum_q K_pq F_q (K_pq = dt J_p M^-1 J_q^T = dt sum_i w_p,i w_q,i / D_i, M = L D L^T from
  // ChainMassMatrix at the step's start), by projected Gauss-Seidel over the points (exact for one point); the forces' velocity
  // change dt M^-1 sum_p J_p^T F_p is then added to Bullet's velocities, as the ABA would have added it.
  Scratch& sc = *scratch_;
  const Kinematics& k = *kin_;
  ChainMassMatrix& chain = *sc.chain;
  if (!chain.set_posture(k.cx.data(), k.cy.data(), k.ox.data(), k.oy.data())) {
    throw std::runtime_error("twin: the chain's mass matrix is not positive definite at this posture");
  }
  const size_t nq = chain.size();
  const double* inv_d = chain.inverse_pivots();
  const btScalar* v = mb_->getVelocityVector() + 6;
  const double c0 = k.cos_a[0], s0 = k.sin_a[0];
  sc.xi_free[0] = c0 * v[2] - s0 * v[1];  // Bullet: COM velocity in the lower body's frame (y, then x)
  sc.xi_free[1] = s0 * v[2] + c0 * v[1];
  double phi_dot = v[0];
  sc.xi_free[2] = phi_dot;
  for (size_t b = 1; b <= n_links_; ++b) {
    phi_dot += v[2 + b];
    sc.xi_free[2 + b] = phi_dot;
  }
  std::fill(sc.z.begin(), sc.z.end(), 0.0);
  for (size_t j = 0; j < sc.implicit_count; ++j) {
    Scratch::ImplicitPoint& ip = sc.implicit_points[j];
    const size_t body = static_cast<size_t>(ip.body);
    chain.point_jacobian(body, ip.x, ip.y, ip.jx, ip.jy);
    chain.forward(ip.jx, body, ip.wx);
    chain.forward(ip.jy, body, ip.wy);
    ip.first = chain.first_nonzero(body);
    const double* __restrict wx = ip.wx;
    const double* __restrict wy = ip.wy;
    double* __restrict z = sc.z.data();
    double kxx = 0.0, kxy = 0.0, kyy = 0.0;
    for (size_t i = ip.first; i < nq; ++i) {
      kxx += wx[i] * wx[i] * inv_d[i];
      kxy += wx[i] * wy[i] * inv_d[i];
      kyy += wy[i] * wy[i] * inv_d[i];
    }
    ip.k = {dt_s * kxx, dt_s * kxy, dt_s * kyy};
    double vx = 0.0, vy = 0.0;  // J xi_free over the point's non-zeros (X, Y, phi_0 .. phi_body)
    for (size_t i = 0; i < 3 + body; ++i) {
      vx += ip.jx[i] * sc.xi_free[i];
      vy += ip.jy[i] * sc.xi_free[i];
    }
    ip.vx_free = vx;
    ip.vy_free = vy;
    // Initial guess: the explicit force (the normal forces carry the weight and couple the points most).
    const ContactForce f0 = contact_force(config_.contact, ip.h, ip.vx_start, ip.vy_start);
    ip.fx = f0.fx_N;
    ip.fy = f0.fy_N;
    const double fx = dt_s * ip.fx, fy = dt_s * ip.fy;
    for (size_t i = ip.first; i < nq; ++i) z[i] += (wx[i] * fx + wy[i] * fy) * inv_d[i];
  }
  // Root first: the light bodies' points, whose own response dominates, come last and so end each sweep
  // consistent with the law whatever the heavier points did before them.
  for (size_t j = 0; j < sc.implicit_count; ++j) {
    size_t i = j;
    for (; i > 0 && sc.implicit_points[sc.order[i - 1]].body > sc.implicit_points[j].body; --i) sc.order[i] = sc.order[i - 1];
    sc.order[i] = j;
  }
  const int sweeps = sc.implicit_count > 1 ? kImplicitContactSweeps : 1;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (size_t o = 0; o < sc.implicit_count; ++o) {
      Scratch::ImplicitPoint& ip = sc.implicit_points[sc.order[o]];
      const double* __restrict wx = ip.wx;
      const double* __restrict wy = ip.wy;
      double* __restrict z = sc.z.data();
      // The point's end-of-step velocity with the other points' current forces but without its own.
      double wzx = 0.0, wzy = 0.0;
      for (size_t i = ip.first; i < nq; ++i) {
        wzx += wx[i] * z[i];
        wzy += wy[i] * z[i];
      }
      const double ax = ip.vx_free + wzx - (ip.k.xx * ip.fx + ip.k.xy * ip.fy);
      const double ay = ip.vy_free + wzy - (ip.k.xy * ip.fx + ip.k.yy * ip.fy);
      const ContactForce f = contact_force_implicit(config_.contact, config_.contact_integration, ip.h, ip.vx_start,
                                                    ip.vy_start, ax, ay, ip.k);
      const double dfx = dt_s * (f.fx_N - ip.fx), dfy = dt_s * (f.fy_N - ip.fy);
      for (size_t i = ip.first; i < nq; ++i) z[i] += (wx[i] * dfx + wy[i] * dfy) * inv_d[i];
      ip.fx = f.fx_N;
      ip.fy = f.fy_N;
    }
  }
  chain.back(sc.z.data(), sc.dxi.data());
  // Chain coordinates -> Bullet's velocity dofs (the inverse of the map above).
  btScalar* d = sc.delta_qd.data() + 6;
  d[0] = sc.dxi[2];
  d[1] = -s0 * sc.dxi[0] + c0 * sc.dxi[1];
  d[2] = c0 * sc.dxi[0] + s0 * sc.dxi[1];
  for (size_t b = 1; b <= n_links_; ++b) d[2 + b] = sc.dxi[2 + b] - sc.dxi[1 + b];
  mb_->applyDeltaVeeMultiDof(sc.delta_qd.data(), 1.0);
}

void Twin::step_cycle(const CycleInputs& in) {
  if (!std::isfinite(in.hip_torque_Nm)) throw std::invalid_argument("hip torque command is not finite");
  if (!std::isfinite(in.tension_command_N)) throw std::invalid_argument("tension command is not finite");
  maybe_hash_initial();
  hip_torque_Nm_ = in.hip_torque_Nm;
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
  const double lag = config_.tension_tau_s > 0.0 ? std::exp(-dt / config_.tension_tau_s) : 0.0;
  for (int j = 0; j < n; ++j) {
    const double t = t0 + j * dt;
    if (support_active_ && config_.remove_support_at_ts && t >= config_.ts_s - kTimeTolerance_s) {
      support_active_ = false;
    }
    // Winch: first-order lag, exact for a command held over the step; lag = 0 gives tension = command.
    tension_N_ = tension_command_N_ + (tension_N_ - tension_command_N_) * lag;
    stiffness_now_ = config_.calibration.stiffness_Nm_rad(tension_N_);
    physics_step(t, dt, stiffness_now_);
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
    if (!monitor_.finished() && cycle_ >= end_cycle_) {
      const GroundTruth gt = ground_truth();
      monitor_.finish(time_s(), gt.hip_y_m, gt.head_y_m, gt.com_x_m, gt.heel_x_m, gt.toe_x_m);
    }
  }
}

bool Twin::finished() const {
  return cycle_ >= end_cycle_ || (config_.stop_at_failure && monitor_.failed());
}

RunResult Twin::result() const {
  RunResult r = monitor_.result();
  r.trajectory_sha256 = trajectory_sha256();
  if (finished() || r.outcome == RunOutcome::Running) r.t_end_s = time_s();
  return r;
}

void Twin::update_sensors() {
  sensors_.cycle = cycle_;
  sensors_.t_s = time_s();
  sensors_.hip_angle_rad = mb_->getLink(1).m_jointPos[0];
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
  gt.stiffness_Nm_rad = config_.calibration.stiffness_Nm_rad(tension_N_);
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
  s.support_active = support_active_;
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
  support_active_ = s.support_active;
  stiffness_now_ = config_.calibration.stiffness_Nm_rad(tension_N_);
  monitor_ = s.monitor;
  hasher_ = s.hasher;
  update_sensors();
}

MonitorConfig Twin::monitor_config() const {
  MonitorConfig mc;
  mc.t_end_s = config_.t_end_s();
  mc.trunk_length_m = config_.robot.trunk.total_length_m();
  mc.trunk_joints = n_links_ - 1;
  mc.upright_head_fraction = config_.upright_head_fraction;
  mc.upright_tolerance_rad = config_.upright_tolerance_rad;
  mc.lower_body_pitch_limit_rad = config_.lower_body_pitch_limit_rad;
  mc.divergence_energy_J = config_.divergence_energy_J;
  mc.total_mass_kg = inertia_.total_mass_kg;
  return mc;
}

void Twin::continue_settled_state(const TwinState& s) {
  if (s.cycle > settle_cycles_) {
    throw std::invalid_argument("twin state: only a state from before the transition (t <= 0) can be continued");
  }
  restore_state(s);
  monitor_.reconfigure(monitor_config());
}

void Twin::physics_step_for_benchmark() {
  stiffness_now_ = config_.calibration.stiffness_Nm_rad(tension_N_);
  physics_step(time_s(), support_active_ ? config_.dt_support_s : config_.dt_s, stiffness_now_);
}

}  // namespace trunk::sim
