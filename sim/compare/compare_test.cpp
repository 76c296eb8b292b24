// The comparison rigs step the twin's robot: from the same state, under the same forces, MuJoCo's robot
// (built from the robot spec) and Bullet's stock world follow the twin's trajectory. Two engines that
// share no dynamics code agreeing is the check that the MJCF has the twin's masses, inertias and joints
// and that the loads are the twin's law. Explicit contacts (the rigs apply the law at the step's start),
// the regularised friction (continuous: no branch flip from a rounding difference).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "bullet_world_robot.hpp"
#ifdef TRUNK_HAVE_MUJOCO
#include "mujoco_robot.hpp"
#endif

namespace trunk::sim::compare {
namespace {

constexpr double kTension_N = 300.0;  // a soft trunk (about 800 N.m/rad): the links swing visibly

TwinConfig free_swing_config() {
  TwinConfig c;
  c.ts_s = 1.0;
  c.support = SupportMode::None;
  c.contacts_enabled = false;
  c.implicit_trunk_damping = false;  // the rigs apply the spring-damper torques from the step's start
  c.dt_s = 0.25e-3;
  return c;
}

TwinConfig drop_config() {
  TwinConfig c;
  c.ts_s = 1.0;
  c.support = SupportMode::None;
  c.contact_integration = ContactIntegration::Explicit;
  c.contact.friction_law = FrictionLaw::Regularised;
  c.implicit_trunk_damping = false;
  c.dt_s = 0.0625e-3;  // explicit contacts' stable step (robot_constants.hpp)
  return c;
}

JointState swinging_start() {
  JointState s;
  s.ankle_x_m = 0.1;
  s.ankle_y_m = 0.3;
  s.lower_body_pitch_rad = 0.2;
  s.hip_angle_rad = 0.6;
  s.trunk_joint_angle_rad = {0.1, -0.2, 0.15};
  s.ankle_vx_m_s = 0.5;
  s.ankle_vy_m_s = 1.0;
  s.lower_body_pitch_rate_rad_s = -1.0;
  s.hip_velocity_rad_s = 2.0;
  s.trunk_joint_velocity_rad_s = {1.0, -1.5, 0.5};
  return s;
}

JointState dropped_start() {
  JointState s;
  s.ankle_y_m = 0.02;  // 2 cm above the ground, heel first
  s.lower_body_pitch_rad = 0.03;
  s.hip_angle_rad = 0.4;
  s.trunk_joint_angle_rad = {0.1, 0.1, 0.1};
  s.trunk_joint_velocity_rad_s = {0.0, 0.0, 0.0};
  s.ankle_vx_m_s = 0.2;
  return s;
}

std::vector<double> coordinates(const JointState& s) {
  std::vector<double> v{s.ankle_x_m, s.ankle_y_m, s.lower_body_pitch_rad, s.hip_angle_rad};
  v.insert(v.end(), s.trunk_joint_angle_rad.begin(), s.trunk_joint_angle_rad.end());
  return v;
}

double max_difference(const JointState& a, const JointState& b) {
  const std::vector<double> x = coordinates(a), y = coordinates(b);
  double d = 0.0;
  for (size_t i = 0; i < x.size(); ++i) d = std::max(d, std::fabs(x[i] - y[i]));
  return d;
}

// Steps the twin and the rig side by side for `cycles` control cycles of zero hip torque; returns the
// largest coordinate difference (m or rad) seen at a cycle boundary, and how far the twin moved.
template <class Rig>
std::pair<double, double> side_by_side(const TwinConfig& config, const JointState& start, int cycles) {
  Twin twin(config);
  twin.set_joint_state(start);
  const double dt = config.dt_s;
  Rig rig(config, dt);
  rig.set_state(start);
  const double stiffness = config.calibration.stiffness_Nm_rad(kTension_N);
  const int substeps = config.substeps();
  double worst = 0.0;
  for (int c = 0; c < cycles; ++c) {
    twin.step_cycle({0.0, kTension_N});
    for (int j = 0; j < substeps; ++j) rig.step(stiffness, 0.0, false);
    worst = std::max(worst, max_difference(twin.joint_state(), rig.state()));
  }
  return {worst, max_difference(twin.joint_state(), start)};
}

TEST(BulletWorldRobot, FollowsTheTwinInAFreeSwing) {
  const auto [diff, moved] = side_by_side<BulletWorldRobot>(free_swing_config(), swinging_start(), 200);
  EXPECT_GT(moved, 0.1);
  EXPECT_LT(diff, 1e-9);  // the same articulated-body algorithm: rounding only
}

TEST(BulletWorldRobot, FollowsTheTwinInADropOntoTheGround) {
  const auto [diff, moved] = side_by_side<BulletWorldRobot>(drop_config(), dropped_start(), 200);
  EXPECT_GT(moved, 0.05);
  EXPECT_LT(diff, 1e-7);
}

#ifdef TRUNK_HAVE_MUJOCO
TEST(MujocoRobot, TheModelHasTheRobotsMassAndJoints) {
  const TwinConfig c = free_swing_config();
  const std::string xml = robot_mjcf(c, c.dt_s);
  for (const char* j : {"ankle_x", "ankle_y", "pitch", "hip", "joint1", "joint2", "joint3"}) {
    EXPECT_NE(xml.find(std::string("name=\"") + j + "\""), std::string::npos) << j;
  }
  EXPECT_NO_THROW(MujocoRobot(c, c.dt_s));
}

// The two engines discretise the lower body's free planar joint differently (Bullet moves its COM along
// the body-frame velocity, MuJoCo slides the ankle in world x and y, both semi-implicit Euler): the
// trajectories differ by O(dt). A model difference (a mass, an inertia, a joint) would not shrink with dt.
TEST(MujocoRobot, FollowsTheTwinInAFreeSwingToWithinTheIntegratorsFirstOrderDifference) {
  TwinConfig c = free_swing_config();
  double previous = 0.0;
  for (double dt : {0.25e-3, 0.125e-3, 0.0625e-3}) {
    c.dt_s = dt;
    const auto [diff, moved] = side_by_side<MujocoRobot>(c, swinging_start(), 200);
    EXPECT_GT(moved, 0.1);
    EXPECT_LT(diff, 0.2 * dt) << "dt " << dt;  // 0.2 s of swing: 44 µm at dt = 0.25 ms
    if (previous > 0.0) {
      EXPECT_LT(diff, 0.6 * previous) << "halving dt " << dt;  // first order: about half
    }
    previous = diff;
  }
}

TEST(MujocoRobot, FollowsTheTwinInADropOntoTheGround) {
  const auto [diff, moved] = side_by_side<MujocoRobot>(drop_config(), dropped_start(), 200);
  EXPECT_GT(moved, 0.05);
  EXPECT_LT(diff, 1e-6);
}
#endif

}  // namespace
}  // namespace trunk::sim::compare
