#include "app/fault_reaction.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace trunk::fw {
namespace {

constexpr float kThetaMax = 1.5707963f;
constexpr int64_t kPeriod_us = 1000;

TEST(FaultReaction, HipLoopIntactFaultInIdleHoldsFourLegs) {
  FaultReaction r;
  r.begin(FaultPhase::Idle, 0, 0.01f, kThetaMax);
  const FaultReaction::Outputs out = r.step(kFaultWinchFbTimeout, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::HoldFourLegs);
  EXPECT_TRUE(out.hip_controlled);
  EXPECT_FALSE(out.quick_stop);
  EXPECT_EQ(out.theta_d_rad, 0.0f);
}

TEST(FaultReaction, HipLoopIntactFaultUprightHoldsThetaMax) {
  FaultReaction r;
  r.begin(FaultPhase::Upright, 2'000'000, 1.57f, kThetaMax);
  const FaultReaction::Outputs out = r.step(kFaultTensionTracking, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::HoldUpright);
  EXPECT_TRUE(out.hip_controlled);
  EXPECT_EQ(out.theta_d_rad, kThetaMax);
}

TEST(FaultReaction, SwingFaultReturnsToFourLegsAtBoundedSpeedWithTheTorqueLimit) {
  FaultReaction::Config c;
  c.return_move = HipMoveTrajectory::Config{1.0f, 0.5f};
  c.return_torque_limit_Nm = 700.0f;
  FaultReaction r(c);
  r.begin(FaultPhase::Swing, 50'000, 0.8f, kThetaMax);
  // T = π·0.8/(2·1.0) = 1.2566 s: θd starts at the measured 0.8 rad and reaches 0 at T.
  FaultReaction::Outputs out = r.step(kFaultPostureTimeout, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::ReturnToFourLegs);
  EXPECT_FLOAT_EQ(out.theta_d_rad, 0.8f);
  EXPECT_EQ(out.torque_limit_Nm, 700.0f);
  float previous = out.theta_d_rad;
  int cycles = 1;
  while (out.theta_d_rad > 0.0f && cycles < 5000) {
    out = r.step(kFaultPostureTimeout, kPeriod_us);
    EXPECT_LE(out.theta_d_rad, previous);  // monotonic, never back up
    EXPECT_LE(previous - out.theta_d_rad, 1.0f * 1e-3f + 1e-6f);  // ≤ peak speed × period
    previous = out.theta_d_rad;
    ++cycles;
  }
  EXPECT_NEAR(cycles * 1e-3, 3.14159265 * 0.8 / 2.0, 2e-3);
}

TEST(FaultReaction, AfterSwingFaultFinishesOnTheRunsClock) {
  FaultReaction r;  // after_swing = Finish by default
  r.begin(FaultPhase::AfterSwing, 400'000, 1.5f, kThetaMax);
  FaultReaction::Outputs out = r.step(kFaultWinch, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::Finish);
  EXPECT_TRUE(out.finish_clock);
  EXPECT_EQ(out.finish_t_us, 401'000);  // one period after the last cycle before the fault
  out = r.step(kFaultWinch, kPeriod_us);
  EXPECT_EQ(out.finish_t_us, 402'000);
}

TEST(FaultReaction, SwingPolicyFinishIsAChoice) {
  FaultReaction::Config c;
  c.swing = FaultReaction::Policy::Finish;
  FaultReaction r(c);
  r.begin(FaultPhase::Swing, 30'000, 0.2f, kThetaMax);
  EXPECT_EQ(r.step(kFaultHostAbort, kPeriod_us).kind, FaultReactionKind::Finish);
}

TEST(FaultReaction, EveryHipLoopFaultIsTheDrivesQuickStop) {
  for (FaultFlags f : {kFaultSyncTimeout, kFaultHipFbTimeout, kFaultHipDrive, kFaultHipImplausible, kFaultHipStuck,
                       kFaultHipTorqueTracking, kFaultSensorNonFinite, kFaultCommandLink, kFaultConfigInvalid}) {
    FaultReaction r;
    r.begin(FaultPhase::Upright, 0, 1.5f, kThetaMax);
    const FaultReaction::Outputs out = r.step(f, kPeriod_us);
    EXPECT_EQ(out.kind, FaultReactionKind::DriveQuickStop) << f;
    EXPECT_TRUE(out.quick_stop);
    EXPECT_FALSE(out.hip_controlled);
  }
  for (FaultFlags f : {kFaultWinchFbTimeout, kFaultPostureTimeout, kFaultWinch, kFaultHostAbort, kFaultTensionTracking}) {
    EXPECT_FALSE(hip_loop_lost(f)) << f;
  }
}

TEST(FaultReaction, EscalatesToTheQuickStopAndNeverBack) {
  FaultReaction r;
  r.begin(FaultPhase::Upright, 0, 1.5f, kThetaMax);
  EXPECT_EQ(r.step(kFaultWinchFbTimeout, kPeriod_us).kind, FaultReactionKind::HoldUpright);
  EXPECT_EQ(r.step(kFaultWinchFbTimeout | kFaultHipFbTimeout, kPeriod_us).kind, FaultReactionKind::DriveQuickStop);
  // Flags are latched, so they never disappear; even if asked with fewer, the reaction stays.
  EXPECT_EQ(r.step(kFaultWinchFbTimeout, kPeriod_us).kind, FaultReactionKind::DriveQuickStop);
}

TEST(FaultReaction, LegacyConfigurationDropsTheHip) {
  FaultReaction::Config c;
  c.graded = false;
  FaultReaction r(c);
  r.begin(FaultPhase::Upright, 0, 1.5f, kThetaMax);
  const FaultReaction::Outputs out = r.step(kFaultWinchFbTimeout, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::ZeroTorque);
  EXPECT_FALSE(out.hip_controlled);
  EXPECT_FALSE(out.quick_stop);
}

TEST(FaultReaction, NoUsableAngleHoldsInsteadOfPlanning) {
  FaultReaction r;
  r.begin(FaultPhase::Swing, 10'000, std::nanf(""), kThetaMax);
  const FaultReaction::Outputs out = r.step(kFaultPostureTimeout, kPeriod_us);
  EXPECT_EQ(out.kind, FaultReactionKind::HoldFourLegs);
  EXPECT_EQ(out.theta_d_rad, 0.0f);
}

TEST(FaultReaction, ConfigNeedsAPositiveTorqueLimitAndAValidMove) {
  FaultReaction::Config c;
  EXPECT_TRUE(FaultReaction::config_valid(c));
  c.return_torque_limit_Nm = 0.0f;
  EXPECT_FALSE(FaultReaction::config_valid(c));
  c = FaultReaction::Config{};
  c.return_move.peak_speed_rad_s = std::nanf("");
  EXPECT_FALSE(FaultReaction::config_valid(c));
}

TEST(FaultReaction, AHipThatNoLongerFollowsHandsOverToTheQuickStopAfterTheConfiguredCycles) {
  FaultReaction::Config c;
  c.divergence_rad = 0.3f;
  c.divergence_cycles = 50;
  FaultReaction r(c);
  r.begin(FaultPhase::Upright, 2'000'000, kThetaMax, kThetaMax);
  // 49 cycles beyond 0.3 rad, one within (the count restarts), then 49 more: still holding.
  for (int k = 0; k < 49; ++k) ASSERT_EQ(r.step(kFaultTensionTracking, kPeriod_us, 0.31f).kind, FaultReactionKind::HoldUpright);
  ASSERT_EQ(r.step(kFaultTensionTracking, kPeriod_us, -0.29f).kind, FaultReactionKind::HoldUpright);
  // An unusable reading is no evidence either way: it restarts the count too.
  for (int k = 0; k < 49; ++k) ASSERT_EQ(r.step(kFaultTensionTracking, kPeriod_us, -0.31f).kind, FaultReactionKind::HoldUpright);
  ASSERT_EQ(r.step(kFaultTensionTracking, kPeriod_us, FaultReaction::kNoReading).kind, FaultReactionKind::HoldUpright);
  for (int k = 0; k < 49; ++k) ASSERT_EQ(r.step(kFaultTensionTracking, kPeriod_us, 0.5f).kind, FaultReactionKind::HoldUpright);
  // The 50th in a row: the drive's quick stop, for good (the error back to 0 does not undo it).
  FaultReaction::Outputs out = r.step(kFaultTensionTracking, kPeriod_us, 0.5f);
  EXPECT_EQ(out.kind, FaultReactionKind::DriveQuickStop);
  EXPECT_TRUE(out.quick_stop);
  EXPECT_FALSE(out.hip_controlled);
  out = r.step(kFaultTensionTracking, kPeriod_us, 0.0f);
  EXPECT_EQ(out.kind, FaultReactionKind::DriveQuickStop);
  // divergence_cycles = 0 turns it off.
  c.divergence_cycles = 0;
  FaultReaction never(c);
  never.begin(FaultPhase::Idle, 0, 0.0f, kThetaMax);
  for (int k = 0; k < 500; ++k) ASSERT_EQ(never.step(kFaultWinchFbTimeout, kPeriod_us, 1.0f).kind, FaultReactionKind::HoldFourLegs);
  c.divergence_rad = 0.0f;
  EXPECT_FALSE(FaultReaction::config_valid(c));
}

}  // namespace
}  // namespace trunk::fw
