#include "twin.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "reference_controller.hpp"

namespace trunk::sim {
namespace {

TwinConfig config(const char* model = "A", double ts = 0.3) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset(model);
  c.ts_s = ts;
  return c;
}

const ContactPointState& point(const GroundTruth& gt, const std::string& name) {
  for (const auto& p : gt.contacts) {
    if (p.name == name) return p;
  }
  throw std::runtime_error("no contact point " + name);
}

// Independent planar forward kinematics (model.md geometry) for the checks below.
struct Fk {
  double hip_x, hip_y, head_x, head_y;
  std::vector<double> joint_x, joint_y;
};
Fk forward_kinematics(const JointState& s, const TrunkSpec& trunk, double leg) {
  Fk f;
  f.hip_x = s.ankle_x_m - leg * std::sin(s.lower_body_pitch_rad);
  f.hip_y = s.ankle_y_m + leg * std::cos(s.lower_body_pitch_rad);
  double a = s.lower_body_pitch_rad + s.hip_angle_rad, x = f.hip_x, y = f.hip_y;
  for (size_t k = 0; k < trunk.link_count(); ++k) {
    if (k > 0) a += s.trunk_joint_angle_rad[k - 1];
    x += trunk.link_length_m[k] * std::cos(a);
    y += trunk.link_length_m[k] * std::sin(a);
    f.joint_x.push_back(x);
    f.joint_y.push_back(y);
  }
  f.head_x = x;
  f.head_y = y;
  return f;
}

TEST(Twin, DegreesOfFreedom) {
  for (const char* m : {"A", "B", "C"}) EXPECT_EQ(Twin(config(m)).degrees_of_freedom(), 7) << m;
  EXPECT_EQ(Twin(config("rigid")).degrees_of_freedom(), 4);
  TwinConfig c = config();
  c.robot.trunk = TrunkSpec::from_ratios("six", {1, 1, 1, 1, 1, 1});
  EXPECT_EQ(Twin(c).degrees_of_freedom(), 3 + 6);
}

TEST(Twin, InitialFourLeggedPosture) {
  const Twin twin(config("A"));
  const GroundTruth gt = twin.ground_truth();
  EXPECT_DOUBLE_EQ(gt.t_s, -1.0);
  EXPECT_EQ(gt.joints.hip_angle_rad, 0.0);
  EXPECT_EQ(gt.joints.lower_body_pitch_rad, 0.0);
  // Foot on the ground, support on the ground 0.5 m ahead of the toe, trunk horizontal at hip height.
  EXPECT_NEAR(point(gt, "heel").x_m, -0.25, 1e-12);
  EXPECT_NEAR(point(gt, "toe").x_m, 0.25, 1e-12);
  for (const char* p : {"heel", "toe", "hand", "ground_support"}) {
    EXPECT_NEAR(point(gt, p).y_m, 0.0, 1e-12) << p;
    EXPECT_NEAR(point(gt, p).vx_m_s, 0.0, 1e-15) << p;
    EXPECT_FALSE(point(gt, p).in_contact) << p;  // exactly on the ground: no force yet
  }
  EXPECT_NEAR(point(gt, "hand").x_m, 0.75, 1e-12);
  EXPECT_NEAR(point(gt, "ground_support").x_m, 0.75, 1e-12);
  EXPECT_EQ(point(gt, "hand").body, 3);  // model A: link 3 (the 0.75 m point is joint 3)
  EXPECT_NEAR(gt.hip_x_m, 0.0, 1e-12);
  EXPECT_NEAR(gt.hip_y_m, 1.0, 1e-12);
  EXPECT_NEAR(gt.head_x_m, 1.0, 1e-12);
  EXPECT_NEAR(gt.head_y_m, 1.0, 1e-12);
  EXPECT_NEAR(gt.com_x_m, 25.0 / 90.0, 1e-12);  // model.md: about 0.28 m ahead of the ankle
  EXPECT_NEAR(gt.com_y_m, (45.0 * 4.0 / 9.0 + 45.0) / 90.0, 1e-12);
  for (double p : twin.sensors().link_pitch_rad) EXPECT_EQ(p, 0.0);
  EXPECT_TRUE(twin.support_active());
  EXPECT_DOUBLE_EQ(gt.tension_N, 2000.0);
  EXPECT_DOUBLE_EQ(gt.stiffness_Nm_rad, 5000.0);
}

TEST(Twin, SupportPointsOfEveryReading) {
  auto names = [](SupportMode m, const char* model) {
    TwinConfig c = config(model);
    c.support = m;
    std::string s;
    for (const auto& p : Twin(c).ground_truth().contacts) s += p.name + " ";
    return s;
  };
  EXPECT_EQ(names(SupportMode::ArmGround, "A"), "heel toe hand ground_support hip joint1 joint2 joint3 head ");
  EXPECT_EQ(names(SupportMode::Arm, "A"), "heel toe hand hip joint1 joint2 joint3 head ");
  EXPECT_EQ(names(SupportMode::Ground, "A"), "heel toe ground_support hip joint1 joint2 joint3 head ");
  EXPECT_EQ(names(SupportMode::Trunk, "A"), "heel toe trunk_support hip joint1 joint2 joint3 head ");
  EXPECT_EQ(names(SupportMode::Both, "A"), "heel toe ground_support trunk_support hip joint1 joint2 joint3 head ");
  EXPECT_EQ(names(SupportMode::None, "rigid"), "heel toe hip head ");
  // The trunk support sits at the trunk's initial height under its 0.75 m point.
  TwinConfig c = config("C");
  c.support = SupportMode::Trunk;
  const GroundTruth gt = Twin(c).ground_truth();
  EXPECT_NEAR(point(gt, "trunk_support").x_m, 0.75, 1e-12);
  EXPECT_NEAR(point(gt, "trunk_support").y_m, 1.0, 1e-12);
  EXPECT_NEAR(point(gt, "trunk_support").surface_y_m, 1.0, 1e-12);
  EXPECT_EQ(point(gt, "trunk_support").body, 4);
}

TEST(Twin, KinematicsMatchAnIndependentForwardKinematics) {
  TwinConfig c = config("B");
  Twin twin(c);
  JointState s = twin.joint_state();
  s.ankle_x_m = 0.13;
  s.ankle_y_m = 0.02;
  s.lower_body_pitch_rad = -0.31;
  s.hip_angle_rad = 1.1;
  s.trunk_joint_angle_rad = {0.2, -0.45, 0.7};
  s.ankle_vx_m_s = 0.3;
  s.ankle_vy_m_s = -0.2;
  s.lower_body_pitch_rate_rad_s = 0.7;
  s.hip_velocity_rad_s = -1.3;
  s.trunk_joint_velocity_rad_s = {0.4, 2.0, -0.9};
  twin.set_joint_state(s);
  const JointState back = twin.joint_state();
  EXPECT_NEAR(back.ankle_x_m, s.ankle_x_m, 1e-14);
  EXPECT_NEAR(back.ankle_y_m, s.ankle_y_m, 1e-14);
  EXPECT_NEAR(back.lower_body_pitch_rad, s.lower_body_pitch_rad, 1e-15);
  EXPECT_NEAR(back.ankle_vx_m_s, s.ankle_vx_m_s, 1e-14);
  EXPECT_NEAR(back.ankle_vy_m_s, s.ankle_vy_m_s, 1e-14);
  EXPECT_NEAR(back.lower_body_pitch_rate_rad_s, s.lower_body_pitch_rate_rad_s, 1e-15);
  EXPECT_EQ(back.hip_angle_rad, s.hip_angle_rad);
  EXPECT_EQ(back.trunk_joint_velocity_rad_s, s.trunk_joint_velocity_rad_s);

  const GroundTruth gt = twin.ground_truth();
  const Fk f = forward_kinematics(s, c.robot.trunk, 1.0);
  EXPECT_NEAR(gt.hip_x_m, f.hip_x, 1e-12);
  EXPECT_NEAR(gt.hip_y_m, f.hip_y, 1e-12);
  EXPECT_NEAR(gt.head_x_m, f.head_x, 1e-12);
  EXPECT_NEAR(gt.head_y_m, f.head_y, 1e-12);
  EXPECT_NEAR(point(gt, "joint2").x_m, f.joint_x[1], 1e-12);
  EXPECT_NEAR(point(gt, "joint2").y_m, f.joint_y[1], 1e-12);
  EXPECT_NEAR(point(gt, "toe").x_m, s.ankle_x_m + 0.25 * std::cos(s.lower_body_pitch_rad), 1e-12);
  EXPECT_NEAR(point(gt, "toe").y_m, s.ankle_y_m + 0.25 * std::sin(s.lower_body_pitch_rad), 1e-12);
  // Link pitch sensors: sums of angles, wrapped.
  const double a1 = s.lower_body_pitch_rad + s.hip_angle_rad;
  EXPECT_NEAR(twin.sensors().link_pitch_rad[0], a1, 1e-15);
  EXPECT_NEAR(twin.sensors().link_pitch_rad[3], a1 + 0.2 - 0.45 + 0.7, 1e-15);
  EXPECT_DOUBLE_EQ(twin.sensors().hip_velocity_rad_s, -1.3);

  // Point velocities by central finite differences of the independent kinematics.
  const double h = 1e-6;
  JointState sp = s, sm = s;
  auto advance = [&](JointState& j, double sign) {
    j.ankle_x_m += sign * h * s.ankle_vx_m_s;
    j.ankle_y_m += sign * h * s.ankle_vy_m_s;
    j.lower_body_pitch_rad += sign * h * s.lower_body_pitch_rate_rad_s;
    j.hip_angle_rad += sign * h * s.hip_velocity_rad_s;
    for (size_t i = 0; i < 3; ++i) j.trunk_joint_angle_rad[i] += sign * h * s.trunk_joint_velocity_rad_s[i];
  };
  advance(sp, +1);
  advance(sm, -1);
  const Fk fp = forward_kinematics(sp, c.robot.trunk, 1.0), fm = forward_kinematics(sm, c.robot.trunk, 1.0);
  EXPECT_NEAR(point(gt, "head").vx_m_s, (fp.head_x - fm.head_x) / (2 * h), 1e-7);
  EXPECT_NEAR(point(gt, "head").vy_m_s, (fp.head_y - fm.head_y) / (2 * h), 1e-7);
  EXPECT_NEAR(point(gt, "joint1").vx_m_s, (fp.joint_x[0] - fm.joint_x[0]) / (2 * h), 1e-7);
  EXPECT_NEAR(point(gt, "hip").vy_m_s, (fp.hip_y - fm.hip_y) / (2 * h), 1e-7);
}

TEST(Twin, VelocitiesAreConsistentWithBulletsIntegration) {
  // Free flight, zero gravity, one step of 1/64 ms: positions move by about velocity * dt.
  TwinConfig c = config("A");
  c.settle_s = 0.0;
  c.contacts_enabled = false;
  c.support = SupportMode::None;
  c.gravity_m_s2 = 0.0;
  c.trunk_damping_Nms_rad = 0.0;
  c.control_period_s = 1e-3 / 64.0;
  c.dt_s = c.control_period_s;
  c.dt_support_s = c.control_period_s;
  Twin twin(c);
  JointState s = twin.joint_state();
  s.ankle_vx_m_s = 0.4;
  s.ankle_vy_m_s = -0.3;
  s.lower_body_pitch_rate_rad_s = 0.9;
  s.hip_velocity_rad_s = 1.5;
  twin.set_joint_state(s);
  const JointState a = twin.joint_state();
  CycleInputs in;
  in.tension_command_N = 2000.0;
  twin.step_cycle(in);
  const JointState b = twin.joint_state();
  const double dt = c.control_period_s;
  EXPECT_NEAR((b.ankle_x_m - a.ankle_x_m) / dt, 0.5 * (a.ankle_vx_m_s + b.ankle_vx_m_s), 1e-3);
  EXPECT_NEAR((b.ankle_y_m - a.ankle_y_m) / dt, 0.5 * (a.ankle_vy_m_s + b.ankle_vy_m_s), 1e-3);
  EXPECT_NEAR((b.lower_body_pitch_rad - a.lower_body_pitch_rad) / dt, b.lower_body_pitch_rate_rad_s, 1e-9);
  EXPECT_NEAR((b.hip_angle_rad - a.hip_angle_rad) / dt, b.hip_velocity_rad_s, 1e-9);
}

TEST(Twin, HipTorqueLiftsTheTrunkAndPitchesTheLowerBodyForward) {
  // Free flight, zero gravity, at rest: a positive hip torque accelerates the trunk counter-clockwise
  // (up) and, by reaction, the lower body clockwise (forward, negative pitch).
  TwinConfig c = config("rigid");
  c.settle_s = 0.0;
  c.contacts_enabled = false;
  c.support = SupportMode::None;
  c.gravity_m_s2 = 0.0;
  Twin twin(c);
  CycleInputs in;
  in.hip_torque_Nm = 100.0;
  twin.step_cycle(in);
  const JointState s = twin.joint_state();
  EXPECT_GT(s.hip_velocity_rad_s, 0.0);
  EXPECT_LT(s.lower_body_pitch_rate_rad_s, 0.0);
  EXPECT_GT(twin.sensors().link_pitch_rad[0], 0.0);
  EXPECT_DOUBLE_EQ(twin.sensors().hip_torque_Nm, 100.0);
}

TEST(Twin, RejectsNonFiniteCommandsAndBadConfigs) {
  Twin twin(config());
  EXPECT_THROW(twin.step_cycle({std::numeric_limits<double>::quiet_NaN(), 0.0}), std::invalid_argument);
  EXPECT_THROW(twin.step_cycle({0.0, std::numeric_limits<double>::infinity()}), std::invalid_argument);
  EXPECT_EQ(twin.cycle(), 0);
  TwinConfig c = config();
  c.dt_s = -1.0;
  EXPECT_THROW(Twin{c}, std::invalid_argument);
  c = config();
  c.robot.trunk.link_length_m[1] = 0.0;
  EXPECT_THROW(Twin{c}, std::invalid_argument);
  c = config();
  c.support = SupportMode::Trunk;
  c.support_ahead_of_toe_m = 2.0;  // beyond the tip
  EXPECT_THROW(Twin{c}, std::invalid_argument);
  JointState wrong;
  EXPECT_THROW(twin.set_joint_state(wrong), std::invalid_argument);
}

TEST(Twin, TensionFollowsTheCommandIdeallyOrWithAFirstOrderLag) {
  {
    Twin twin(config());
    twin.step_cycle({0.0, 500.0});
    EXPECT_DOUBLE_EQ(twin.sensors().tension_N, 500.0);
    EXPECT_DOUBLE_EQ(twin.ground_truth().stiffness_Nm_rad, 100.0 + 4900.0 * 0.25);
  }
  {
    TwinConfig c = config();
    c.tension_tau_s = 0.05;
    Twin twin(c);
    // T(t) = cmd + (T0 - cmd) exp(-t / tau) for a held command, exact per step.
    twin.step_cycle({0.0, 500.0});
    EXPECT_NEAR(twin.sensors().tension_N, 500.0 + 1500.0 * std::exp(-1e-3 / 0.05), 1e-9);
    for (int i = 0; i < 99; ++i) twin.step_cycle({0.0, 500.0});
    EXPECT_NEAR(twin.sensors().tension_N, 500.0 + 1500.0 * std::exp(-0.1 / 0.05), 1e-9);
  }
  {
    Twin twin(config());
    twin.step_cycle({0.0, 7000.0});  // beyond the winch range: saturated, reported
    EXPECT_DOUBLE_EQ(twin.sensors().tension_N, kTensionMax_N);
    EXPECT_TRUE(twin.ground_truth().tension_command_saturated);
    twin.step_cycle({0.0, -10.0});
    EXPECT_DOUBLE_EQ(twin.sensors().tension_N, 0.0);
    twin.step_cycle({0.0, 10.0});
    EXPECT_FALSE(twin.ground_truth().tension_command_saturated);
  }
}

TEST(Twin, SupportRemovedAtTsAndTheStepCoarsensAfterwards) {
  TwinConfig c = config("A", 0.05);
  c.settle_s = 0.01;
  c.dt_support_s = 0.125e-3;  // finer than dt_s (the default makes them equal)
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = c.ts_s;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < c.ts_s - 1e-9) {
    EXPECT_TRUE(twin.support_active()) << twin.time_s();
    twin.step_cycle(controller.step(twin.sensors()));
  }
  EXPECT_TRUE(twin.support_active());  // at t = Ts exactly: removed in the next step
  const int64_t steps_at_ts = twin.physics_steps();
  EXPECT_EQ(steps_at_ts, (10 + 50) * c.substeps_support());
  twin.step_cycle(controller.step(twin.sensors()));
  EXPECT_FALSE(twin.support_active());
  EXPECT_EQ(twin.physics_steps() - steps_at_ts, c.substeps_support());  // that cycle began with the support
  twin.step_cycle(controller.step(twin.sensors()));
  EXPECT_EQ(twin.physics_steps() - steps_at_ts, c.substeps_support() + c.substeps());
  for (const auto& p : twin.ground_truth().contacts) {
    if (p.name == "hand" || p.name == "ground_support") {
      EXPECT_FALSE(p.active);
    }
  }
}

