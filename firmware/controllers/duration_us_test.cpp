#include "controllers/duration_us.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

namespace trunk::fw {
namespace {

TEST(DurationToUs, RoundsToTheNearestMicrosecond) {
  int64_t us = -1;
  ASSERT_TRUE(duration_to_us(0.15f, us));
  EXPECT_EQ(us, 150000);
  ASSERT_TRUE(duration_to_us(0.0333333f, us));  // 33333.3 µs
  EXPECT_EQ(us, 33333);
  ASSERT_TRUE(duration_to_us(0.0333337f, us));  // 33333.7 µs
  EXPECT_EQ(us, 33334);
  ASSERT_TRUE(duration_to_us(0.0f, us));
  EXPECT_EQ(us, 0);
  ASSERT_TRUE(duration_to_us(60.0f, us));
  EXPECT_EQ(us, 60000000);
  // The longest accepted duration: float keeps ~7 significant digits of it.
  ASSERT_TRUE(duration_to_us(kDurationMax_s, us));
  EXPECT_NEAR(static_cast<double>(us), 1e12, 1e12 * 6e-8);
}

TEST(DurationToUs, RefusesUnusableValuesAndLeavesTheOutputAlone) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity(), -1e-6f, 1.5e6f}) {
    int64_t us = 42;
    EXPECT_FALSE(duration_to_us(bad, us)) << bad;
    EXPECT_EQ(us, 42);
  }
}

}  // namespace
}  // namespace trunk::fw
