#include "controllers/hip_move_trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace trunk::fw {
namespace {

constexpr double kPiD = 3.14159265358979323846;

// The closed form in double: θ0 + (θ1 − θ0)(1 − cos(π t / T))/2 and its derivative.
double closed_angle(double t_s, double T, double a, double b) {
  if (t_s <= 0.0) return a;
  if (t_s >= T) return b;
  return a + (b - a) * 0.5 * (1.0 - std::cos(kPiD * t_s / T));
}
double closed_velocity(double t_s, double T, double a, double b) {
  if (t_s <= 0.0 || t_s >= T) return 0.0;
  return (b - a) * 0.5 * kPiD / T * std::sin(kPiD * t_s / T);
}

TEST(HipMoveTrajectory, DurationKeepsThePeakSpeedAtItsLimit) {
  HipMoveTrajectory move(HipMoveTrajectory::Config{0.5f, 0.2f});
  ASSERT_TRUE(move.plan(1.5f, 0.0f));
  // T = π·1.5/(2·0.5) = 4.712 s.
  EXPECT_NEAR(static_cast<double>(move.duration_us()) * 1e-6, kPiD * 1.5 / (2.0 * 0.5), 1e-6);
  double peak = 0.0;
  for (int64_t t = 0; t <= move.duration_us(); t += 1000) peak = std::fmax(peak, std::fabs(move.sample(t).velocity_rad_s));
  EXPECT_NEAR(peak, 0.5, 1e-3);
}

TEST(HipMoveTrajectory, MatchesTheClosedFormAndEndsAtRest) {
  HipMoveTrajectory move(HipMoveTrajectory::Config{1.0f, 0.0f});
  ASSERT_TRUE(move.plan(0.3f, 1.2f));
  const double T = static_cast<double>(move.duration_us()) * 1e-6;
  for (int64_t t = -1000; t <= move.duration_us() + 5000; t += 997) {
    const double t_s = static_cast<double>(t) * 1e-6;
    const HipMoveTrajectory::Sample s = move.sample(t);
    EXPECT_NEAR(s.angle_rad, closed_angle(t_s, T, 0.3, 1.2), 2e-6) << t;
    EXPECT_NEAR(s.velocity_rad_s, closed_velocity(t_s, T, 0.3, 1.2), 2e-5) << t;
  }
  EXPECT_EQ(move.sample(move.duration_us()).angle_rad, 1.2f);
  EXPECT_EQ(move.sample(move.duration_us()).velocity_rad_s, 0.0f);
  EXPECT_EQ(move.sample(0).angle_rad, 0.3f);
}

TEST(HipMoveTrajectory, ShortMoveTakesTheMinimumDuration) {
  HipMoveTrajectory move(HipMoveTrajectory::Config{1.0f, 0.5f});
  ASSERT_TRUE(move.plan(0.01f, 0.0f));
  EXPECT_EQ(move.duration_us(), 500000);
}

TEST(HipMoveTrajectory, UnusableInputHoldsTheStart) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  HipMoveTrajectory move(HipMoveTrajectory::Config{1.0f, 0.5f});
  EXPECT_FALSE(move.plan(0.4f, nan));
  EXPECT_FALSE(move.valid());
  EXPECT_EQ(move.sample(100000).angle_rad, 0.4f);
  EXPECT_EQ(move.sample(100000).velocity_rad_s, 0.0f);
  HipMoveTrajectory bad(HipMoveTrajectory::Config{0.0f, 0.5f});
  EXPECT_FALSE(bad.plan(0.4f, 0.0f));
  EXPECT_EQ(bad.sample(100000).angle_rad, 0.4f);
  EXPECT_FALSE(HipMoveTrajectory::config_valid(HipMoveTrajectory::Config{1.0f, -1.0f}));
}

}  // namespace
}  // namespace trunk::fw