TEST(Twin, RunEndsAtTheEndTimeWithAClassifiedOutcome) {
  TwinConfig c = config("A", 0.3);
  c.hold_s = 0.5;
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = 200.0;
  Twin twin(c);
  const RunResult r = testing::run_reference_transition(twin, ctl);
  EXPECT_TRUE(twin.finished());
  EXPECT_NE(r.outcome, RunOutcome::Running);
  if (!twin.monitor().failed()) {
    EXPECT_DOUBLE_EQ(r.t_end_s, 8 * 0.3 + 0.5);
    EXPECT_EQ(r.cycles, 1000 + 2900);
  }
  EXPECT_EQ(r.total_mass_kg, 90.0);
  EXPECT_EQ(r.peak_trunk_torque_Nm.size(), 3u);
  EXPECT_GT(r.peak_hip_torque_Nm, 0.0);
  EXPECT_EQ(r.trajectory_sha256.size(), 64u);
}

TEST(Twin, FallEndsTheRunEarlyAtTheEndOfTheCycle) {
  // No support: the COM is ahead of the toe, so the robot tips forward onto its trunk (model.md).
  TwinConfig c = config("rigid", 1.0);
  c.support = SupportMode::None;
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  const RunResult r = testing::run_reference_transition(twin, ctl);
  EXPECT_EQ(r.outcome, RunOutcome::FellForward);
  ASSERT_TRUE(r.t_failure_s.has_value());
  EXPECT_LT(*r.t_failure_s, 0.0);  // already while settling
  EXPECT_LE(r.t_end_s - *r.t_failure_s, c.control_period_s + 1e-12);
  EXPECT_TRUE(twin.finished());
}

