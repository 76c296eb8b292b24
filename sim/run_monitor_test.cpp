#include "run_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace trunk::sim {
namespace {

MonitorConfig config() {
  MonitorConfig c;
  c.t_end_s = 3.2;
  c.trunk_length_m = 1.0;
  c.trunk_joints = 2;
  c.upright_head_fraction = 0.8;
  c.upright_tolerance_rad = 5.0 * 3.14159265358979 / 180.0;
  c.divergence_energy_J = 1e5;
  c.total_mass_kg = 90.0;
  return c;
}

// A standing, horizontal-trunk observation: foot over [-0.25, 0.25], COM at 0.1.
StepObservation obs(double t, const double* torques) {
  StepObservation o;
  o.t_s = t;
  o.trunk_joint_torque_Nm = torques;
  o.heel_x_m = -0.25;
  o.toe_x_m = 0.25;
  o.com_x_m = 0.1;
  o.hip_x_m = 0.0;
  o.hip_y_m = 1.0;
  o.head_x_m = 1.0;
  o.head_y_m = 1.0;
  return o;
}

TEST(RunMonitor, FallAheadOfTheHeelIsForward) {
  RunMonitor m(config());
  const double tq[2] = {0, 0};
  StepObservation o = obs(0.5, tq);
  o.fall_point_touching = "head";
  o.fall_point_x_m = 0.9;
  m.observe_step(o);
  EXPECT_TRUE(m.failed());
  EXPECT_EQ(m.result().outcome, RunOutcome::FellForward);
  EXPECT_EQ(m.result().failure_detail, "head");
  EXPECT_DOUBLE_EQ(*m.result().t_failure_s, 0.5);
}

TEST(RunMonitor, FallBehindTheHeelIsBackwardAndFreezesTheResult) {
  RunMonitor m(config());
  const double tq[2] = {0, 0};
  StepObservation o = obs(1.0, tq);
  o.fall_point_touching = "joint1";
  o.fall_point_x_m = -0.6;
  m.observe_step(o);
  EXPECT_EQ(m.result().outcome, RunOutcome::FellBackward);
  StepObservation later = obs(1.1, tq);
  later.hip_torque_Nm = 5000.0;
  m.observe_step(later);
  m.finish(3.2, 1.0, 2.0, 0.0, -0.25, 0.25);
  EXPECT_EQ(m.result().outcome, RunOutcome::FellBackward);
  EXPECT_EQ(m.result().peak_hip_torque_Nm, 0.0);
}

TEST(RunMonitor, PitchLimitOffByDefaultAndDirectional) {
  const double tq[2] = {0, 0};
  {
    RunMonitor m(config());
    StepObservation o = obs(0.2, tq);
    o.lower_body_pitch_rad = -0.7;
    m.observe_step(o);
    EXPECT_FALSE(m.failed());
  }
  MonitorConfig c = config();
  c.lower_body_pitch_limit_rad = 20.0 * 3.14159265358979 / 180.0;
  {
    RunMonitor m(c);
    StepObservation o = obs(0.2, tq);
    o.lower_body_pitch_rad = -0.36;  // leaning forward (clockwise) beyond 20 deg
    m.observe_step(o);
    EXPECT_EQ(m.result().outcome, RunOutcome::FellForward);
    EXPECT_EQ(m.result().failure_detail, "pitch_limit");
  }
  {
    RunMonitor m(c);
    StepObservation o = obs(0.2, tq);
    o.lower_body_pitch_rad = 0.36;
    m.observe_step(o);
    EXPECT_EQ(m.result().outcome, RunOutcome::FellBackward);
  }
}

TEST(RunMonitor, DivergenceOnNonFiniteOrEnergy) {
  {
    RunMonitor m(config());
    m.observe_cycle(0.1, false, 10.0);
    EXPECT_EQ(m.result().outcome, RunOutcome::Diverged);
    EXPECT_EQ(m.result().failure_detail, "non_finite_state");
  }
  {
    RunMonitor m(config());
    m.observe_cycle(0.1, true, 2e5);
    EXPECT_EQ(m.result().outcome, RunOutcome::Diverged);
    EXPECT_EQ(m.result().failure_detail, "energy_bound");
  }
  {
    RunMonitor m(config());
    m.observe_cycle(0.1, true, 1e3);
    EXPECT_FALSE(m.failed());
  }
}

TEST(RunMonitor, FinishSuccessOrNotUpright) {
  {
    RunMonitor m(config());
    m.finish(3.2, 1.0, 1.85, 0.0, -0.25, 0.25);  // head 0.85 above hip, COM over the foot
    EXPECT_EQ(m.result().outcome, RunOutcome::Success);
    EXPECT_TRUE(m.result().success);
  }
  {
    RunMonitor m(config());
    m.finish(3.2, 1.0, 1.75, 0.0, -0.25, 0.25);  // head only 0.75 above
    EXPECT_EQ(m.result().outcome, RunOutcome::NotUpright);
  }
  {
    RunMonitor m(config());
    m.finish(3.2, 1.0, 2.0, 0.3, -0.25, 0.25);  // upright but COM ahead of the toe
    EXPECT_EQ(m.result().outcome, RunOutcome::NotUpright);
  }
}

// The upright height scales with the trunk: a head 0.45 m above the hip is upright for a 0.5 m trunk
// (threshold 0.8 * 0.5 = 0.40 m) but a head 1.5 m above it is not for a 2 m trunk (threshold 1.60 m).
TEST(RunMonitor, UprightHeightIsAFractionOfTheTrunkLength) {
  MonitorConfig short_trunk = config();
  short_trunk.trunk_length_m = 0.5;
  {
    RunMonitor m(short_trunk);
    m.finish(3.2, 1.0, 1.45, 0.0, -0.25, 0.25);
    EXPECT_EQ(m.result().outcome, RunOutcome::Success);
  }
  {
    RunMonitor m(short_trunk);
    m.finish(3.2, 1.0, 1.35, 0.0, -0.25, 0.25);  // 0.35 m < 0.40 m
    EXPECT_EQ(m.result().outcome, RunOutcome::NotUpright);
  }
  MonitorConfig long_trunk = config();
  long_trunk.trunk_length_m = 2.0;
  {
    RunMonitor m(long_trunk);
    m.finish(3.2, 1.0, 2.5, 0.0, -0.25, 0.25);  // 1.5 m < 1.6 m
    EXPECT_EQ(m.result().outcome, RunOutcome::NotUpright);
  }
  {
    RunMonitor m(long_trunk);
    m.finish(3.2, 1.0, 2.65, 0.0, -0.25, 0.25);  // 1.65 m >= 1.6 m
    EXPECT_EQ(m.result().outcome, RunOutcome::Success);
  }
}

// The foot is [heel, toe]: a COM behind the heel is as much off the foot as one ahead of the toe, at the
// end (not upright) and during the run (dynamic).
TEST(RunMonitor, ComBehindTheHeelIsNotOverTheFoot) {
  {
    RunMonitor m(config());
    m.finish(3.2, 1.0, 2.0, -0.26, -0.25, 0.25);
    EXPECT_EQ(m.result().outcome, RunOutcome::NotUpright);
  }
  {
    RunMonitor m(config());
    m.finish(3.2, 1.0, 2.0, -0.25, -0.25, 0.25);  // on the heel: over the foot
    EXPECT_EQ(m.result().outcome, RunOutcome::Success);
  }
  {
    const double tq[2] = {0, 0};
    RunMonitor m(config());
    StepObservation o = obs(0.3, tq);
    o.com_x_m = -0.3;
    m.observe_step(o);
    EXPECT_FALSE(m.result().is_static);
  }
}

TEST(RunMonitor, PeaksOnlyFromTheTransitionStart) {
  RunMonitor m(config());
  double tq[2] = {900.0, -900.0};
  StepObservation settle = obs(-0.5, tq);
  settle.hip_torque_Nm = -800.0;
  m.observe_step(settle);
  tq[0] = 10.0;
  tq[1] = -30.0;
  StepObservation a = obs(0.1, tq);
  a.hip_torque_Nm = 120.0;
  m.observe_step(a);
  double tq2[2] = {-20.0, 5.0};
  StepObservation b = obs(0.2, tq2);
  b.hip_torque_Nm = -150.0;
  m.observe_step(b);
  EXPECT_DOUBLE_EQ(m.result().peak_hip_torque_Nm, 150.0);
  EXPECT_DOUBLE_EQ(m.result().peak_hip_torque_t_s, 0.2);
  EXPECT_DOUBLE_EQ(m.result().peak_trunk_torque_Nm[0], 20.0);
  EXPECT_DOUBLE_EQ(m.result().peak_trunk_torque_t_s[0], 0.2);
  EXPECT_DOUBLE_EQ(m.result().peak_trunk_torque_Nm[1], 30.0);
  EXPECT_DOUBLE_EQ(m.result().peak_trunk_torque_t_s[1], 0.1);
}

TEST(RunMonitor, StaticUnlessTheComLeavesTheFootWhileTheSupportIsUnloaded) {
  const double tq[2] = {0, 0};
  {
    RunMonitor m(config());
    StepObservation o = obs(0.3, tq);
    o.com_x_m = 0.4;  // ahead of the toe, but the support carries load: still static
    o.support_loaded = true;
    m.observe_step(o);
    EXPECT_TRUE(m.result().is_static);
    o.support_loaded = false;
    m.observe_step(o);
    EXPECT_FALSE(m.result().is_static);
  }
}

TEST(RunMonitor, UprightTimeIsTheFirstWithinTolerance) {
  RunMonitor m(config());
  const double tq[2] = {0, 0};
  StepObservation o = obs(0.4, tq);
  o.head_x_m = std::tan(6.0 * 3.14159265358979 / 180.0);  // 6 deg from vertical
  o.head_y_m = 2.0;
  m.observe_step(o);
  EXPECT_FALSE(m.result().t_upright_s.has_value());
  o.t_s = 0.5;
  o.head_x_m = -std::tan(4.0 * 3.14159265358979 / 180.0);
  m.observe_step(o);
  ASSERT_TRUE(m.result().t_upright_s.has_value());
  EXPECT_DOUBLE_EQ(*m.result().t_upright_s, 0.5);
  o.t_s = 0.6;
  o.head_x_m = 0.0;
  m.observe_step(o);
  EXPECT_DOUBLE_EQ(*m.result().t_upright_s, 0.5);
}

TEST(RunMonitor, OutcomeNames) {
  EXPECT_STREQ(outcome_name(RunOutcome::Success), "success");
  EXPECT_STREQ(outcome_name(RunOutcome::FellForward), "fell_forward");
  EXPECT_STREQ(outcome_name(RunOutcome::FellBackward), "fell_backward");
  EXPECT_STREQ(outcome_name(RunOutcome::NotUpright), "not_upright");
  EXPECT_STREQ(outcome_name(RunOutcome::Diverged), "diverged");
}

}  // namespace
}  // namespace trunk::sim
