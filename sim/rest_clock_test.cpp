// RestClock: the early success end is decided hold_s after the last start of rest, whatever came before.
// Hand-worked at a 1 ms period and a hold of 1 s (1000 periods).
#include "rest_clock.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace trunk::sim {
namespace {

constexpr double kPeriod_s = 1e-3, kHold_s = 1.0, kTolerance_s = 1e-9;

// Feeds the boundaries [from, to) with `holding`; the first boundary at which the clock says held, or -1.
int64_t first_held(RestClock& clock, int64_t from, int64_t to, bool holding) {
  for (int64_t c = from; c < to; ++c) {
    if (clock.held_for(holding, c, kPeriod_s, kHold_s, kTolerance_s)) return c;
  }
  return -1;
}

TEST(RestClock, HeldExactlyTheHoldAfterTheConditionStarted) {
  RestClock clock;
  EXPECT_EQ(first_held(clock, 0, 100, false), -1);
  EXPECT_EQ(first_held(clock, 100, 5000, true), 1100);  // 1000 periods after boundary 100
}

TEST(RestClock, AtRestMovingAgainThenAtRestIsDecidedOnlyAHoldAfterTheLastStartOfRest) {
  RestClock clock;
  EXPECT_EQ(first_held(clock, 100, 700, true), -1);    // at rest for 0.6 s of the 1 s
  EXPECT_EQ(first_held(clock, 700, 701, false), -1);   // one boundary moving again
  EXPECT_EQ(first_held(clock, 701, 1701, true), -1);   // 1.6 s at rest in all, 0.999 s since the last start
  EXPECT_EQ(first_held(clock, 1701, 1702, true), 1701);
}

TEST(RestClock, EveryBreakRestartsTheClock) {
  RestClock clock;
  int64_t c = 0;
  for (int burst = 0; burst < 10; ++burst) {  // 0.9 s at rest, one boundary not, ten times: never
    ASSERT_EQ(first_held(clock, c, c + 900, true), -1) << burst;
    ASSERT_EQ(first_held(clock, c + 900, c + 901, false), -1);
    c += 901;
  }
  EXPECT_EQ(clock.since_cycle, -1);
}

}  // namespace
}  // namespace trunk::sim