TEST(Twin, EarlySuccessNeverChangesTheOutcomeOrItsTimes) {
  // TwinConfig::decide_success_s: over a set of points, ending a success once upright and at rest for 1 s
  // gives the outcome and every time field and peak of the run simulated to t_end; and it does end some
  // successes early (after Ts, the hold and t_upright).
  int decided = 0, successes = 0;
  for (const char* model : {"A", "B", "C", "rigid"}) {
    for (double k_low : {200.0, 1000.0, 2000.0}) {
      if (std::string(model) == "rigid" && k_low != 1000.0) continue;
      for (double ts : {0.3, 2.0, 3.0}) {
        TwinConfig full = config(model, ts);
        TwinConfig early = full;
        early.decide_success_s = 1.0;
        testing::ReferenceControllerConfig ctl;
        ctl.k_low_Nm_rad = k_low;
        const RunResult a = testing::run_reference_transition(full, ctl);
        const RunResult b = testing::run_reference_transition(early, ctl);
        SCOPED_TRACE(std::string(model) + " K_low " + std::to_string(k_low) + " Ts " + std::to_string(ts));
        EXPECT_EQ(a.outcome, b.outcome);
        EXPECT_EQ(a.t_failure_s, b.t_failure_s);
        EXPECT_EQ(a.t_upright_s, b.t_upright_s);
        EXPECT_EQ(a.peak_hip_torque_Nm, b.peak_hip_torque_Nm);
        EXPECT_EQ(a.peak_hip_torque_t_s, b.peak_hip_torque_t_s);
        EXPECT_EQ(a.peak_trunk_torque_Nm, b.peak_trunk_torque_Nm);
        EXPECT_EQ(a.peak_trunk_torque_t_s, b.peak_trunk_torque_t_s);
        EXPECT_EQ(a.is_static, b.is_static);
        EXPECT_LE(b.t_end_s, a.t_end_s);
        if (a.outcome != RunOutcome::Success) {
          EXPECT_EQ(a.t_end_s, b.t_end_s);
          EXPECT_EQ(a.trajectory_sha256, b.trajectory_sha256);
          continue;
        }
        ++successes;
        if (b.t_end_s < a.t_end_s) {
          ++decided;
          EXPECT_GE(b.t_end_s, ts + early.decide_success_s - 1e-9);
          ASSERT_TRUE(b.t_upright_s.has_value());
          EXPECT_GE(b.t_end_s, *b.t_upright_s + early.decide_success_s - 1e-9);
        }
      }
    }
  }
  EXPECT_GE(successes, 3);
  EXPECT_GT(decided, successes / 2);
}

