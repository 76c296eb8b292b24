// The physical parameters of robot_parameters.hpp, each checked against the physics it stands for (not
// against numbers the twin happens to produce): a torque constant scale multiplies the torque and the
// acceleration it gives, the drive's lag has its time constant and its dead time its length, the encoder's
// offset is in the reading only, the disc scale multiplies the joint spring, and the contact stiffness
// sets the static sink as weight / k.
#include "robot_parameters.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "twin.hpp"

namespace trunk::sim {
namespace {

// Model A in free flight from rest (no gravity, no contacts): the hip's response to its torque alone.
TwinConfig free_flight() {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset("A");
  c.ts_s = 1.0;
  c.settle_s = 0.0;
  c.gravity_m_s2 = 0.0;
  c.contacts_enabled = false;
  return c;
}

double hip_rate_after_one_cycle(const TwinConfig& c, double torque_Nm) {
  Twin twin(c);
  twin.step_cycle({torque_Nm, twin.ground_truth().tension_command_N});
  return twin.ground_truth().joints.hip_velocity_rad_s;
}

TEST(RobotParameters, TheTableHoldsEveryDefaultInsideItsRange) {
  for (const RobotParameter& p : kRobotParameters) {
    EXPECT_LE(p.min, p.default_value) << p.name;
    EXPECT_GE(p.max, p.default_value) << p.name;
    EXPECT_EQ(find_robot_parameter(p.name), &p);
    EXPECT_NO_THROW(check_robot_parameter(p, p.default_value));
    EXPECT_THROW(check_robot_parameter(p, p.max * 2.0 + 1.0), std::invalid_argument) << p.name;
    EXPECT_THROW(check_robot_parameter(p, std::nan("")), std::invalid_argument) << p.name;
  }
  EXPECT_EQ(find_robot_parameter("no-such"), nullptr);
}

TEST(RobotParameters, TorqueScaleTwoDoublesTheTorqueAndTheHipsAcceleration) {
  TwinConfig nominal = free_flight(), doubled = free_flight();
  doubled.hip_drive.torque_scale = 2.0;
  Twin a(nominal), b(doubled);
  a.step_cycle({100.0, a.ground_truth().tension_command_N});
  b.step_cycle({100.0, b.ground_truth().tension_command_N});
  EXPECT_DOUBLE_EQ(a.sensors().hip_torque_Nm, 100.0);
  EXPECT_DOUBLE_EQ(b.sensors().hip_torque_Nm, 200.0);  // the drive's measured torque
  // From rest one step is linear in the torque: twice the torque, twice the hip's rate.
  EXPECT_NEAR(hip_rate_after_one_cycle(doubled, 100.0) / hip_rate_after_one_cycle(nominal, 100.0), 2.0, 1e-9);
  EXPECT_NEAR(hip_rate_after_one_cycle(doubled, 100.0), hip_rate_after_one_cycle(nominal, 200.0), 1e-12);
}

TEST(RobotParameters, DriveLagIsAFirstOrderStepResponseWithItsTimeConstant) {
  TwinConfig c = free_flight();
  c.hip_drive.tau_s = 0.02;
  Twin twin(c);
  const double u = 50.0, tension = twin.ground_truth().tension_command_N;
  int k63 = -1;
  for (int k = 1; k <= 100; ++k) {
    twin.step_cycle({u, tension});
    const double t = k * c.dt_s;  // one physics step per cycle: the sensor's mean is the step's torque
    EXPECT_NEAR(twin.sensors().hip_torque_Nm, u * (1.0 - std::exp(-t / c.hip_drive.tau_s)), 1e-9 * u) << k;
    if (k63 < 0 && twin.sensors().hip_torque_Nm >= u * (1.0 - std::exp(-1.0))) k63 = k;
  }
  // 63.2 % of the step is reached one time constant after it (to the cycle).
  EXPECT_NEAR(k63 * c.dt_s, c.hip_drive.tau_s, c.dt_s);
}

TEST(RobotParameters, DriveDelayAppliesEachCommandWholeCyclesLater) {
  TwinConfig c = free_flight();
  c.hip_drive.delay_s = 0.005;
  Twin twin(c);
  const double tension = twin.ground_truth().tension_command_N;
  for (int k = 0; k < 12; ++k) {
    twin.step_cycle({10.0 * (k + 1), tension});
    EXPECT_DOUBLE_EQ(twin.sensors().hip_torque_Nm, k < 5 ? 0.0 : 10.0 * (k - 4)) << k;
  }
  c.hip_drive.delay_s = 0.0025;  // not a whole number of 1 ms cycles
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

TEST(RobotParameters, EncoderOffsetIsInTheReadingNotInTheRobot) {
  TwinConfig c = free_flight(), offset = free_flight();
  offset.hip_encoder_offset_rad = 0.01;
  Twin a(c), b(offset);
  for (int k = 0; k < 20; ++k) {
    a.step_cycle({30.0, a.ground_truth().tension_command_N});
    b.step_cycle({30.0, b.ground_truth().tension_command_N});
    EXPECT_DOUBLE_EQ(b.sensors().hip_angle_rad, b.ground_truth().joints.hip_angle_rad + 0.01);
    EXPECT_DOUBLE_EQ(b.ground_truth().joints.hip_angle_rad, a.ground_truth().joints.hip_angle_rad);
  }
  EXPECT_EQ(a.trajectory_sha256(), b.trajectory_sha256());  // the same motion, bit for bit
}

TEST(RobotParameters, DiscScaleMultipliesTheJointSpring) {
  TwinConfig c = free_flight(), stiff = free_flight();
  stiff.disc_stiffness_scale = 1.5;
  Twin a(c), b(stiff);
  JointState s = a.joint_state();
  s.trunk_joint_angle_rad[0] = 0.1;
  a.set_joint_state(s);
  b.set_joint_state(s);
  const GroundTruth ga = a.ground_truth(), gb = b.ground_truth();
  EXPECT_DOUBLE_EQ(gb.stiffness_Nm_rad, 1.5 * c.calibration.stiffness_Nm_rad(ga.tension_N));
  EXPECT_NEAR(gb.trunk_joint_torque_Nm[0], -1.5 * ga.stiffness_Nm_rad * 0.1, 1e-9);
  EXPECT_NEAR(ga.trunk_joint_torque_Nm[0], -ga.stiffness_Nm_rad * 0.1, 1e-9);
}

TEST(RobotParameters, ACopyCarriesTheDrivesDeadTimeAndLag) {
  TwinConfig c = free_flight();
  c.hip_drive.delay_s = 0.003;
  c.hip_drive.tau_s = 0.01;
  Twin a(c);
  const double tension = a.ground_truth().tension_command_N;
  for (int k = 0; k < 7; ++k) a.step_cycle({5.0 * k, tension});
  Twin b(a);
  for (int k = 7; k < 20; ++k) {
    a.step_cycle({5.0 * k, tension});
    b.step_cycle({5.0 * k, tension});
  }
  EXPECT_EQ(a.trajectory_sha256(), b.trajectory_sha256());
}

// The sum over the points in contact of their depth below the surface, after settling at rest.
double settled_sink_m(double stiffness_N_m, double& weight_N) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset("A");
  c.ts_s = 1.0;
  c.settle_s = 3.0;
  c.support = SupportMode::Trunk;  // holds the trunk with no hip torque
  c.contact.stiffness_N_m = stiffness_N_m;
  Twin twin(c);
  const double tension = twin.ground_truth().tension_command_N;
  for (int64_t k = 0; k < c.settle_cycles(); ++k) twin.step_cycle({0.0, tension});
  const GroundTruth gt = twin.ground_truth();
  EXPECT_LT(gt.kinetic_energy_J, 1e-2 * kRestEnergy_J);  // at rest: the sink is static
  weight_N = twin.inertia().total_mass_kg * c.gravity_m_s2;
  double sink = 0.0;
  for (const ContactPointState& p : gt.contacts) {
    if (p.active && p.y_m < p.surface_y_m) sink += p.surface_y_m - p.y_m;
  }
  return sink;
}

TEST(RobotParameters, ContactStiffnessSetsTheStaticSinkAsWeightOverK) {
  for (double k : {1.0e4, 4.0e4}) {
    double weight = 0.0;
    const double sink = settled_sink_m(k, weight);
    EXPECT_NEAR(k * sink / weight, 1.0, 0.005) << "k " << k;  // sum of k * depth carries the weight
  }
}

}  // namespace
}  // namespace trunk::sim
