// The twin's multibody stepped the stock way: a btMultiBody in a btMultiBodyDynamicsWorld (Bullet's
// multibody constraint solver, stepSimulation), where the twin calls the articulated-body step and the
// position update directly (twin.cpp). The same bodies and joints as the twin's (twin_build.cpp), no
// collider; the world's gravity is off and every force is the twin's law, computed by PlanarLoads and
// added before each step (addLinkForce / addLinkTorque / addJointTorque, which the world clears after it).
#pragma once

#include <memory>

#include "planar_loads.hpp"

class btMultiBody;
class btMultiBodyDynamicsWorld;
class btDefaultCollisionConfiguration;
class btCollisionDispatcher;
class btDbvtBroadphase;
class btMultiBodyConstraintSolver;

namespace trunk::sim::compare {

class BulletWorldRobot {
 public:
  BulletWorldRobot(const TwinConfig& config, double dt_s);
  ~BulletWorldRobot();
  BulletWorldRobot(const BulletWorldRobot&) = delete;
  BulletWorldRobot& operator=(const BulletWorldRobot&) = delete;

  void set_state(const JointState& s);
  JointState state() const;
  // One world step (stepSimulation(dt, 0): exactly one internal step of dt) with the loads at its start.
  void step(double stiffness_Nm_rad, double hip_torque_Nm, bool support_active);

 private:
  void read_coordinates(double* q, double* qd) const;

  PlanarLoads loads_;
  double dt_s_;
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  std::unique_ptr<btMultiBodyConstraintSolver> solver_;
  std::unique_ptr<btMultiBodyDynamicsWorld> world_;
  std::unique_ptr<btMultiBody> mb_;
  std::vector<double> q_, qd_;
};

}  // namespace trunk::sim::compare