TEST(Twin, EarlySuccessSurvivesASnapshot) {
  TwinConfig c = config("A", 3.0);
  c.decide_success_s = 1.0;
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = 1000.0;
  ctl.ts_s = 3.0;
  const testing::ReferenceController controller(ctl);
  Twin twin(c);
  while (!twin.finished()) twin.step_cycle(controller.step(twin.sensors()));
  ASSERT_EQ(twin.result().outcome, RunOutcome::Success);
  ASSERT_LT(twin.result().t_end_s, c.t_end_s());
  Twin copy(c);
  copy.restore_state(twin.save_state());
  EXPECT_TRUE(copy.finished());
  EXPECT_EQ(copy.result().t_end_s, twin.result().t_end_s);
}

// ---- determinism, hashing, cloning --------------------------------------------------------------

std::string run_hash(const TwinConfig& c, double k_low) {
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = k_low;
  return testing::run_reference_transition(c, ctl).trajectory_sha256;
}

TEST(Twin, SameParametersSameHashDifferentParametersDifferentHash) {
  TwinConfig c = config("A", 0.2);
  c.hold_s = 0.3;
  const std::string h1 = run_hash(c, 300.0);
  EXPECT_EQ(h1, run_hash(c, 300.0));
  EXPECT_NE(h1, run_hash(c, 400.0));
  TwinConfig d = c;
  d.trunk_damping_Nms_rad = 10.0 + 1e-9;
  EXPECT_NE(h1, run_hash(d, 300.0));
  TwinConfig e = c;
  e.contact.friction_law = FrictionLaw::Regularised;
  EXPECT_NE(h1, run_hash(e, 300.0));
}

