#include "controllers/hip_trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace trunk::fw {
namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr double kThetaMaxD = kPiD / 2.0;  // 90°, written out independently of the constants header

// model.md's closed form, in double.
double closed_angle(double t_s, double ts_s, double theta_max) {
  if (t_s < 0.0) return 0.0;
  if (t_s > ts_s) return theta_max;
  return theta_max / 2.0 - theta_max / 2.0 * std::cos(kPiD * t_s / ts_s);
}
double closed_velocity(double t_s, double ts_s, double theta_max) {
  if (t_s < 0.0 || t_s > ts_s) return 0.0;
  return theta_max / 2.0 * kPiD / ts_s * std::sin(kPiD * t_s / ts_s);
}

// Well below the hip angle's CAN resolution (1e-5 rad).
constexpr double kAngleTol_rad = 2e-6;

class HipTrajectoryClosedForm : public ::testing::TestWithParam<int64_t> {};

TEST_P(HipTrajectoryClosedForm, MatchesClosedFormAtManyTimes) {
  const int64_t ts_us = GetParam();
  const double ts_s = static_cast<double>(ts_us) * 1e-6;
  const HipTrajectory traj;
  const double v_peak = kThetaMaxD / 2.0 * kPiD / ts_s;
  constexpr int kSamples = 2000;
  for (int i = 0; i <= kSamples; ++i) {
    // From −0.1·Ts to 1.1·Ts, integer µs.
    const int64_t t_us = -ts_us / 10 + (ts_us * 12 / 10) * i / kSamples;
    const double t_s = static_cast<double>(t_us) * 1e-6;
    const HipTrajectory::Sample s = traj.sample(t_us, static_cast<float>(ts_s));
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.angle_rad, closed_angle(t_s, ts_s, kThetaMaxD), kAngleTol_rad)
        << "Ts=" << ts_s << " t=" << t_s;
    EXPECT_NEAR(s.velocity_rad_s, closed_velocity(t_s, ts_s, kThetaMaxD), 4e-6 * v_peak)
        << "Ts=" << ts_s << " t=" << t_s;
  }
}

INSTANTIATE_TEST_SUITE_P(Durations, HipTrajectoryClosedForm,
                         ::testing::Values<int64_t>(1, 10000, 50000, 150000, 500000, 1000000,
                                                    2345678, 5000000, 60000000));

TEST(HipTrajectory, EndsAreExact) {
  const HipTrajectory traj;
  const float theta_max = static_cast<float>(kThetaMaxD);
  for (float ts_s : {0.01f, 0.15f, 1.0f, 60.0f}) {
    const int64_t ts_us = std::llround(static_cast<double>(ts_s) * 1e6);
    EXPECT_EQ(traj.sample(0, ts_s).angle_rad, 0.0f);
    EXPECT_EQ(traj.sample(0, ts_s).velocity_rad_s, 0.0f);
    EXPECT_EQ(traj.sample(ts_us, ts_s).angle_rad, theta_max);
    EXPECT_EQ(traj.sample(ts_us, ts_s).velocity_rad_s, 0.0f);
    EXPECT_EQ(traj.sample(-1, ts_s).angle_rad, 0.0f);
    EXPECT_EQ(traj.sample(std::numeric_limits<int64_t>::min(), ts_s).angle_rad, 0.0f);
    EXPECT_EQ(traj.sample(ts_us + 1, ts_s).angle_rad, theta_max);
    EXPECT_EQ(traj.sample(std::numeric_limits<int64_t>::max(), ts_s).angle_rad, theta_max);
    EXPECT_EQ(traj.sample(std::numeric_limits<int64_t>::max(), ts_s).velocity_rad_s, 0.0f);
  }
}

TEST(HipTrajectory, DefaultThetaMaxIsNinetyDegrees) {
  EXPECT_NEAR(HipTrajectory::Config{}.theta_max_rad, 90.0 * kPiD / 180.0, 1e-7);
}

TEST(HipTrajectory, MidpointIsHalfThetaMax) {
  const HipTrajectory traj;
  for (int64_t ts_us : {10000, 150000, 1000000, 60000000}) {
    const float ts_s = static_cast<float>(static_cast<double>(ts_us) * 1e-6);
    const HipTrajectory::Sample s = traj.sample(ts_us / 2, ts_s);
    EXPECT_NEAR(s.angle_rad, kThetaMaxD / 2.0, 1e-6);
    // Peak velocity at the midpoint: θmax·π/(2·Ts).
    EXPECT_NEAR(s.velocity_rad_s, kThetaMaxD * kPiD / (2.0 * static_cast<double>(ts_us) * 1e-6),
                1e-5 * kThetaMaxD * kPiD / (2.0 * static_cast<double>(ts_us) * 1e-6));
  }
}

