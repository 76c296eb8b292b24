// The batch runner against independent single runs: a batch result must equal run_sil on the config
// trunk-sim would build, whatever the settle-once mechanism does; bad points fail alone.
#include "batch/batch_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace trunk::sim {
namespace {

SweepPoint short_point(const std::string& model, double k_low, double ts) {
  SweepPoint p = default_sweep_point();
  p.model = model;
  p.k_low = k_low;
  p.ts = ts;
  p.hold = 0.1;    // short runs: the test compares trajectories, not outcomes
  p.settle = 0.2;
  return p;
}

TEST(SweepPoint, DefaultsAreTrunkSimDefaults) {
  const SweepPoint p = default_sweep_point();
  EXPECT_EQ(p.model, "A");
  EXPECT_TRUE(std::isnan(p.k_low));
  EXPECT_TRUE(std::isnan(p.ts));
  EXPECT_EQ(p.k_high, 5000.0);
  EXPECT_EQ(p.kd, 10.0);
  EXPECT_EQ(p.tension_tau, 0.0);
  EXPECT_EQ(p.hip_torque_limit, 0.0);
  EXPECT_EQ(p.support, "arm+ground");
  EXPECT_EQ(p.friction, "two-branch");
  EXPECT_EQ(p.settle, 1.0);
  EXPECT_EQ(p.hold, 2.0);
  EXPECT_EQ(p.dt, 1e-3);
  EXPECT_EQ(p.dt_support, 1e-3);  // TwinConfig{}.dt_support_s
  EXPECT_EQ(p.control_period_us, 1000);
}

TEST(SweepPoint, RigidWithoutKLowUsesKHigh) {
  SweepPoint p = short_point("rigid", std::nan(""), 0.1);
  EXPECT_EQ(make_sil_config(p).k_low_Nm_rad, 5000.0);
  p.model = "A";
  EXPECT_THROW(make_sil_config(p), std::invalid_argument);
}

TEST(SweepPoint, RefusesWhatTrunkSimRefuses) {
  SweepPoint p = short_point("Z", 200.0, 0.1);
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 200.0, 0.0);
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);  // Ts <= 0
  p = short_point("A", 200.0, 0.1);
  p.hip_torque_limit = -1.0;
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 200.0, 0.1);
  p.dt = -1e-4;
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 200.0, 0.1);
  p.friction = "sticky";
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 1e5, 0.1);  // beyond HOST_CMD's K_low range (6553.5)
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 50.0, 0.1);  // below the calibration table's 100 N.m/rad
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  p = short_point("A", 200.0, 61.0);  // beyond the firmware's Ts range (60 s)
  EXPECT_THROW(validate_sweep_point(p), std::invalid_argument);
  EXPECT_NO_THROW(validate_sweep_point(short_point("A", 200.0, 0.1)));
  EXPECT_NO_THROW(validate_sweep_point(short_point("A", 100.0, 0.05)));
  EXPECT_NO_THROW(validate_sweep_point(short_point("A", 2000.0, 5.0)));
}

TEST(SweepPoint, SettlingKeyIgnoresOnlyKLowAndTs) {
  const SweepPoint a = short_point("A", 200.0, 0.1);
  EXPECT_TRUE(same_settling(a, short_point("A", 1500.0, 2.0)));
  SweepPoint b = a;
  b.kd = 50.0;
  EXPECT_FALSE(same_settling(a, b));
  b = a;
  b.tension_tau = 0.05;
  EXPECT_FALSE(same_settling(a, b));
  b = a;
  b.model = "B";
  EXPECT_FALSE(same_settling(a, b));
}

TEST(BatchRunner, EqualsIndependentRunsAndIsolatesBadPoints) {
  std::vector<SweepPoint> pts = {short_point("A", 200.0, 0.1), short_point("A", 1200.0, 0.06),
                                 short_point("A", 200.0, -1.0),  // invalid: Ts < 0
                                 short_point("rigid", std::nan(""), 0.08), short_point("A", 200.0, 0.1)};
  const std::vector<PointResult> got = run_batch(pts);
  ASSERT_EQ(got.size(), pts.size());
  EXPECT_TRUE(got[2].invalid);
  EXPECT_FALSE(got[2].error.empty());
  for (size_t i : {0u, 1u, 3u, 4u}) {
    ASSERT_TRUE(got[i].error.empty()) << got[i].error;
    const SilResult fresh = run_sil(make_sil_config(pts[i]));
    EXPECT_EQ(got[i].sil.run.trajectory_sha256, fresh.run.trajectory_sha256) << i;
    EXPECT_EQ(got[i].sil.run.outcome, fresh.run.outcome) << i;
    EXPECT_EQ(got[i].sil.run.peak_hip_torque_Nm, fresh.run.peak_hip_torque_Nm) << i;
    EXPECT_EQ(got[i].sil.run.physics_steps, fresh.run.physics_steps) << i;
    EXPECT_EQ(got[i].sil.cycles, fresh.cycles) << i;
  }
  // Different parameters, different trajectories; the repeated point, the same one.
  EXPECT_NE(got[0].sil.run.trajectory_sha256, got[1].sil.run.trajectory_sha256);
  EXPECT_EQ(got[0].sil.run.trajectory_sha256, got[4].sil.run.trajectory_sha256);
}

TEST(BatchRunner, AReplayIsTheSameRunWithTheFramesItWasAskedFor) {
  const std::vector<SweepPoint> pts = {short_point("A", 600.0, 0.1), short_point("A", 200.0, -1.0)};
  constexpr uint32_t kSyncId = 0x080, kHipFbId = 0x182;
  const std::vector<ReplayResult> got = replay_batch(pts, {kSyncId, kHipFbId});
  const std::vector<PointResult> plain = run_batch(pts);
  ASSERT_EQ(got.size(), 2u);
  ASSERT_TRUE(got[0].point.error.empty()) << got[0].point.error;
  EXPECT_EQ(got[0].point.sil.run.trajectory_sha256, plain[0].sil.run.trajectory_sha256);
  EXPECT_TRUE(got[1].point.invalid);
  // one SYNC and one HIP_FB per transition cycle, nothing else, from t = 0 on (settle 0.2 s), in time order
  const auto& r = got[0];
  ASSERT_EQ(r.id.size(), r.t_s.size());
  ASSERT_EQ(r.data.size(), 8 * r.id.size());
  size_t syncs = 0, hip = 0;
  for (size_t i = 0; i < r.id.size(); ++i) {
    syncs += r.id[i] == kSyncId;
    hip += r.id[i] == kHipFbId;
    EXPECT_GE(r.t_s[i], 0.2 - 1e-9);
    if (i > 0) {
      EXPECT_GE(r.t_s[i], r.t_s[i - 1]);
    }
  }
  EXPECT_EQ(syncs + hip, r.id.size());
  EXPECT_EQ(hip, syncs);
  EXPECT_EQ(static_cast<int64_t>(syncs), plain[0].sil.cycles - static_cast<int64_t>(std::lround(0.2 / 1e-3)));
}

}  // namespace
}  // namespace trunk::sim
