// FaultMonitor: each plausibility check fires on its fault, after its persistence, and not on a
// physically consistent reading.
#include "app/fault_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace trunk::fw {
namespace {

constexpr float kDt_s = 0.001f;

// A hip moving at constant velocity w from angle 0, its readings consistent.
FaultMonitor::Inputs moving(int k, float w_rad_s, bool watching = true) {
  FaultMonitor::Inputs in;
  in.watching = watching;
  in.dt_s = kDt_s;
  in.hip_fresh = true;
  in.hip_angle_rad = w_rad_s * kDt_s * static_cast<float>(k);
  in.hip_velocity_rad_s = w_rad_s;
  return in;
}

TEST(FaultMonitor, ConsistentReadingsAreUsedAndRaiseNothing) {
  FaultMonitor m;
  for (int k = 0; k < 2000; ++k) {
    const auto out = m.step(moving(k, 1.5f));  // up to 3 rad, inside the bound
    ASSERT_EQ(out.detected, 0u) << k;
    ASSERT_TRUE(out.hip_usable);
    ASSERT_FLOAT_EQ(out.hip_angle_rad, 1.5f * kDt_s * static_cast<float>(k));
  }
  EXPECT_EQ(m.counters().hip_rejected, 0u);
}

TEST(FaultMonitor, AJumpIsRejectedAndThreeInARowLatchImplausible) {
  FaultMonitor m;
  for (int k = 0; k < 10; ++k) m.step(moving(k, 1.0f));
  for (int j = 0; j < 3; ++j) {
    auto in = moving(10 + j, 1.0f);
    in.hip_angle_rad += 0.1f;  // an offset: 0.1 rad in 1 ms against 1 rad/s
    const auto out = m.step(in);
    EXPECT_FALSE(out.hip_usable);
    EXPECT_NEAR(out.hip_angle_rad, 9 * kDt_s, 1e-6f);  // the last accepted reading, not the jump
    EXPECT_EQ(out.detected, j < 2 ? 0u : kFaultHipImplausible) << j;
  }
  EXPECT_EQ(m.counters().hip_rejected, 3u);
}

TEST(FaultMonitor, OneOutlierIsRiddenThroughAndTheNextConsistentReadingIsUsedAgain) {
  FaultMonitor m;
  for (int k = 0; k < 10; ++k) m.step(moving(k, 1.0f));
  auto spike = moving(10, 1.0f);
  spike.hip_velocity_rad_s = 61.0f;  // beyond the physical bound
  EXPECT_FALSE(m.step(spike).hip_usable);
  const auto out = m.step(moving(11, 1.0f));  // two cycles after the last accepted: gap 2
  EXPECT_TRUE(out.hip_usable);
  EXPECT_EQ(out.detected, 0u);
}

TEST(FaultMonitor, TheNoValidReadingMarkerAndNonFiniteValuesLatchNonFinite) {
  FaultMonitor m;
  for (int k = 0; k < 3; ++k) m.step(moving(k, 0.0f));
  FaultFlags got = 0;
  for (int j = 0; j < 3; ++j) {
    auto in = moving(3 + j, 0.0f);
    if (j == 0) in.hip_angle_invalid = true;
    if (j == 1) in.hip_angle_rad = std::numeric_limits<float>::quiet_NaN();
    if (j == 2) in.hip_velocity_rad_s = std::numeric_limits<float>::infinity();
    const auto out = m.step(in);
    EXPECT_FALSE(out.hip_usable);
    got = static_cast<FaultFlags>(got | out.detected);
  }
  EXPECT_EQ(got, kFaultSensorNonFinite);
}

TEST(FaultMonitor, AStuckEncoderIsFoundWhenTheDrivesVelocitySaysTheHipMoved) {
  {  // the angle frozen while the drive measures 3 rad/s: 5 mrad of travel after 2 cycles
    FaultMonitor m;
    m.step(moving(4, 3.0f));
    FaultMonitor::Inputs in = moving(5, 3.0f);
    FaultFlags got = 0;
    int k = 0;
    for (; k < 20 && got == 0u; ++k) got = m.step(in).detected;
    EXPECT_EQ(got, kFaultHipStuck);
    EXPECT_EQ(k, 3);  // the reference cycle, then 3 + 3 mrad > 5 mrad
  }
  {  // a slow drift, 0.05 rad/s: 5 mrad after 100 cycles
    FaultMonitor m;
    FaultMonitor::Inputs in = moving(0, 0.05f);
    int k = 0;
    for (; k < 200 && m.step(in).detected == 0u; ++k) {
    }
    EXPECT_EQ(k, 101);
  }
  {  // still (or blocked by the support): no velocity, no evidence
    FaultMonitor m;
    for (int k = 0; k < 5000; ++k) ASSERT_EQ(m.step(moving(0, 0.0f)).detected, 0u);
  }
  {  // a moving, consistent hip: the angle changes every cycle
    FaultMonitor m;
    for (int k = 0; k < 1000; ++k) ASSERT_EQ(m.step(moving(k, 0.5f)).detected, 0u);
  }
}

TEST(FaultMonitor, TorqueNotFollowingTheCommandFor20CyclesLatches) {
  FaultMonitor m;
  FaultMonitor::Inputs in = moving(0, 0.0f);
  in.last_hip_enable = true;
  in.last_hip_torque_Nm = 400.0f;
  in.hip_torque_measured_Nm = 365.0f;  // inside max(20, 10 %) = 40 N·m
  for (int k = 0; k < 100; ++k) ASSERT_EQ(m.step(in).detected, 0u);
  in.hip_torque_measured_Nm = 100.0f;  // a drive saturated at 100 N·m
  for (int k = 1; k < 20; ++k) ASSERT_EQ(m.step(in).detected, 0u) << k;
  EXPECT_EQ(m.step(in).detected, kFaultHipTorqueTracking);
}

TEST(FaultMonitor, AnIntermittentTorqueMismatchNeverLatchesAndASustainedOneLatchesAtTheCount) {
  FaultMonitor::Config c;
  c.torque_fault_cycles = 5;
  auto torque = [](bool mismatch) {
    FaultMonitor::Inputs in = moving(0, 0.0f);
    in.last_hip_enable = true;
    in.last_hip_torque_Nm = 400.0f;
    in.hip_torque_measured_Nm = mismatch ? 100.0f : 400.0f;  // off by 300 against max(20, 40) N·m
    return in;
  };
  {  // every other cycle, for 2000 cycles: 1000 mismatches, never 2 in a row
    FaultMonitor m(c);
    for (int k = 0; k < 2000; ++k) ASSERT_EQ(m.step(torque(k % 2 == 0)).detected, 0u) << k;
    EXPECT_EQ(m.counters().torque_mismatch, 1000u);
  }
  {  // bursts of 4 (one short of the count) between single good cycles, 400 times
    FaultMonitor m(c);
    for (int k = 0; k < 2000; ++k) ASSERT_EQ(m.step(torque(k % 5 != 4)).detected, 0u) << k;
    EXPECT_EQ(m.counters().torque_mismatch, 1600u);
  }
  {  // sustained: the 5th in a row latches, not the 4th
    FaultMonitor m(c);
    for (int k = 0; k < 3; ++k) m.step(torque(true));
    m.step(torque(false));  // the run is broken: counting starts again
    for (int k = 1; k < 5; ++k) ASSERT_EQ(m.step(torque(true)).detected, 0u) << k;
    EXPECT_EQ(m.step(torque(true)).detected, kFaultHipTorqueTracking);
  }
}

// After a dropout of N cycles (no HIP_FB), the next reading is held against the last accepted one
// integrated over the N + 1 cycles since, with N + 1 times the per-cycle tolerance. Hand-worked at
// 40 rad/s: the last accepted reading 0.36 rad (k = 9), readings k = 10..14 lost, at k = 15 the gap is
// 6 cycles: predicted 0.36 + 40 · 6 ms = 0.60 rad, tolerance 6 · 0.02 = 0.12 rad.
TEST(FaultMonitor, AfterADropoutTheJumpToleranceGrowsWithTheCyclesSinceTheLastAcceptedReading) {
  constexpr float kW_rad_s = 40.0f;
  auto after_dropout = [](float offset_rad) {
    FaultMonitor m;
    for (int k = 0; k < 10; ++k) m.step(moving(k, kW_rad_s));
    for (int k = 10; k < 15; ++k) {
      FaultMonitor::Inputs none = moving(k, kW_rad_s);
      none.hip_fresh = false;
      m.step(none);
    }
    FaultMonitor::Inputs in = moving(15, kW_rad_s);
    in.hip_angle_rad += offset_rad;
    return m.step(in);
  };
  const auto on_track = after_dropout(0.0f);
  EXPECT_TRUE(on_track.hip_usable);  // 0.24 rad from the last reading: what 40 rad/s does in 6 cycles
  EXPECT_FLOAT_EQ(on_track.hip_angle_rad, 0.6f);
  EXPECT_TRUE(after_dropout(0.06f).hip_usable);    // inside 0.12 rad, three times one cycle's 0.02 rad
  EXPECT_TRUE(after_dropout(-0.06f).hip_usable);
  EXPECT_FALSE(after_dropout(0.13f).hip_usable);   // beyond 0.12 rad
  EXPECT_FALSE(after_dropout(-0.13f).hip_usable);
  EXPECT_FALSE(after_dropout(-0.20f).hip_usable);  // 0.40 rad: as if the hip had moved for one cycle only
}

TEST(FaultMonitor, TensionLostLatchesAfter100CyclesAndTensionOffAfter1000) {
  auto tension = [](float measured, float setpoint, float command) {
    FaultMonitor::Inputs in;
    in.watching = true;
    in.winch_fresh = true;
    in.last_loop_closed = true;
    in.tension_N = measured;
    in.last_tension_setpoint_N = setpoint;
    in.last_tension_command_N = command;
    return in;
  };
  {
    FaultMonitor m;
    for (int k = 1; k < 100; ++k) ASSERT_EQ(m.step(tension(0.0f, 2000.0f, 2000.0f)).detected, 0u);
    EXPECT_EQ(m.step(tension(0.0f, 2000.0f, 2000.0f)).detected, kFaultTensionTracking);
  }
  {
    FaultMonitor m;  // a jammed winch: 1500 N against 1000 N (off by 50 %, not lost)
    for (int k = 1; k < 1000; ++k) ASSERT_EQ(m.step(tension(1500.0f, 1000.0f, 1000.0f)).detected, 0u);
    EXPECT_EQ(m.step(tension(1500.0f, 1000.0f, 1000.0f)).detected, kFaultTensionTracking);
  }
  {
    FaultMonitor m;  // within max(100 N, 20 %): never
    for (int k = 0; k < 5000; ++k) ASSERT_EQ(m.step(tension(1150.0f, 1000.0f, 1100.0f)).detected, 0u);
  }
}

TEST(FaultMonitor, ACommandTimeoutReportedByANodeLatchesAtOnceAndNothingIsWatchedInFault) {
  FaultMonitor m;
  FaultMonitor::Inputs in = moving(0, 0.0f);
  in.drive_command_timeout = true;
  EXPECT_EQ(m.step(in).detected, kFaultCommandLink);
  in.watching = false;  // Boot / Fault
  EXPECT_EQ(m.step(in).detected, 0u);
}

}  // namespace
}  // namespace trunk::fw
