#include "controllers/stiffness_schedule.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace trunk::fw {
namespace {

constexpr double kPiD = 3.14159265358979323846;
constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// model.md's schedule, in double.
double closed_k(double t, double k_low, double k_high, double ts) {
  if (t < 0.0) return k_high;
  if (t < 5.0 * ts) return k_low;
  if (t <= 8.0 * ts) {
    return k_low + (k_high - k_low) * (1.0 - std::cos(kPiD * (t - 5.0 * ts) / (3.0 * ts))) / 2.0;
  }
  return k_high;
}

// Float rounding of a value near 5000 N·m/rad plus the phase's rounding: 1e-6 relative.
constexpr double kKTol = 5e-3;

TEST(StiffnessSchedule, EachBranchHandValues) {
  const StiffnessSchedule s(StiffnessSchedule::Params{100.0f, 5000.0f, 0.15f});
  ASSERT_TRUE(s.valid());
  EXPECT_EQ(s.stiffness_at(-1000000), 5000.0f);  // before the transition
  EXPECT_EQ(s.stiffness_at(-1), 5000.0f);
  EXPECT_EQ(s.stiffness_at(std::numeric_limits<int64_t>::min()), 5000.0f);
  EXPECT_EQ(s.stiffness_at(0), 100.0f);  // low window [0, 5·Ts)
  EXPECT_EQ(s.stiffness_at(1), 100.0f);
  EXPECT_EQ(s.stiffness_at(375000), 100.0f);
  // Blend: a quarter, the middle and three quarters of 3·Ts = 450 ms after 5·Ts = 750 ms.
  // (1 − cos(π/4))/2 = 0.1464466, (1 − cos(π/2))/2 = 0.5, (1 − cos(3π/4))/2 = 0.8535534.
  EXPECT_NEAR(s.stiffness_at(862500), 100.0 + 4900.0 * 0.1464466094, kKTol);
  EXPECT_NEAR(s.stiffness_at(975000), 2550.0, kKTol);
  EXPECT_NEAR(s.stiffness_at(1087500), 100.0 + 4900.0 * 0.8535533906, kKTol);
  EXPECT_EQ(s.stiffness_at(1200000), 5000.0f);  // 8·Ts
  EXPECT_EQ(s.stiffness_at(1200001), 5000.0f);
  EXPECT_EQ(s.stiffness_at(std::numeric_limits<int64_t>::max()), 5000.0f);
}

TEST(StiffnessSchedule, MatchesClosedFormAtManyTimes) {
  for (const StiffnessSchedule::Params p :
       {StiffnessSchedule::Params{100.0f, 5000.0f, 0.05f},
        StiffnessSchedule::Params{700.0f, 5000.0f, 0.15f},
        StiffnessSchedule::Params{2000.0f, 5000.0f, 1.0f},
        StiffnessSchedule::Params{300.0f, 4000.0f, 5.0f},
        StiffnessSchedule::Params{100.0f, 5000.0f, 60.0f}}) {
    const StiffnessSchedule s(p);
    ASSERT_TRUE(s.valid());
    const int64_t ts_us = std::llround(static_cast<double>(p.ts_s) * 1e6);
    const double ts = static_cast<double>(ts_us) * 1e-6;
    constexpr int kSamples = 3000;
    for (int i = 0; i <= kSamples; ++i) {
      const int64_t t_us = -ts_us + (10 * ts_us) * i / kSamples;  // −Ts .. 9·Ts
      const double t = static_cast<double>(t_us) * 1e-6;
      EXPECT_NEAR(s.stiffness_at(t_us), closed_k(t, p.k_low, p.k_high, ts), kKTol)
          << "Ts=" << ts << " t=" << t;
    }
  }
}

TEST(StiffnessSchedule, BoundariesAreIntegerMicroseconds) {
  const StiffnessSchedule s(StiffnessSchedule::Params{100.0f, 5000.0f, 0.15f});
  EXPECT_EQ(s.ts_us(), 150000);
  EXPECT_EQ(s.blend_start_us(), 750000);
  EXPECT_EQ(s.blend_end_us(), 1200000);
  EXPECT_EQ(s.stiffness_at(749999), 100.0f);
  EXPECT_EQ(s.stiffness_at(750000), 100.0f);
  // One µs into the blend: (K_high − K_low)·sin²(π·1µs/(6·Ts)) ≈ 5e-8, below float resolution.
  EXPECT_GE(s.stiffness_at(750001), 100.0f);
  EXPECT_LE(s.stiffness_at(750001), 100.0f + 1e-3f);
  EXPECT_LE(s.stiffness_at(1199999), 5000.0f);
  EXPECT_GE(s.stiffness_at(1199999), 5000.0f - 1e-3f);
  EXPECT_EQ(s.stiffness_at(1200000), 5000.0f);

  // 0.0333333 s = 33333.3 µs is rounded once to 33333 µs; 5·Ts and 8·Ts are its exact multiples.
  const StiffnessSchedule r(StiffnessSchedule::Params{100.0f, 5000.0f, 0.0333333f});
  EXPECT_EQ(r.ts_us(), 33333);
  EXPECT_EQ(r.blend_start_us(), 166665);
  EXPECT_EQ(r.blend_end_us(), 266664);
  EXPECT_EQ(r.stiffness_at(166665), 100.0f);
  EXPECT_GT(r.stiffness_at(166665 + 10000), 100.0f);
  EXPECT_LT(r.stiffness_at(266664 - 1000), 5000.0f);
  EXPECT_EQ(r.stiffness_at(266664), 5000.0f);
}

TEST(StiffnessSchedule, ContinuousAtBlendEnds) {
  const StiffnessSchedule s(StiffnessSchedule::Params{100.0f, 5000.0f, 0.15f});
  for (int64_t edge : {s.blend_start_us(), s.blend_end_us()}) {
    const float at = s.stiffness_at(edge);
    EXPECT_NEAR(s.stiffness_at(edge - 1), at, 1e-3) << edge;
    EXPECT_NEAR(s.stiffness_at(edge + 1), at, 1e-3) << edge;
  }
}

TEST(StiffnessSchedule, BlendSlopeIsZeroAtBothEnds) {
  const float k_low = 100.0f;
  const float k_high = 5000.0f;
  const StiffnessSchedule s(StiffnessSchedule::Params{k_low, k_high, 1.0f});
  // The cosine blend's steepest slope, at its middle: (K_high − K_low)·π/(6·Ts).
  const double max_slope = (k_high - k_low) * kPiD / 6.0;  // N·m/rad per s
  const int64_t h_us = 1000;
  const double h = 1e-3;
  const double start_slope = (static_cast<double>(s.stiffness_at(s.blend_start_us() + h_us)) -
                              static_cast<double>(s.stiffness_at(s.blend_start_us()))) / h;
  const double end_slope = (static_cast<double>(s.stiffness_at(s.blend_end_us())) -
                            static_cast<double>(s.stiffness_at(s.blend_end_us() - h_us))) / h;
  // One-sided quotients of a C¹ blend are O(h): (K_high − K_low)·(π·h/(6·Ts))²/h ≈ 1.3 per s here,
  // against 2566 per s for a linear ramp. The schedule is flat outside the blend.
  EXPECT_LT(std::fabs(start_slope), 0.01 * max_slope);
  EXPECT_LT(std::fabs(end_slope), 0.01 * max_slope);
  EXPECT_GE(start_slope, 0.0);
  EXPECT_GE(end_slope, 0.0);
  // And the middle really is steep (the test above can tell a cosine from a flat or linear curve).
  const int64_t mid = (s.blend_start_us() + s.blend_end_us()) / 2;
  const double mid_slope = (static_cast<double>(s.stiffness_at(mid + h_us)) -
                            static_cast<double>(s.stiffness_at(mid - h_us))) / (2.0 * h);
  EXPECT_NEAR(mid_slope, max_slope, 0.001 * max_slope);
}

TEST(StiffnessSchedule, BlendMayGoDown) {
  const StiffnessSchedule s(StiffnessSchedule::Params{5000.0f, 1000.0f, 1.0f});
  ASSERT_TRUE(s.valid());
  EXPECT_EQ(s.stiffness_at(-1), 1000.0f);
  EXPECT_EQ(s.stiffness_at(0), 5000.0f);
  EXPECT_NEAR(s.stiffness_at(6500000), 3000.0, kKTol);
  EXPECT_EQ(s.stiffness_at(8000000), 1000.0f);
}

TEST(StiffnessSchedule, DefaultIsAlwaysTheArticleKHigh) {
  const StiffnessSchedule s;
  EXPECT_TRUE(s.valid());
  for (int64_t t : {int64_t{-1}, int64_t{0}, int64_t{5500000}, int64_t{9000000}}) {
    EXPECT_EQ(s.stiffness_at(t), 5000.0f);
  }
}

TEST(StiffnessSchedule, InvalidParamsHoldTheStiffTrunk) {
  struct Case {
    StiffnessSchedule::Params params;
    float expected;
  };
  const Case cases[] = {
      {{kNan, 4000.0f, 1.0f}, 4000.0f},   // bad K_low: the given K_high
      {{-1.0f, 4000.0f, 1.0f}, 4000.0f},
      {{kInf, 4000.0f, 1.0f}, 4000.0f},
      {{100.0f, 4000.0f, kNan}, 4000.0f},  // bad Ts
      {{100.0f, 4000.0f, 0.0f}, 4000.0f},
      {{100.0f, 4000.0f, -1.0f}, 4000.0f},
      {{100.0f, 4000.0f, kInf}, 4000.0f},
      {{100.0f, 4000.0f, 4e-7f}, 4000.0f},  // rounds to 0 µs
      {{100.0f, kNan, 1.0f}, 5000.0f},      // bad K_high: the article's K_high
      {{100.0f, -5.0f, 1.0f}, 5000.0f},
  };
  for (const Case& c : cases) {
    EXPECT_FALSE(StiffnessSchedule::params_valid(c.params));
    const StiffnessSchedule s(c.params);
    EXPECT_FALSE(s.valid());
    EXPECT_EQ(s.blend_end_us(), 0);
    for (int64_t t : {int64_t{-1}, int64_t{0}, int64_t{500000}, int64_t{6500000}, int64_t{9000000}}) {
      EXPECT_EQ(s.stiffness_at(t), c.expected);
    }
  }
}

}  // namespace
}  // namespace trunk::fw
