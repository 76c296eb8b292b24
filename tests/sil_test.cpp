// SIL across parts: the firmware core and the twin over the in-memory CAN bus.
// Checks determinism, that the firmware really drives the twin (its set-points arrive through the
// protocol's quantisation), and that the bus carries what the DBC says, every cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <tuple>

#include "sil/sil_runner.hpp"
#include "sil/sil_session.hpp"

namespace trunk::sim {
namespace {

SilConfig model_a(double k_low, double ts) {
  SilConfig c;
  c.twin.robot.trunk = TrunkSpec::preset("A");
  c.twin.ts_s = ts;
  c.twin.hold_s = 0.5;  // short runs: the checks here don't need the full hold
  c.k_low_Nm_rad = k_low;
  return c;
}

TEST(Sil, SameParametersGiveTheSameTrajectoryBitForBit) {
  const SilResult a = run_sil(model_a(200, 0.15));
  const SilResult b = run_sil(model_a(200, 0.15));
  EXPECT_EQ(a.run.trajectory_sha256, b.run.trajectory_sha256);
  EXPECT_EQ(a.run.peak_hip_torque_Nm, b.run.peak_hip_torque_Nm);
  EXPECT_EQ(a.run.physics_steps, b.run.physics_steps);
}

TEST(Sil, DifferentParametersGiveDifferentTrajectories) {
  const SilResult a = run_sil(model_a(200, 0.15));
  const SilResult b = run_sil(model_a(300, 0.15));
  const SilResult c = run_sil(model_a(200, 0.16));
  SilConfig kd = model_a(200, 0.15);
  kd.twin.trunk_damping_Nms_rad = 50.0;
  const SilResult d = run_sil(kd);
  EXPECT_NE(a.run.trajectory_sha256, b.run.trajectory_sha256);
  EXPECT_NE(a.run.trajectory_sha256, c.run.trajectory_sha256);
  EXPECT_NE(a.run.trajectory_sha256, d.run.trajectory_sha256);
}

TEST(Sil, EveryCycleTheFirmwareHasItsFramesAndTheRobotItsCommands) {
  const SilResult r = run_sil(model_a(200, 0.15));
  EXPECT_EQ(r.cycles_not_ready, 0u);
  EXPECT_EQ(r.firmware_rx.rejected, 0u);
  EXPECT_EQ(r.firmware_rx.unknown, 0u);
  EXPECT_EQ(r.nodes.rejected_e2e, 0u);
  EXPECT_EQ(r.nodes.rejected_dlc, 0u);
  EXPECT_EQ(r.nodes.hip_cmd_accepted, static_cast<uint64_t>(r.cycles));
  EXPECT_EQ(r.nodes.winch_cmd_accepted, static_cast<uint64_t>(r.cycles));
  EXPECT_EQ(r.firmware_faults, 0u);
}

// The firmware's set-points, seen in the twin: the hip follows theta_d(t) = th/2 (1 - cos(pi t/Ts)) and
// the stiffness is the schedule's K_low between 0 and 5 Ts, K_high after 8 Ts, to the protocol's
// quantisation (tension at 0.1 N through the calibration slope 2.45 N.m/rad per N).
TEST(Sil, TwinStiffnessFollowsTheScheduleThroughTheWinch) {
  const double ts = 0.1, k_low = 500.0, k_high = 5000.0;
  SilConfig c = model_a(k_low, ts);
  const double quantum = 0.1 * (5000.0 - 100.0) / 2000.0;  // N.m/rad per 0.1 N
  int checked_low = 0, checked_high = 0;
  run_sil(c, [&](const SilCycleView& v) {
    const double t_start = v.twin.time_s() - c.twin.control_period_s;  // the cycle just simulated
    const double k = v.twin.ground_truth().stiffness_Nm_rad;
    if (t_start >= 0.0 && t_start < 5 * ts - 1e-9) {
      EXPECT_NEAR(k, k_low, quantum) << "t = " << t_start;
      ++checked_low;
    } else if (t_start > 8 * ts + 1e-9) {
      EXPECT_NEAR(k, k_high, quantum) << "t = " << t_start;
      ++checked_high;
    } else if (t_start < 0.0) {
      EXPECT_NEAR(k, k_high, quantum) << "settling, t = " << t_start;
    }
  });
  EXPECT_GT(checked_low, 400);
  EXPECT_GT(checked_high, 100);
}

TEST(Sil, HipTargetIsTheArticleTrajectory) {
  const double ts = 0.2, theta_max = M_PI / 2;
  int checked = 0;
  run_sil(model_a(300, ts), [&](const SilCycleView& v) {
    const double t = static_cast<double>(v.firmware.t_us) * 1e-6;
    if (v.firmware.state != fw::NodeState::Running) return;
    const double expected = t <= ts ? theta_max / 2 * (1 - std::cos(M_PI * t / ts)) : theta_max;
    EXPECT_NEAR(v.firmware.theta_d_rad, expected, 2e-6) << "t = " << t;
    ++checked;
  });
  EXPECT_GT(checked, 1000);
}

// Settle once, run many: a transition run from a copy of the settled session is bit-identical to the
// same transition settled afresh, for transitions that differ in K_low, Ts and hold.
TEST(Sil, RunsFromASettledSnapshotEqualFreshRuns) {
  SilSession settled(model_a(200, 0.15));
  settled.settle();
  ASSERT_TRUE(settled.settled());
  for (auto [k_low, ts, hold] : {std::tuple{200.0, 0.15, 0.5}, {800.0, 0.3, 0.2}, {1500.0, 0.05, 1.0}}) {
    SilConfig c = model_a(k_low, ts);
    c.twin.hold_s = hold;
    const SilResult fresh = run_sil(c);
    SilSession copy(settled, c);
    const SilResult from_snapshot = copy.run();
    EXPECT_EQ(from_snapshot.run.trajectory_sha256, fresh.run.trajectory_sha256) << "K_low " << k_low << ", Ts " << ts;
    EXPECT_EQ(from_snapshot.run.outcome, fresh.run.outcome);
    EXPECT_EQ(from_snapshot.run.peak_hip_torque_Nm, fresh.run.peak_hip_torque_Nm);
    EXPECT_EQ(from_snapshot.run.t_end_s, fresh.run.t_end_s);
    EXPECT_EQ(from_snapshot.run.settled_vertical_force_N, fresh.run.settled_vertical_force_N);
    EXPECT_EQ(from_snapshot.cycles, fresh.cycles);
  }
  // The settled session itself is untouched by its copies: it still runs its own transition.
  EXPECT_EQ(settled.run().run.trajectory_sha256, run_sil(model_a(200, 0.15)).run.trajectory_sha256);
}

TEST(Sil, ASessionThatHasNotSettledCannotBeCopied) {
  SilSession fresh(model_a(200, 0.15));
  EXPECT_THROW(SilSession(fresh, model_a(300, 0.2)), std::invalid_argument);
}

TEST(Sil, ParametersTheProtocolCannotCarryAreRefused) {
  EXPECT_THROW(run_sil(model_a(50, 0.15)), std::invalid_argument);       // below the table
  EXPECT_THROW(run_sil(model_a(200, 0.1505)), std::invalid_argument);    // Ts off HOST_CMD's 1 ms grid
  EXPECT_THROW(run_sil(model_a(200.05, 0.15)), std::invalid_argument);   // K_low off the 0.1 grid
  EXPECT_THROW(run_sil(model_a(200, 0.005)), std::invalid_argument);     // Ts below the firmware's range
  EXPECT_THROW(run_sil(model_a(NAN, 0.15)), std::invalid_argument);
}

}  // namespace
}  // namespace trunk::sim
