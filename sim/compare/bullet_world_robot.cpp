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
  const RobotInertia& in = loads_.inertia();
  const BodyInertia& lb = in.lower_body;
  const auto& trunk = config.robot.trunk;
  const size_t n = in.trunk_links.size();
  // As the twin's (twin_build.cpp): a fixed world base, the lower body on a planar joint, revolute links.
  mb_ = std::make_unique<btMultiBody>(static_cast<int>(n) + 1, btScalar(1), btVector3(1, 1, 1), true, false);
  mb_->setBasePos(btVector3(0, 0, 0));
  mb_->setWorldToBaseRot(btQuaternion(0, 0, 0, 1));
  const btVector3 z(0, 0, 1);
  const btQuaternion identity(0, 0, 0, 1);
  mb_->setupPlanar(0, lb.mass_kg, btVector3(lb.inertia_xx_kg_m2, lb.inertia_yy_kg_m2, lb.inertia_zz_kg_m2), -1,
                   identity, z, btVector3(0, 0, 0), true);
  for (size_t k = 0; k < n; ++k) {
    const BodyInertia& b = in.trunk_links[k];
    const btVector3 parent_com_to_pivot =
        k == 0 ? btVector3(-lb.com_x_m, config.robot.lower_body.leg_length_m - lb.com_y_m, 0)
               : btVector3(trunk.link_length_m[k - 1] - in.trunk_links[k - 1].com_x_m, -in.trunk_links[k - 1].com_y_m, 0);
    mb_->setupRevolute(static_cast<int>(k) + 1, b.mass_kg,
                       btVector3(b.inertia_xx_kg_m2, b.inertia_yy_kg_m2, b.inertia_zz_kg_m2), static_cast<int>(k),
                       identity, z, parent_com_to_pivot, btVector3(b.com_x_m, b.com_y_m, 0), true);
  }
  mb_->finalizeMultiDof();
  mb_->setLinearDamping(0);
  mb_->setAngularDamping(0);
  mb_->setUseGyroTerm(false);
  mb_->setMaxCoordinateVelocity(std::numeric_limits<btScalar>::infinity());
  mb_->setCanSleep(false);
  mb_->setHasSelfCollision(false);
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