TEST(Twin, HashCoversTheInitialStateAndEveryCycle) {
  TwinConfig c = config("rigid");
  Twin a(c), b(c);
  EXPECT_EQ(a.trajectory_sha256(), b.trajectory_sha256());
  // The initial sample alone: t, ankle x, y, pitch, hip, rates (4), tension, hip torque = 11 doubles.
  std::vector<double> v = {-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2000.0, 0.0};
  TrajectoryHasher h;
  h.add_sample(v);
  EXPECT_EQ(a.trajectory_sha256(), h.hex_digest());
  a.step_cycle({1.0, 2000.0});
  b.step_cycle({1.0 + 1e-12, 2000.0});
  EXPECT_NE(a.trajectory_sha256(), b.trajectory_sha256());
}

TEST(Twin, CopyOfASettledTwinContinuesBitIdentically) {
  TwinConfig c = config("A", 0.25);
  c.hold_s = 0.5;
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = 600.0;
  ctl.ts_s = c.ts_s;
  const testing::ReferenceController controller(ctl);

  // Fresh: settle and run in one go.
  const RunResult fresh = testing::run_reference_transition(c, ctl);

  // Settle once, then copy (copy constructor) and run the copy; and restore the saved state into a
  // freshly built twin and run that.
  Twin settled(c);
  while (settled.time_s() < 0.0) settled.step_cycle(controller.step(settled.sensors()));
  Twin copy = settled;
  const RunResult from_copy = testing::run_reference_transition(copy, ctl);
  Twin rebuilt(c);
  rebuilt.restore_state(settled.save_state());
  const RunResult from_state = testing::run_reference_transition(rebuilt, ctl);
  Twin assigned(config("rigid"));
  assigned = settled;
  const RunResult from_assignment = testing::run_reference_transition(assigned, ctl);
  const RunResult original = testing::run_reference_transition(settled, ctl);

  for (const RunResult* r : {&from_copy, &from_state, &from_assignment, &original}) {
    EXPECT_EQ(r->trajectory_sha256, fresh.trajectory_sha256);
    EXPECT_EQ(r->outcome, fresh.outcome);
    EXPECT_EQ(r->peak_hip_torque_Nm, fresh.peak_hip_torque_Nm);
    EXPECT_EQ(r->peak_trunk_torque_Nm, fresh.peak_trunk_torque_Nm);
    EXPECT_EQ(r->settled_vertical_force_N, fresh.settled_vertical_force_N);
    EXPECT_EQ(r->physics_steps, fresh.physics_steps);
  }
}