TEST(HipTrajectory, AngleIsContinuousAtStartAndEnd) {
  const HipTrajectory traj;
  const float ts_s = 0.15f;
  const int64_t ts_us = 150000;
  // Both ends have zero slope, so one microsecond away the angle moves by O((π·1µs/Ts)²).
  EXPECT_NEAR(traj.sample(1, ts_s).angle_rad, traj.sample(0, ts_s).angle_rad, 1e-9);
  EXPECT_NEAR(traj.sample(-1, ts_s).angle_rad, traj.sample(0, ts_s).angle_rad, 1e-9);
  EXPECT_NEAR(traj.sample(ts_us - 1, ts_s).angle_rad, traj.sample(ts_us, ts_s).angle_rad, 1e-6);
  EXPECT_NEAR(traj.sample(ts_us + 1, ts_s).angle_rad, traj.sample(ts_us, ts_s).angle_rad, 0.0);
  // Velocity is continuous too (zero at both ends): 1 µs away it is at most the peak
  // acceleration (θmax/2)·(π/Ts)² times 1 µs.
  const double accel_peak = kThetaMaxD / 2.0 * (kPiD / 0.15) * (kPiD / 0.15);
  EXPECT_NEAR(traj.sample(1, ts_s).velocity_rad_s, 0.0, 1.01 * accel_peak * 1e-6);
  EXPECT_NEAR(traj.sample(ts_us - 1, ts_s).velocity_rad_s, 0.0, 1.01 * accel_peak * 1e-6);
  EXPECT_EQ(traj.sample(-1, ts_s).velocity_rad_s, 0.0f);
  EXPECT_EQ(traj.sample(ts_us + 1, ts_s).velocity_rad_s, 0.0f);
}

TEST(HipTrajectory, VelocityIsTheDerivativeOfTheAngle) {
  const HipTrajectory traj;
  const float ts_s = 1.0f;
  const int64_t ts_us = 1000000;
  const int64_t h_us = 1000;
  const double v_peak = kThetaMaxD * kPiD / 2.0;
  for (int64_t t_us = h_us; t_us <= ts_us - h_us; t_us += 7919) {
    const double numeric =
        (static_cast<double>(traj.sample(t_us + h_us, ts_s).angle_rad) -
         static_cast<double>(traj.sample(t_us - h_us, ts_s).angle_rad)) /
        (2.0 * static_cast<double>(h_us) * 1e-6);
    EXPECT_NEAR(traj.sample(t_us, ts_s).velocity_rad_s, numeric, 1e-3 * v_peak) << t_us;
  }
}

TEST(HipTrajectory, CustomThetaMax) {
  const HipTrajectory traj(HipTrajectory::Config{1.0f});
  EXPECT_EQ(traj.sample(500000, 0.5f).angle_rad, 1.0f);
  EXPECT_NEAR(traj.sample(250000, 0.5f).angle_rad, 0.5, 1e-6);
  // Negative θmax (a swing the other way) is allowed and mirrors the curve.
  const HipTrajectory back(HipTrajectory::Config{-1.0f});
  EXPECT_NEAR(back.sample(125000, 0.5f).angle_rad, closed_angle(0.125, 0.5, -1.0), 1e-6);
}

TEST(HipTrajectory, TsIsRoundedToWholeMicroseconds) {
  // 0.0333333 s is 33333.3 µs: the trajectory's duration is 33333 µs.
  const HipTrajectory traj;
  const float ts_s = 0.0333333f;
  const float theta_max = static_cast<float>(kThetaMaxD);
  EXPECT_EQ(traj.sample(33333, ts_s).angle_rad, theta_max);
  EXPECT_EQ(traj.sample(33333, ts_s).velocity_rad_s, 0.0f);
  // One µs earlier the angle is within float rounding of θmax but the swing is still moving:
  // (θmax/2)·(π/Ts)·sin(π/33333) ≈ 4.4e-3 rad/s.
  EXPECT_NEAR(traj.sample(33332, ts_s).velocity_rad_s,
              closed_velocity(33332e-6, 33333e-6, kThetaMaxD), 1e-4);
  EXPECT_GT(traj.sample(33332, ts_s).velocity_rad_s, 4e-3f);
  EXPECT_NEAR(traj.sample(10000, ts_s).angle_rad, closed_angle(0.01, 0.033333, kThetaMaxD),
              kAngleTol_rad);
}

TEST(HipTrajectory, UnusableTsGivesZeroAndInvalid) {
  const HipTrajectory traj;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (float ts_s : {nan, inf, -inf, 0.0f, -0.1f, 4e-7f /* rounds to 0 µs */, 2e6f}) {
    for (int64_t t_us : {int64_t{-5}, int64_t{0}, int64_t{100}, int64_t{10000000}}) {
      const HipTrajectory::Sample s = traj.sample(t_us, ts_s);
      EXPECT_FALSE(s.valid) << ts_s;
      EXPECT_EQ(s.angle_rad, 0.0f);
      EXPECT_EQ(s.velocity_rad_s, 0.0f);
    }
  }
  EXPECT_TRUE(traj.sample(0, 6e-7f).valid);  // rounds to 1 µs: the shortest usable Ts
}

TEST(HipTrajectory, NonFiniteThetaMaxGivesZeroAndInvalid) {
  for (float theta_max : {std::numeric_limits<float>::quiet_NaN(),
                          std::numeric_limits<float>::infinity()}) {
    const HipTrajectory traj(HipTrajectory::Config{theta_max});
    const HipTrajectory::Sample s = traj.sample(1000, 0.1f);
    EXPECT_FALSE(s.valid);
    EXPECT_EQ(s.angle_rad, 0.0f);
    EXPECT_EQ(s.velocity_rad_s, 0.0f);
  }
  // Finite but absurd θmax overflows the velocity: flagged, not inf.
  const HipTrajectory huge(HipTrajectory::Config{3e38f});
  const HipTrajectory::Sample s = huge.sample(500, 0.001f);
  EXPECT_FALSE(s.valid);
  EXPECT_EQ(s.velocity_rad_s, 0.0f);
}

}  // namespace
}  // namespace trunk::fw
