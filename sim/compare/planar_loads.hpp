// The twin's forces, computed by hand for another engine stepping the same robot (the comparison rigs:
// mujoco_robot.hpp, bullet_world_robot.hpp). From the robot's generalised coordinates in one engine-neutral
// form — q = (ankle x, ankle y, lower-body pitch, hip angle, trunk joint angles), qd their rates (the
// ankle's world velocity, the pitch rate, the joint rates) — it computes what the twin applies each
// physics step (twin.cpp): gravity on every body, the penalty contact law of contact_model.hpp at the
// twin's own contact points (explicit: the law at the step-start velocity), the hip torque and the trunk
// joints' spring-dampers. Bodies: 0 = lower body, k = trunk link k; forces at each body's COM, world frame.
#pragma once

#include <cstddef>
#include <vector>

#include "contact_model.hpp"
#include "robot_spec.hpp"
#include "twin.hpp"
#include "twin_config.hpp"

namespace trunk::sim::compare {

class PlanarLoads {
 public:
  // The robot, contact points (where the twin built from config has them), contact law, gravity and
  // trunk damping of that config.
  explicit PlanarLoads(const TwinConfig& config);

  size_t bodies() const { return inertia_.trunk_links.size() + 1; }
  size_t coordinates() const { return bodies() + 2; }  // 3 for the lower body, 1 per trunk link
  const RobotInertia& inertia() const { return inertia_; }
  const TwinConfig& config() const { return config_; }

  // The loads at state (q, qd) (coordinates() values each): the support's points count only while
  // support_active. stiffness_Nm_rad is the trunk joints' Kp.
  void compute(const double* q, const double* qd, double stiffness_Nm_rad, double hip_torque_Nm,
               bool support_active);
  const std::vector<double>& body_fx_N() const { return fx_; }
  const std::vector<double>& body_fy_N() const { return fy_; }
  const std::vector<double>& body_tz_Nm() const { return tz_; }
  const std::vector<double>& joint_torque_Nm() const { return tau_; }  // hip, then trunk joints

  // JointState <-> (q, qd) in this class's form.
  static void to_coordinates(const JointState& s, double* q, double* qd);
  JointState from_coordinates(const double* q, const double* qd) const;

 private:
  struct Point {
    size_t body;
    double local_x_m, local_y_m, surface_y_m;
    bool is_support;
  };
  void kinematics(const double* q, const double* qd);

  TwinConfig config_;
  RobotInertia inertia_;
  std::vector<Point> points_;
  // per body: frame origin, cos/sin of its angle, angular rate, origin velocity, COM
  std::vector<double> ox_, oy_, c_, s_, w_, ovx_, ovy_, cx_, cy_;
  std::vector<double> fx_, fy_, tz_, tau_;
};

}  // namespace trunk::sim::compare
