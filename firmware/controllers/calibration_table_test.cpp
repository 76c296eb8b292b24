#include "controllers/calibration_table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

namespace trunk::fw {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A non-linear table (stiffening rubber) used by several tests.
constexpr std::size_t kCurveN = 6;
constexpr float kCurveT[kCurveN] = {0.0f, 100.0f, 400.0f, 1000.0f, 2000.0f, 3500.0f};
constexpr float kCurveK[kCurveN] = {50.0f, 200.0f, 900.0f, 2000.0f, 3500.0f, 4800.0f};

void expect_table(const CalibrationTable& t, const float* tension, const float* stiffness,
                  std::size_t n) {
  ASSERT_EQ(t.size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(t.tension_at(i), tension[i]) << i;
    EXPECT_EQ(t.stiffness_at(i), stiffness[i]) << i;
  }
}

TEST(CalibrationTable, DefaultIsTheArticleTable) {
  const CalibrationTable t;
  const float tension[] = {0.0f, 2000.0f};
  const float stiffness[] = {100.0f, 5000.0f};
  expect_table(t, tension, stiffness, 2);
  EXPECT_EQ(t.min_stiffness(), 100.0f);
  EXPECT_EQ(t.max_stiffness(), 5000.0f);
  EXPECT_EQ(t.min_tension(), 0.0f);
  EXPECT_EQ(t.max_tension(), 2000.0f);
  // Linear: 100 + 4900·T/2000.
  EXPECT_EQ(t.stiffness_from_tension(0.0f), 100.0f);
  EXPECT_NEAR(t.stiffness_from_tension(500.0f), 1325.0, 1e-3);
  EXPECT_NEAR(t.stiffness_from_tension(1000.0f), 2550.0, 1e-3);
  EXPECT_EQ(t.stiffness_from_tension(2000.0f), 5000.0f);
  float tension_N = -1.0f;
  EXPECT_EQ(t.tension_for_stiffness(2550.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_NEAR(tension_N, 1000.0, 1e-3);
  EXPECT_EQ(t.tension_for_stiffness(100.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_EQ(tension_N, 0.0f);
  EXPECT_EQ(t.tension_for_stiffness(5000.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_EQ(tension_N, 2000.0f);
  // The article's K_low range 100..2000 N·m/rad is inside the default table.
  EXPECT_EQ(t.tension_for_stiffness(2000.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_NEAR(tension_N, 1900.0 * 2000.0 / 4900.0, 1e-3);
}

TEST(CalibrationTable, PiecewiseLinearHandValues) {
  CalibrationTable t;
  ASSERT_EQ(t.set(kCurveT, kCurveK, kCurveN), CalibrationStatus::Ok);
  // 250 N: between 100 and 400 N, halfway: 200 + 700·0.5 = 550.
  EXPECT_NEAR(t.stiffness_from_tension(250.0f), 550.0, 1e-3);
  // Every node exactly.
  for (std::size_t i = 0; i < kCurveN; ++i) {
    EXPECT_EQ(t.stiffness_from_tension(kCurveT[i]), kCurveK[i]) << i;
  }
  // 1450 N·m/rad: between 900 and 2000, at 550/1100: 400 + 600·0.5 = 700 N.
  float tension_N = 0.0f;
  EXPECT_EQ(t.tension_for_stiffness(1450.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_NEAR(tension_N, 700.0, 1e-3);
  // 3000 N·m/rad: between 2000 and 3500 at 1000/1500: 1000 + 1000·(2/3).
  EXPECT_EQ(t.tension_for_stiffness(3000.0f, tension_N), CalibrationStatus::Ok);
  EXPECT_NEAR(tension_N, 1000.0 + 1000.0 * 2.0 / 3.0, 1e-3);
}

TEST(CalibrationTable, RoundTripOverTheRange) {
  CalibrationTable linear;
  CalibrationTable curve;
  ASSERT_EQ(curve.set(kCurveT, kCurveK, kCurveN), CalibrationStatus::Ok);
  for (const CalibrationTable* t : {&linear, &curve}) {
    const float t_max = t->max_tension();
    // tension -> stiffness -> tension, every 0.25 N.
    for (float tension = 0.0f; tension <= t_max; tension += 0.25f) {
      float back = -1.0f;
      ASSERT_EQ(t->tension_for_stiffness(t->stiffness_from_tension(tension), back),
                CalibrationStatus::Ok);
      EXPECT_NEAR(back, tension, 2e-3) << tension;  // well below the 0.1 N sensor resolution
    }
    // stiffness -> tension -> stiffness, every 0.5 N·m/rad.
    for (float k = t->min_stiffness(); k <= t->max_stiffness(); k += 0.5f) {
      float tension = -1.0f;
      ASSERT_EQ(t->tension_for_stiffness(k, tension), CalibrationStatus::Ok);
      EXPECT_NEAR(t->stiffness_from_tension(tension), k, 2e-3) << k;
    }
  }
}

TEST(CalibrationTable, TensionOutsideTheTableClampsToItsEnds) {
  CalibrationTable t;
  ASSERT_EQ(t.set(kCurveT, kCurveK, kCurveN), CalibrationStatus::Ok);
  EXPECT_EQ(t.stiffness_from_tension(-10.0f), 50.0f);
  EXPECT_EQ(t.stiffness_from_tension(4000.0f), 4800.0f);
  EXPECT_EQ(t.stiffness_from_tension(-kInf), 50.0f);
  EXPECT_EQ(t.stiffness_from_tension(kInf), 4800.0f);
  float k = 0.0f;
  EXPECT_EQ(t.stiffness_from_tension(-10.0f, k), CalibrationStatus::OutOfRange);
  EXPECT_EQ(k, 50.0f);
  EXPECT_EQ(t.stiffness_from_tension(4000.0f, k), CalibrationStatus::OutOfRange);
  EXPECT_EQ(k, 4800.0f);
  EXPECT_EQ(t.stiffness_from_tension(250.0f, k), CalibrationStatus::Ok);
  EXPECT_NEAR(k, 550.0, 1e-3);
  // NaN: defined value (the slack end) and a status that says so.
  EXPECT_EQ(t.stiffness_from_tension(kNan), 50.0f);
  EXPECT_EQ(t.stiffness_from_tension(kNan, k), CalibrationStatus::NotFinite);
  EXPECT_EQ(k, 50.0f);
}

TEST(CalibrationTable, InverseOutOfRangeOutsideTheTable) {
  const CalibrationTable t;  // 100..5000 N·m/rad over 0..2000 N
  float tension_N = 123.0f;
  EXPECT_EQ(t.tension_for_stiffness(99.9f, tension_N), CalibrationStatus::OutOfRange);
  EXPECT_EQ(tension_N, 0.0f);
  EXPECT_EQ(t.tension_for_stiffness(5000.5f, tension_N), CalibrationStatus::OutOfRange);
  EXPECT_EQ(tension_N, 2000.0f);
  EXPECT_EQ(t.tension_for_stiffness(-kInf, tension_N), CalibrationStatus::OutOfRange);
  EXPECT_EQ(t.tension_for_stiffness(kInf, tension_N), CalibrationStatus::OutOfRange);
  tension_N = 123.0f;
  EXPECT_EQ(t.tension_for_stiffness(kNan, tension_N), CalibrationStatus::NotFinite);
  EXPECT_EQ(tension_N, 2000.0f);
}

TEST(CalibrationTable, SetAcceptsFromMinToMaxPoints) {
  float tension[CalibrationTable::kMaxPoints];
  float stiffness[CalibrationTable::kMaxPoints];
  for (std::size_t i = 0; i < CalibrationTable::kMaxPoints; ++i) {
    tension[i] = 300.0f * static_cast<float>(i);           // 0 .. 4500 N
    stiffness[i] = 100.0f + 10.0f * static_cast<float>(i * i);  // convex
  }
  CalibrationTable t;
  EXPECT_EQ(t.set(tension, stiffness, 16), CalibrationStatus::Ok);
  expect_table(t, tension, stiffness, 16);
  EXPECT_EQ(t.max_tension(), 4500.0f);
  // 4400 N: between 4200 (K 2060) and 4500 (K 2350), at 2/3: 2060 + 290·2/3.
  EXPECT_NEAR(t.stiffness_from_tension(4400.0f), 2060.0 + 290.0 * 2.0 / 3.0, 1e-3);
  EXPECT_EQ(t.set(tension, stiffness, 2), CalibrationStatus::Ok);
  expect_table(t, tension, stiffness, 2);
  EXPECT_EQ(t.tension_at(2), 0.0f);  // beyond size: defined zero, not stale data
}

TEST(CalibrationTable, SetRejectsBadTablesAndKeepsTheOldOne) {
  CalibrationTable t;
  ASSERT_EQ(t.set(kCurveT, kCurveK, kCurveN), CalibrationStatus::Ok);

  float many_t[CalibrationTable::kMaxPoints + 1];
  float many_k[CalibrationTable::kMaxPoints + 1];
  for (std::size_t i = 0; i <= CalibrationTable::kMaxPoints; ++i) {
    many_t[i] = 100.0f * static_cast<float>(i);
    many_k[i] = 100.0f + 100.0f * static_cast<float>(i);
  }
  const float one_t[] = {0.0f};
  const float one_k[] = {100.0f};
  const float ok_t[] = {0.0f, 1000.0f, 2000.0f};
  const float ok_k[] = {100.0f, 2000.0f, 5000.0f};
  const float dup_t[] = {0.0f, 1000.0f, 1000.0f};
  const float dup_k[] = {100.0f, 2000.0f, 2000.0f};
  const float down_t[] = {0.0f, 2000.0f, 1000.0f};
  const float down_k[] = {5000.0f, 2000.0f, 100.0f};
  const float nan_t[] = {0.0f, kNan, 2000.0f};
  const float inf_k[] = {100.0f, 2000.0f, kInf};
  const float neg_t[] = {-1.0f, 1000.0f, 2000.0f};
  const float big_t[] = {0.0f, 1000.0f, 5000.5f};  // beyond the winch's 5000 N
  const float neg_k[] = {-100.0f, 2000.0f, 5000.0f};

  struct Case {
    const float* tension;
    const float* stiffness;
    std::size_t n;
    CalibrationStatus expected;
  };
  const Case cases[] = {
      {ok_t, ok_k, 0, CalibrationStatus::TooFewPoints},
      {one_t, one_k, 1, CalibrationStatus::TooFewPoints},
      {many_t, many_k, CalibrationTable::kMaxPoints + 1, CalibrationStatus::TooManyPoints},
      {dup_t, ok_k, 3, CalibrationStatus::NotMonotonic},   // duplicate tension
      {ok_t, dup_k, 3, CalibrationStatus::NotMonotonic},   // duplicate stiffness
      {down_t, ok_k, 3, CalibrationStatus::NotMonotonic},  // decreasing tension
      {ok_t, down_k, 3, CalibrationStatus::NotMonotonic},  // decreasing stiffness
      {nan_t, ok_k, 3, CalibrationStatus::NotFinite},
      {ok_t, inf_k, 3, CalibrationStatus::NotFinite},
      {nullptr, ok_k, 3, CalibrationStatus::NotFinite},
      {ok_t, nullptr, 3, CalibrationStatus::NotFinite},
      {neg_t, ok_k, 3, CalibrationStatus::OutOfRange},
      {big_t, ok_k, 3, CalibrationStatus::OutOfRange},
      {ok_t, neg_k, 3, CalibrationStatus::OutOfRange},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(CalibrationTable::validate(c.tension, c.stiffness, c.n), c.expected)
        << to_string(c.expected);
    EXPECT_EQ(t.set(c.tension, c.stiffness, c.n), c.expected) << to_string(c.expected);
    expect_table(t, kCurveT, kCurveK, kCurveN);
    EXPECT_NEAR(t.stiffness_from_tension(250.0f), 550.0, 1e-3);
  }
  // A 16-point prefix of the 17 is fine.
  EXPECT_EQ(t.set(many_t, many_k, CalibrationTable::kMaxPoints), CalibrationStatus::Ok);
}

TEST(CalibrationTable, StatusNames) {
  EXPECT_STREQ(to_string(CalibrationStatus::Ok), "Ok");
  EXPECT_STREQ(to_string(CalibrationStatus::NotMonotonic), "NotMonotonic");
  EXPECT_STREQ(to_string(CalibrationStatus::OutOfRange), "OutOfRange");
  EXPECT_STREQ(to_string(static_cast<CalibrationStatus>(200)), "Unknown");
}

}  // namespace
}  // namespace trunk::fw
