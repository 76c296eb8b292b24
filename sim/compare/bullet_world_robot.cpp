#include "bullet_world_robot.hpp"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLink.h>

#include <cmath>
#include <limits>

#include "robot_multibody.hpp"

namespace trunk::sim::compare {

BulletWorldRobot::BulletWorldRobot(const TwinConfig& config, double dt_s)
    : loads_(config),
      dt_s_(dt_s),
      collision_config_(std::make_unique<btDefaultCollisionConfiguration>()),
      dispatcher_(std::make_unique<btCollisionDispatcher>(collision_config_.get())),
      broadphase_(std::make_unique<btDbvtBroadphase>()),
      solver_(std::make_unique<btMultiBodyConstraintSolver>()),
      world_(std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                        collision_config_.get())),
      q_(loads_.coordinates()),
      qd_(loads_.coordinates()) {
  world_->setGravity(btVector3(0, 0, 0));
  mb_ = build_robot_multibody(config.robot, loads_.inertia());  // the twin's own multibody
  world_->addMultiBody(mb_.get());
}

BulletWorldRobot::~BulletWorldRobot() {
  if (world_ && mb_) world_->removeMultiBody(mb_.get());
}

void BulletWorldRobot::set_state(const JointState& s) {
  const BodyInertia& lb = loads_.inertia().lower_body;
  const double c = std::cos(s.lower_body_pitch_rad), sn = std::sin(s.lower_body_pitch_rad);
  const double rx = c * lb.com_x_m - sn * lb.com_y_m, ry = sn * lb.com_x_m + c * lb.com_y_m;  // ankle -> COM
  const double w = s.lower_body_pitch_rate_rad_s;
  const double vcx = s.ankle_vx_m_s - w * ry, vcy = s.ankle_vy_m_s + w * rx;
  double q0[3] = {s.lower_body_pitch_rad, s.ankle_y_m + ry, s.ankle_x_m + rx};
  double qd0[3] = {w, -sn * vcx + c * vcy, c * vcx + sn * vcy};  // COM velocity in the body's frame (y, x)
  mb_->setJointPosMultiDof(0, q0);
  mb_->setJointVelMultiDof(0, qd0);
  mb_->setJointPos(1, s.hip_angle_rad);
  mb_->setJointVel(1, s.hip_velocity_rad_s);
  for (size_t i = 0; i < s.trunk_joint_angle_rad.size(); ++i) {
    mb_->setJointPos(static_cast<int>(i) + 2, s.trunk_joint_angle_rad[i]);
    mb_->setJointVel(static_cast<int>(i) + 2, s.trunk_joint_velocity_rad_s[i]);
  }
}

void BulletWorldRobot::read_coordinates(double* q, double* qd) const {
  const BodyInertia& lb = loads_.inertia().lower_body;
  const double* q0 = mb_->getLink(0).m_jointPos;
  const btScalar* v = mb_->getVelocityVector() + 6;
  const double c = std::cos(q0[0]), s = std::sin(q0[0]), w = v[0];
  const double rx = c * lb.com_x_m - s * lb.com_y_m, ry = s * lb.com_x_m + c * lb.com_y_m;
  q[0] = q0[2] - rx;
  q[1] = q0[1] - ry;
  q[2] = q0[0];
  qd[0] = c * v[2] - s * v[1] + w * ry;
  qd[1] = s * v[2] + c * v[1] - w * rx;
  qd[2] = w;
  for (size_t b = 1; b < loads_.bodies(); ++b) {
    q[2 + b] = mb_->getLink(static_cast<int>(b)).m_jointPos[0];
    qd[2 + b] = v[2 + b];
  }
}

JointState BulletWorldRobot::state() const {
  std::vector<double> q(loads_.coordinates()), qd(loads_.coordinates());
  read_coordinates(q.data(), qd.data());
  return loads_.from_coordinates(q.data(), qd.data());
}

void BulletWorldRobot::step(double stiffness_Nm_rad, double hip_torque_Nm, bool support_active) {
  read_coordinates(q_.data(), qd_.data());
  loads_.compute(q_.data(), qd_.data(), stiffness_Nm_rad, hip_torque_Nm, support_active);
  const size_t nb = loads_.bodies();
  for (size_t b = 0; b < nb; ++b) {
    mb_->addLinkForce(static_cast<int>(b), btVector3(loads_.body_fx_N()[b], loads_.body_fy_N()[b], 0));
    mb_->addLinkTorque(static_cast<int>(b), btVector3(0, 0, loads_.body_tz_Nm()[b]));
  }
  for (size_t j = 0; j + 1 < nb; ++j) {
    mb_->addJointTorque(static_cast<int>(j) + 1, loads_.joint_torque_Nm()[j]);
  }
  world_->stepSimulation(dt_s_, 0, dt_s_);
}

}  // namespace trunk::sim::compare
