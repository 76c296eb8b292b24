#include "app/transition_core.hpp"

#include <gtest/gtest.h>

#include "app/firmware_node_test_support.hpp"

#include <cmath>

namespace trunk::fw {
namespace {

SensorSnapshot live(float angle_rad, float velocity_rad_s, float tension_N) {
  SensorSnapshot s;
  s.hip_angle_rad = angle_rad;
  s.hip_velocity_rad_s = velocity_rad_s;
  s.tension_N = tension_N;
  s.tension_measured = true;
  s.arrived = Watchdog::Inputs{true, true, true, true};
  return s;
}

TEST(TransitionCore, IdleHoldsTheHipAtZeroWithTheStiffTrunk) {
  TransitionCore core(testing::relaxed_config());
  ASSERT_EQ(core.init().config_error, ConfigError::None);
  const Commands c = core.step(live(0.1f, 2.0f, 2000.0f));
  EXPECT_EQ(core.state(), NodeState::Idle);
  EXPECT_TRUE(c.hip_enable);
  EXPECT_EQ(c.theta_d_rad, 0.0f);
  EXPECT_EQ(c.stiffness_setpoint_Nm_per_rad, 5000.0f);  // K_high, the trunk's stiffness, not the hip gain
  EXPECT_NEAR(c.hip_torque_Nm, -1000.0f * 0.1f - 5.0f * 2.0f, 1e-3f);
  EXPECT_EQ(c.tension_setpoint_N, 2000.0f);
  EXPECT_EQ(c.new_faults, 0u);
}

TEST(TransitionCore, RunsTheTransitionFromTheCycleAfterAStartAndRecomputesTheLaw) {
  const FirmwareConfig config = testing::relaxed_config();
  TransitionCore core(config);
  core.init();
  core.step(live(0.0f, 0.0f, 2000.0f));  // the robot is there: inputs live
  const TransitionStateMachine::Params p{200.0f, 5000.0f, 0.15f};
  ASSERT_EQ(core.start(p), CmdResult::Accepted);
  SensorSnapshot s = live(0.0f, 0.0f, 2000.0f);
  s.sync_after_start = true;
  core.step(s);  // t = 0
  EXPECT_EQ(core.state(), NodeState::Running);
  const int64_t t_us = 50000;
  for (int64_t t = config.control_period_us; t < t_us; t += config.control_period_us) core.step(live(0, 0, 2000));
  const Commands c = core.step(live(0.2f, 1.0f, 2000.0f));
  ASSERT_EQ(core.t_us(), t_us);
  const double theta_max = config.trajectory.theta_max_rad;
  const double expected_theta = theta_max * std::pow(std::sin(M_PI * 0.05 / (2.0 * 0.15)), 2);
  EXPECT_NEAR(c.theta_d_rad, expected_theta, 1e-6);
  EXPECT_NEAR(c.hip_torque_Nm, -1000.0 * (0.2 - expected_theta) - 5.0 * 1.0, 1e-3);
  EXPECT_GE(c.stiffness_setpoint_Nm_per_rad, 200.0f);
  EXPECT_LT(c.stiffness_setpoint_Nm_per_rad, 5000.0f);
}

TEST(TransitionCore, ASilentRobotTimesOutAndTheSafeStateDisablesTheHip) {
  TransitionCore core(testing::relaxed_config());
  core.init();
  core.step(live(0, 0, 2000));
  Commands c;
  FaultFlags news = 0;
  for (int k = 0; k < 10; ++k) {
    c = core.step(SensorSnapshot{});  // nothing arrived
    news = static_cast<FaultFlags>(news | c.new_faults);
  }
  EXPECT_EQ(core.state(), NodeState::Fault);
  EXPECT_NE(news & kFaultSyncTimeout, 0u);
  EXPECT_FALSE(c.hip_enable);
  EXPECT_EQ(c.hip_torque_Nm, 0.0f);
  EXPECT_EQ(c.winch_tension_N, 2000.0f);  // open loop at K_high's tension
}

}  // namespace
}  // namespace trunk::fw
