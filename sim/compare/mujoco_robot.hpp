// The twin's robot in MuJoCo (the `mujoco` wheel's C library), for the side-by-side benchmark and its
// physics check. The MJCF is generated from the project's robot spec (robot_spec.hpp: the same masses,
// centres of mass and rotational inertias, the same planar joints: the lower body slides in x and y and
// turns about the ankle, each trunk link turns about its proximal joint) with the twin's dt. MuJoCo's own
// contacts, constraints and gravity are off: every force is the twin's law, computed by PlanarLoads and
// applied each step between mj_step1 and mj_step2 (xfrc_applied at the bodies' COMs, qfrc_applied on the
// joints). The integrator is MuJoCo's Euler (semi-implicit, as Bullet's articulated-body step + positions).
#pragma once

#include <memory>
#include <string>

#include "planar_loads.hpp"

struct mjModel_;
struct mjData_;

namespace trunk::sim::compare {

// The MJCF text of the robot of config (dt_s as the timestep).
std::string robot_mjcf(const TwinConfig& config, double dt_s);

class MujocoRobot {
 public:
  // Throws std::runtime_error with MuJoCo's message if the model does not compile.
  MujocoRobot(const TwinConfig& config, double dt_s);
  ~MujocoRobot();
  MujocoRobot(const MujocoRobot&) = delete;
  MujocoRobot& operator=(const MujocoRobot&) = delete;

  void set_state(const JointState& s);
  JointState state() const;
  // One physics step: mj_step1, the loads at the step's start, mj_step2.
  void step(double stiffness_Nm_rad, double hip_torque_Nm, bool support_active);
  double time_s() const;
  static const char* version();

 private:
  PlanarLoads loads_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
};

}  // namespace trunk::sim::compare
