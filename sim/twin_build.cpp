// Building: the contact points, the multibody, the initial posture (twin.hpp's header comment).
#include <limits>
#include <stdexcept>

#include "implicit_contact_solver.hpp"
#include "robot_multibody.hpp"
#include "twin_internal.hpp"

namespace trunk::sim {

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
  hip_drive_ideal_ = config_.hip_drive.ideal();
  hip_delay_line_.assign(static_cast<size_t>(config_.hip_drive.delay_cycles(config_.control_period_s)), 0.0);
  sample_.reserve(trajectory_sample_size(n_links_));
  aba_ = std::make_unique<AbaScratch>();
  {
    std::vector<double> mass{inertia_.lower_body.mass_kg}, izz{inertia_.lower_body.inertia_zz_kg_m2};
    for (const BodyInertia& b : inertia_.trunk_links) {
      mass.push_back(b.mass_kg);
      izz.push_back(b.inertia_zz_kg_m2);
    }
    contact_solver_ = std::make_unique<ImplicitContactSolver>(mass, izz, points_.size());
  }

  monitor_ = RunMonitor(monitor_config());

  tension_N_ = config_.initial_tension_or_default_N();
  tension_command_N_ = tension_N_;
  support_active_ = config_.support != SupportMode::None;

  build_multibody();
  place_initial_posture();
  update_sensors();
}

Twin::Twin(Twin&&) noexcept = default;
Twin& Twin::operator=(Twin&&) noexcept = default;
Twin::~Twin() = default;

void Twin::build_multibody() { mb_ = build_robot_multibody(config_.robot, inertia_); }

void Twin::place_initial_posture() {
  JointState js;
  js.trunk_joint_angle_rad.assign(n_links_ - 1, 0.0);
  js.trunk_joint_velocity_rad_s.assign(n_links_ - 1, 0.0);
  set_joint_state(js);
}

int Twin::degrees_of_freedom() const { return mb_->getNumDofs(); }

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

}  // namespace trunk::sim