TEST(Twin, RestoreRejectsAStateOfAnotherShape) {
  Twin a(config("A")), r(config("rigid"));
  EXPECT_THROW(r.restore_state(a.save_state()), std::invalid_argument);
}

}  // namespace
}  // namespace trunk::sim

namespace trunk::sim {
namespace {

// A state gone non-finite is the outcome `diverged`, whichever way the trunk damping is stepped: the
// implicit solve (contacts, damping) does not try to factorise a NaN posture (it threw).
TEST(Twin, ANonFiniteStateEndsTheRunAsDivergedWithEitherDamping) {
  for (bool implicit_damping : {false, true}) {
    TwinConfig c = config();
    c.implicit_trunk_damping = implicit_damping;
    Twin twin(c);
    const CycleInputs hold{0.0, twin.sensors().tension_N};
    twin.step_cycle(hold);
    JointState js = twin.joint_state();
    js.trunk_joint_angle_rad[0] = std::numeric_limits<double>::quiet_NaN();
    twin.set_joint_state(js);
    EXPECT_NO_THROW(twin.step_cycle(hold)) << trunk_damping_name(implicit_damping);
    EXPECT_TRUE(twin.finished());
    EXPECT_EQ(twin.result().outcome, RunOutcome::Diverged) << outcome_name(twin.result().outcome);
  }
}

}  // namespace
}  // namespace trunk::sim
